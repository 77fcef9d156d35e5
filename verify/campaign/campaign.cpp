#include "verify/campaign/campaign.hpp"
#include "core/text.hpp"

#include "core/files.hpp"
#include "core/build_info.hpp"
#include "core/clock.hpp"
#include "core/random.hpp"
#include "registry/registry.hpp"
#include "core/h5io.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <map>
#include <optional>
#include <mutex>
#include <tuple>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace verify {

namespace {

using nlohmann::json;

std::string num17(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

struct ModelVariables {
  std::vector<std::string> params;
  int n = 0;
};
ModelVariables model_variables(const std::string& model) {
  return registry::visit_model(model, []<typename M>(std::type_identity<M>) {
    ModelVariables v;
    for (const auto& [k, value] : M{}.params()) v.params.push_back(k);
    v.n = M::n;
    return v;
  });
}

/// x0.I → I, or −1.
int state_index(const std::string& rest, int n) {
  if (rest.empty() || rest.size() > 3 || !std::all_of(rest.begin(), rest.end(), ::isdigit)) return -1;
  const int i = std::stoi(rest);
  return i < n ? i : -1;
}

[[noreturn]] void bad_draw(const CampaignSpec& spec, const Draw& d, const std::string& what) {
  throw InputError(spec.source + ": variable " + d.variable + " = " + num17(d.value) + ": " + what);
}

/// One draw into the run's scenario / options (the variables of campaign.hpp).
void apply_draw(const CampaignSpec& spec, RunSetup& s, const Draw& d, long run) {
  const std::string& v = d.variable;
  const bool plant = v.rfind("plant.", 0) == 0, x0 = v.rfind("x0.", 0) == 0;
  if (d.relative && !plant && !x0) bad_draw(spec, d, "\"relative\" applies to plant.* and x0.* only");
  if (plant) {
    // The drawn number itself (never text parsed back), named after the spec's variable.
    s.options.plant_params.push_back({v.substr(6), d.value, d.relative, core::field_where(spec.source, v) + " (run " + std::to_string(run) + ")"});
  } else if (x0) {
    const int i = state_index(v.substr(3), static_cast<int>(s.scenario.x0.size()));
    if (i < 0) bad_draw(spec, d, "no such state");
    // The state is solved at run time; an offset would move only Newton's starting guess.
    if (s.scenario.x0_on_reference) bad_draw(spec, d, "the scenario's x0 is \"on_reference\" (give x0 as numbers to vary it)");
    double& x = s.scenario.x0[static_cast<std::size_t>(i)];
    x = d.relative ? x * (1.0 + d.value) : x + d.value;
  } else if (v == "control.rate") {
    s.options.control_rate = d.value;
  } else if (v == "control.delay") {
    s.options.control_delay = d.value;
  } else if (v == "rotor_lag") {
    s.options.rotor_lag = d.value;
  } else if (v.rfind("disturbance.", 0) == 0) {
    s.options.disturbance.emplace_back(v.substr(12), d.value);
  } else {
    bad_draw(spec, d, "not a campaign variable");
  }
}

/// The numbers of a check's details: top-level numbers, numeric arrays (name[i]) and the
/// numbers of one nested level (name.key).
void flatten(const std::string& prefix, const json& j, std::vector<std::pair<std::string, double>>& out, int depth) {
  if (j.is_number()) {
    out.emplace_back(prefix, j.get<double>());
  } else if (j.is_array() && depth < 2) {
    for (std::size_t i = 0; i < j.size() && i < 64; ++i) flatten(prefix + "[" + std::to_string(i) + "]", j[i], out, depth + 1);
  } else if (j.is_object() && depth < 2) {
    for (auto it = j.begin(); it != j.end(); ++it) flatten(prefix + "." + it.key(), it.value(), out, depth + 1);
  }
}

}  // namespace

double check_ratio(const CheckResult& c) {
  constexpr double kHuge = 1e300;
  if (!std::isfinite(c.value)) return kHuge;
  if (c.relation == ">=") return c.value > 0 ? std::min(kHuge, c.limit / c.value) : kHuge;
  if (c.limit > 0) return c.value / c.limit;
  return c.value <= c.limit ? 0.0 : 1.0 + (c.value - c.limit);
}

namespace {

double json_number(const json& j) { return j.is_number() ? j.get<double>() : std::numeric_limits<double>::quiet_NaN(); }

json run_to_json(const CampaignRun& r) {
  json d = json::array(), m = json::array(), c = json::array();
  for (const auto& x : r.draws) d.push_back({x.variable, x.value, x.relative});
  for (const auto& [k, v] : r.metrics) m.push_back({k, std::isfinite(v) ? json(v) : json(nullptr)});
  for (const auto& [k, v] : r.checks) c.push_back({k, v});
  return {{"i", r.index}, {"d", d}, {"seed", r.disturbance_seed}, {"pass", r.pass}, {"completed", r.completed},
          {"t_end", r.t_end}, {"wall", r.wall_s}, {"stop", r.stop_reason}, {"m", m}, {"c", c},
          {"severity", r.severity}, {"rank", r.rank}, {"run_s", r.run_s}};
}

CampaignRun run_from_json(const json& j) {
  CampaignRun r;
  r.index = j.at("i").get<long>();
  for (const auto& x : j.at("d")) r.draws.push_back({x[0].get<std::string>(), x[1].get<double>(), x[2].get<bool>()});
  r.disturbance_seed = j.at("seed").get<std::uint64_t>();
  r.pass = j.at("pass").get<bool>();
  r.completed = j.at("completed").get<bool>();
  r.t_end = j.at("t_end").get<double>();
  r.wall_s = j.at("wall").get<double>();
  r.stop_reason = j.at("stop").get<std::string>();
  for (const auto& x : j.at("m")) r.metrics.emplace_back(x[0].get<std::string>(), json_number(x[1]));
  for (const auto& x : j.at("c")) r.checks.emplace_back(x[0].get<std::string>(), x[1].get<bool>());
  r.severity = j.at("severity").get<double>();
  r.rank = j.at("rank").get<int>();
  r.run_s = j.at("run_s").get<double>();
  return r;
}

/// Progress lines on stderr every few seconds (terminal or not), from whichever thread finishes a
/// run, and when this rank has no more runs. With several ranks, rank 0 reports its own share and
/// estimates the rest from its rate.
class CampaignProgress {
 public:
  CampaignProgress(const CampaignProgressOptions& o, std::string name, long total, const ranks::World& w)
      : opt_(o), name_(std::move(name)), total_(total), world_(w) {}
  void run_done(bool pass) {
    std::lock_guard<std::mutex> lock(mu_);
    ++done_;
    failing_ += pass ? 0 : 1;
    const double now = clock_.seconds();
    if (opt_.enabled && world_.rank == 0 && (now - last_ >= opt_.every_s || done_ == total_)) {
      last_ = now;
      print(now);
    }
  }
  /// This rank drew its last run (with several ranks: print rank 0's share once more).
  void finish() {
    std::lock_guard<std::mutex> lock(mu_);
    if (opt_.enabled && world_.rank == 0 && world_.size > 1) print(clock_.seconds());
  }

 private:
  void print(double now) const {
    const double rate = done_ / std::max(now, 1e-9), job_rate = rate * world_.size;
    const double left = std::max(0.0, static_cast<double>(total_) - done_ * world_.size) / std::max(job_rate, 1e-9);
    char buf[320];
    if (world_.size > 1)
      std::snprintf(buf, sizeof buf,
                    "campaign %s: rank 0 ran %ld of %ld runs (%d ranks), %.2f runs/s on rank 0, %ld failing there, %.0f s elapsed, ~%.0f s left\n",
                    name_.c_str(), done_, total_, world_.size, rate, failing_, now, left);
    else
      std::snprintf(buf, sizeof buf, "campaign %s: %ld/%ld runs, %.2f runs/s, %ld failing, %.0f s elapsed, ~%.0f s left\n",
                    name_.c_str(), done_, total_, rate, failing_, now, left);
    std::cerr << buf << std::flush;
  }
  CampaignProgressOptions opt_;
  std::string name_;
  long total_;
  ranks::World world_;
  std::mutex mu_;
  long done_ = 0, failing_ = 0;
  double last_ = 0;
  core::Stopwatch clock_;
};

/// The ideal loop every run is judged against (`degradation`), computed once: the draws change only
/// what it ignores — unless x0 is drawn (then each run computes its own), or an external controller
/// drives the runs (judged against the exact QSF in the same loop instead). Null if it cannot be
/// computed: each run then reports its own error.
std::shared_ptr<const RunData> shared_ideal_loop(const CampaignSpec& spec, const Scenario& base, const RunOptions& base_opt) {
  auto is_x0 = [](const std::string& v) { return v.rfind("x0.", 0) == 0; };
  for (const auto& [v, _] : spec.fixed) if (is_x0(v)) return nullptr;
  for (const auto& [v, _] : spec.vary) if (is_x0(v)) return nullptr;
  for (const auto& [v, _] : spec.grid) if (is_x0(v)) return nullptr;
  if (base_opt.external) return nullptr;
  try {
    const RunSetup s0 = setup_run(spec, base, base_opt, 0);
    return std::make_shared<const RunData>(run_ideal_loop(s0.scenario, s0.options));
  } catch (const std::exception&) {
    return nullptr;
  }
}

/// The runs this rank draws from the job's counter (ranks.hpp SharedCounter: a rank that is done
/// early draws more), OpenMP threads drawing one run at a time. The first error stops this rank's
/// drawing; in any order — run_campaign sorts.
std::vector<CampaignRun> run_local(const CampaignSpec& spec, const Scenario& base, const RunOptions& base_opt,
                                   const ranks::World& w, int threads, const CampaignProgressOptions& popt,
                                   std::string& error) {
  std::vector<CampaignRun> out;
  CampaignProgress progress(popt, spec.name, spec.runs, w);
  std::atomic<bool> failed{false};
  std::mutex mu;
  const std::shared_ptr<const RunData> ideal = shared_ideal_loop(spec, base, base_opt);
  ranks::SharedCounter counter(w);
#ifdef _OPENMP
  const int nt = threads > 0 ? threads : omp_get_max_threads();
#pragma omp parallel num_threads(nt)
#endif
  for (;;) {
    if (failed.load()) break;
    long i = -1;
    try {
      i = counter.next();
      if (i >= spec.runs) break;
      const core::Stopwatch run_clock;
      RunSetup s = setup_run(spec, base, base_opt, i);
      s.options.ideal_reference = ideal;
      const RunData r = run_scenario(s.scenario, s.options);
      CampaignRun c = summarize_run(s, i, r);
      c.rank = w.rank;
      c.run_s = run_clock.seconds();
      {
        std::lock_guard<std::mutex> lock(mu);
        out.push_back(std::move(c));
      }
      progress.run_done(r.pass);
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(mu);
      if (!failed.exchange(true))
        error = (i < 0 ? std::string("campaign: drawing the next run") : "campaign run " + std::to_string(i)) + ": " + e.what();
    }
  }
  progress.finish();
  (void)threads;
  return out;
}

}  // namespace

VariableCheck campaign_variables(const std::string& model) {
  const ModelVariables mv = model_variables(model);
  return [mv, model](const std::string& v) -> std::optional<std::string> {
    if (v.rfind("plant.", 0) == 0) {
      if (std::find(mv.params.begin(), mv.params.end(), v.substr(6)) != mv.params.end()) return std::nullopt;
      return "unknown parameter of model " + model + " (known: " + core::join(mv.params) + ")";
    }
    if (v.rfind("x0.", 0) == 0) {
      if (state_index(v.substr(3), mv.n) >= 0) return std::nullopt;
      return "x0.I needs a state index I in [0, " + std::to_string(mv.n - 1) + "]";
    }
    if (v == "control.rate" || v == "control.delay" || v == "rotor_lag") return std::nullopt;
    if (v == "disturbance.rotor_drag")
      return std::string("rotor drag is a model parameter now: use plant.rotor_drag (absolute, kg/s)");
    if (v.rfind("disturbance.", 0) == 0) {
      const auto& f = disturbance_fields();
      if (std::find(f.begin(), f.end(), v.substr(12)) != f.end()) return std::nullopt;
      return "unknown disturbance field (known: " + core::join(f) + ")";
    }
    return std::string("unknown variable (known: plant.<parameter>, x0.<index>, control.rate, control.delay, "
                       "rotor_lag, disturbance.<field>)");
  };
}

CampaignSpec load_campaign_for(const std::string& path, const std::string& model) {
  const CampaignSpec any = load_campaign_file(path, {});  // every variable accepted: read the model first
  if (any.model != model)
    throw InputError(core::field_where(path, "model") + ": the campaign is for " + core::printable(any.model) + ", not '" + model + "'");
  return parse_campaign(any.text, path, campaign_variables(model));
}

std::vector<ShippedCampaign> shipped_campaigns() {
  namespace fs = std::filesystem;
  std::vector<ShippedCampaign> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(core::source_dir() / "verify" / "campaigns", ec)) {
    const std::string file = e.path().filename().string();
    if (e.path().extension() != ".json" || file.find(".scenario.") != std::string::npos || file.find(".gains.") != std::string::npos)
      continue;
    try {
      const CampaignSpec c = load_campaign_file(e.path().string(), {});
      out.push_back({e.path().stem().string(), c.model, c.description, e.path().string(), c.runs});
    } catch (const std::exception&) {
      // not a campaign file: not listed
    }
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  return out;
}

std::string campaign_path(const std::string& arg) {
  const bool is_name = arg.find('/') == std::string::npos && !arg.ends_with(".json");
  if (!is_name) return core::shipped_path(arg);
  std::string names;
  for (const auto& c : shipped_campaigns()) {
    if (c.name == arg) return c.path;
    names += (names.empty() ? "" : ", ") + c.name;
  }
  throw InputError("--campaign " + core::printable(arg) + ": no shipped campaign of that name (shipped: " + names +
                   "; a file must end in .json)");
}

Scenario campaign_base_scenario(const CampaignSpec& spec) {
  std::string s = spec.scenario;
  const bool is_path = s.size() > 5 && s.substr(s.size() - 5) == ".json";
  if (is_path && std::filesystem::path(s).is_relative())
    s = (std::filesystem::path(spec.source).parent_path() / s).string();
  try {
    return resolve_scenario(spec.model, s);
  } catch (const InputError& e) {
    throw InputError(core::field_where(spec.source, "scenario") + ": " + e.what());
  }
}

RunSetup setup_run(const CampaignSpec& spec, const Scenario& base, const RunOptions& base_opt, long i) {
  RunSetup s{base, base_opt, draw_run(spec, i), core::stream_seed(spec.seed, static_cast<std::uint64_t>(i), 1) >> 11};
  s.options.progress = false;
  if (spec.actuator) s.options.actuator = spec.actuator;
  if (spec.airmode) s.options.airmode = spec.airmode;
  for (const auto& [k, v] : spec.limits) s.scenario.limits[k] = v;
  // The run's own disturbance stream (53 bits: exact in the HDF5 table); a drawn seed overrides it.
  s.options.disturbance.emplace_back("seed", static_cast<double>(s.disturbance_seed));
  for (const Draw& d : s.draws) apply_draw(spec, s, d, i);
  json draws = json::object();
  for (const Draw& d : s.draws) draws[d.variable] = {{"value", d.value}, {"relative", d.relative}};
  s.options.provenance["campaign"] = json({{"name", spec.name}, {"source", spec.source}, {"run", i}, {"seed", spec.seed},
                                           {"draws", draws}, {"disturbance_seed", s.disturbance_seed}})
                                         .dump();
  return s;
}

CampaignRun summarize_run(const RunSetup& setup, long i, const RunData& run) {
  CampaignRun c;
  c.index = i;
  c.draws = setup.draws;
  c.disturbance_seed = setup.disturbance_seed;
  c.pass = run.pass;
  c.completed = run.completed;
  c.t_end = run.t_end;
  c.wall_s = run.solver.wall_s;
  c.stop_reason = run.stop_reason;
  for (const auto& ch : run.checks) {
    c.metrics.emplace_back(ch.name, ch.value);
    flatten(ch.name, ch.extra, c.metrics, 0);
    c.checks.emplace_back(ch.name, ch.pass);
    c.severity = std::max(c.severity, check_ratio(ch));
  }
  for (const auto& [name, values] : run.margins)
    if (!values.empty()) c.metrics.emplace_back("min_margin." + name, *std::min_element(values.begin(), values.end()));
  return c;
}

CampaignResult run_campaign(const CampaignSpec& spec, const Scenario& base, const RunOptions& base_opt,
                            const ranks::World& world, int threads, const CampaignProgressOptions& progress) {
  const core::Stopwatch clock;
  std::string error;
  const std::vector<CampaignRun> local = run_local(spec, base, base_opt, world, threads, progress, error);
  json mine = {{"error", error}, {"runs", json::array()}};
  for (const auto& r : local) mine["runs"].push_back(run_to_json(r));
  const std::vector<std::string> parts = ranks::gather(world, mine.dump());
  CampaignResult res;
  res.spec = spec;
  res.ranks = world.size;
#ifdef _OPENMP
  res.threads = threads > 0 ? threads : omp_get_max_threads();
#endif
  std::string first_error;
  for (const auto& p : parts) {
    const json j = json::parse(p);
    if (first_error.empty()) first_error = j.at("error").get<std::string>();
    for (const auto& r : j.at("runs")) res.runs.push_back(run_from_json(r));
  }
  const int bad = ranks::broadcast(world, first_error.empty() ? 0 : 1);
  if (bad) {
    ranks::mark_failure_agreed();
    throw InputError(world.rank == 0 ? first_error : "a campaign run failed (rank 0 names it)");
  }
  std::sort(res.runs.begin(), res.runs.end(), [](const auto& a, const auto& b) { return a.index < b.index; });
  res.wall_s = clock.seconds();
  return res;
}

long worst_run(const CampaignResult& r) {
  long best = -1;
  auto key = [](const CampaignRun& x) { return std::make_tuple(!x.pass, !x.completed, x.severity); };
  for (std::size_t k = 0; k < r.runs.size(); ++k)
    if (best < 0 || key(r.runs[k]) > key(r.runs[static_cast<std::size_t>(best)])) best = static_cast<long>(k);
  return best < 0 ? -1 : r.runs[static_cast<std::size_t>(best)].index;
}

namespace {

/// Metric names in first-seen order over the runs (a run that stopped early may lack some).
std::vector<std::string> metric_names(const CampaignResult& r) {
  std::vector<std::string> names;
  std::map<std::string, bool> seen;
  for (const auto& run : r.runs)
    for (const auto& [k, v] : run.metrics)
      if (!seen[k]) seen[k] = true, names.push_back(k);
  return names;
}

/// The metric over every run, or only those that completed (completed = true) or stopped early (false).
std::vector<double> metric_column(const CampaignResult& r, const std::string& name,
                                  std::optional<bool> completed = std::nullopt) {
  std::vector<double> col;
  for (const auto& run : r.runs) {
    if (completed && run.completed != *completed) continue;
    double v = std::numeric_limits<double>::quiet_NaN();
    for (const auto& [k, x] : run.metrics)
      if (k == name) v = x;
    col.push_back(v);
  }
  return col;
}

/// MetricStats with argmin/argmax as run indices (runs are sorted by index, so they coincide).
json stats_json(const std::vector<double>& v) { return to_json(summarize(v)); }

std::vector<std::string> variable_names(const CampaignResult& r) {
  std::vector<std::string> names;
  if (!r.runs.empty())
    for (const auto& d : r.runs.front().draws) names.push_back(d.variable);
  return names;
}

}  // namespace

json campaign_statistics(const CampaignResult& r) {
  json j;
  j["format"] = "qsfv-campaign-stats/1";
  j["name"] = r.spec.name;
  j["model"] = r.spec.model;
  j["scenario"] = r.spec.scenario;
  j["seed"] = r.spec.seed;
  j["runs"] = static_cast<long>(r.runs.size());
  json failing = json::array();
  long nfail = 0, incomplete = 0;
  std::map<std::string, long> check_fail;
  for (const auto& run : r.runs) {
    if (!run.pass && ++nfail <= 1000) failing.push_back(run.index);
    incomplete += run.completed ? 0 : 1;
    for (const auto& [k, p] : run.checks) check_fail[k] += p ? 0 : 1;
  }
  const double n = std::max<double>(1.0, static_cast<double>(r.runs.size()));
  j["failing_fraction"] = static_cast<double>(nfail) / n;
  j["failing_runs"] = failing;  // the first 1000 indices
  j["failing_count"] = nfail;
  j["not_completed"] = incomplete;
  // Why runs stopped: a crash (ground contact, sustained full saturation) is not a domain exit.
  json stops = {{"ground", 0}, {"saturated", 0}, {"domain", 0}, {"other", 0}};
  for (const auto& run : r.runs) {
    if (run.completed) continue;
    const std::string& why = run.stop_reason;
    const char* kind = why.rfind("ground:", 0) == 0      ? "ground"
                       : why.rfind("saturated:", 0) == 0 ? "saturated"
                       : why.rfind("domain indicator", 0) == 0 ? "domain"
                                                                : "other";
    stops[kind] = stops[kind].get<long>() + 1;
  }
  j["stops"] = stops;
  j["crashes"] = stops["ground"].get<long>() + stops["saturated"].get<long>();
  json checks = json::object();
  for (const auto& [k, f] : check_fail) checks[k] = {{"failing", f}, {"failing_fraction", static_cast<double>(f) / n}};
  j["checks"] = checks;
  // Completed and stopped runs apart: a stopped run's errors are those at its stop time.
  json metrics = json::object(), stopped = json::object();
  for (const auto& name : metric_names(r)) {
    metrics[name] = stats_json(metric_column(r, name, true));
    if (incomplete > 0) stopped[name] = stats_json(metric_column(r, name, false));
  }
  j["metrics"] = metrics;
  j["metrics_stopped"] = stopped;
  json vars = json::object();
  const auto vnames = variable_names(r);
  for (std::size_t v = 0; v < vnames.size(); ++v) {
    std::vector<double> col;
    for (const auto& run : r.runs) col.push_back(v < run.draws.size() ? run.draws[v].value : std::nan(""));
    vars[vnames[v]] = stats_json(col);
  }
  j["variables"] = vars;
  const long w = worst_run(r);
  if (w >= 0) {
    const CampaignRun& wr = r.runs[static_cast<std::size_t>(w)];
    json failed = json::array(), draws = json::object();
    for (const auto& [k, p] : wr.checks)
      if (!p) failed.push_back(k);
    for (const auto& d : wr.draws) draws[d.variable] = d.value;
    j["worst_run"] = {{"index", wr.index}, {"pass", wr.pass}, {"severity", wr.severity}, {"failed_checks", failed},
                      {"draws", draws}, {"completed", wr.completed}, {"stop_reason", wr.stop_reason}};
  }
  std::vector<double> walls;
  std::vector<long> per_rank(static_cast<std::size_t>(std::max(r.ranks, 1)), 0);
  std::vector<double> busy(per_rank.size(), 0.0);
  for (const auto& run : r.runs) {
    walls.push_back(run.wall_s);
    const auto k = static_cast<std::size_t>(std::clamp(run.rank, 0, static_cast<int>(per_rank.size()) - 1));
    ++per_rank[k];
    busy[k] += run.run_s;
  }
  // How the runs spread over the ranks (handed out on request: ranks.hpp SharedCounter), and each
  // rank's summed run time: balanced, the busy times are equal and wall_s ≈ their sum / (ranks × threads).
  j["timing"] = {{"wall_s", r.wall_s}, {"runs_per_s", static_cast<double>(r.runs.size()) / std::max(r.wall_s, 1e-9)},
                 {"ranks", r.ranks}, {"threads_per_rank", r.threads}, {"run_loop_s", stats_json(walls)},
                 {"runs_per_rank", per_rank}, {"busy_s_per_rank", busy}};
  return j;
}

void write_campaign_h5(const CampaignResult& r, const json& stats, const json& provenance, const std::string& path) {
  core::write_file_atomic(path, campaign_h5_image(r, stats, provenance, path));
}

std::string campaign_h5_image(const CampaignResult& r, const json& stats, const json& provenance, const std::string& path) {
  core::h5::Writer w(path);
  w.attr("/", "format", "qsfv-campaign/1");
  w.attr("/", "name", r.spec.name);
  w.attr("/", "model", r.spec.model);
  w.attr("/", "scenario", r.spec.scenario);
  w.attr("/", "runs", static_cast<long>(r.runs.size()));
  w.attr("/", "seed", static_cast<std::int64_t>(r.spec.seed));  // exact: seeds are capped at 2^63 - 1
  w.attr("/", "qsfv_version", QSFV_VERSION);
  w.attr("/", "git_describe", core::git_describe());
  w.attr("/", "created", iso8601_now());
  w.attr("/", "campaign_json", r.spec.text);
  w.attr("/", "statistics_json", stats.dump());
  for (auto it = provenance.begin(); it != provenance.end(); ++it)
    w.attr("/provenance", it.key(), it.value().is_string() ? it.value().get<std::string>() : it.value().dump());
  const std::size_t N = r.runs.size();
  std::vector<double> index, pass, completed, t_end, wall, seed, severity;
  for (const auto& run : r.runs) {
    index.push_back(static_cast<double>(run.index));
    pass.push_back(run.pass ? 1 : 0);
    completed.push_back(run.completed ? 1 : 0);
    t_end.push_back(run.t_end);
    wall.push_back(run.wall_s);
    seed.push_back(static_cast<double>(run.disturbance_seed));
    severity.push_back(run.severity);
  }
  w.dataset("/runs/index", std::span<const double>(index));
  w.dataset("/runs/pass", std::span<const double>(pass));
  w.dataset("/runs/completed", std::span<const double>(completed));
  w.dataset("/runs/t_end", std::span<const double>(t_end));
  w.dataset("/runs/loop_wall_s", std::span<const double>(wall));
  w.dataset("/runs/disturbance_seed", std::span<const double>(seed));
  w.dataset("/runs/severity", std::span<const double>(severity));
  const auto vnames = variable_names(r), mnames = metric_names(r);
  std::vector<double> draws, metrics;
  json relative = json::array();
  for (const auto& run : r.runs)
    for (std::size_t v = 0; v < vnames.size(); ++v) draws.push_back(run.draws[v].value);
  if (!r.runs.empty())
    for (const auto& d : r.runs.front().draws) relative.push_back(d.relative);
  for (const auto& name : mnames) {
    const auto col = metric_column(r, name);
    metrics.insert(metrics.end(), col.begin(), col.end());
  }
  if (!vnames.empty()) {
    w.dataset("/runs/draws", N, vnames.size(), std::span<const double>(draws));
    w.attr("/runs/draws", "names", json(vnames).dump());
    w.attr("/runs/draws", "relative", relative.dump());
  }
  if (!mnames.empty()) {
    w.dataset("/runs/metrics", mnames.size(), N, std::span<const double>(metrics));
    w.attr("/runs/metrics", "names", json(mnames).dump());
    w.attr("/runs/metrics", "layout", "metrics x runs; NaN: not computed in that run");
  }
  json reasons = json::array();
  for (const auto& run : r.runs) reasons.push_back(run.stop_reason.substr(0, 200));
  w.attr("/runs", "stop_reasons", reasons.dump());
  return w.image();
}

}  // namespace verify
