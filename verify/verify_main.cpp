// verify — CVODE closed-loop verification of a QSF controller (README "verify").
#include "registry/registry.hpp"
#include "verify/campaign/campaign.hpp"
#include "verify/external/external.hpp"
#include "core/h5io.hpp"
#include "verify/campaign/ranks.hpp"
#include "verify/replay/replay.hpp"
#include "verify/run/run.hpp"
#include "verify/run/export.hpp"
#include "verify/structure_report.hpp"

#include "core/cli.hpp"
#include "core/process.hpp"
#include "core/files.hpp"
#include "verify/checks/checks.hpp"
#include "core/hash.hpp"
#include "core/text.hpp"

#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>

namespace {

using verify::InputError;

std::pair<std::string, double> parse_param(const std::string& s) {
  const auto eq = s.find('=');
  if (eq == std::string::npos || eq == 0) throw InputError("--param '" + s + "': expected NAME=VALUE");
  const std::string name = s.substr(0, eq), val = s.substr(eq + 1);
  char* end = nullptr;
  const double v = std::strtod(val.c_str(), &end);
  if (val.empty() || end == val.c_str() || *end != '\0') throw InputError("--param '" + s + "': value '" + val + "' is not a number");
  if (!std::isfinite(v)) throw InputError("--param '" + s + "': value '" + val + "' is not finite");
  return {name, v};
}

/// --param NAME=VALUE, each name at most once.
std::map<std::string, double> parse_params(const std::vector<std::string>& params) {
  std::map<std::string, double> pmap;
  for (const auto& p : params) {
    const auto [k, v] = parse_param(p);
    if (!pmap.emplace(k, v).second) throw InputError("--param " + k + " is given twice");
  }
  return pmap;
}

/// The command line as one string, each argument shell-quoted where needed (provenance).
std::string command_line(int argc, char** argv) {
  std::string s;
  for (int i = 0; i < argc; ++i) s.append(i ? " " : "").append(core::shell_word(argv[i]));
  return s;
}

/// A result file of another configuration is not overwritten silently (README "verify").
void refuse_foreign_overwrite(const std::filesystem::path& h5, const std::string& hash) {
  std::error_code ec;
  if (!std::filesystem::exists(h5, ec)) return;
  std::string theirs;
  try {
    const core::h5::Reader r(h5.string());
    if (r.has_attr("/", "config_hash")) theirs = r.attr_string("/", "config_hash");
  } catch (const std::exception&) {
    theirs = "(unreadable)";
  }
  if (theirs == hash) return;
  throw InputError(h5.string() + " exists and was written by a different configuration (config_hash " +
                   (theirs.empty() ? std::string("absent: an older qsfv") : theirs) + ", this run " + hash +
                   "): give --out another directory, or --force to overwrite it");
}

/// Two runs with one name would write the same files: refuse instead of keeping one silently.
void require_distinct_names(const std::vector<verify::Scenario>& scenarios) {
  for (std::size_t i = 0; i < scenarios.size(); ++i)
    for (std::size_t k = 0; k < i; ++k)
      if (scenarios[i].name == scenarios[k].name)
        throw InputError(core::field_where(scenarios[i].source, "name") + ": '" + scenarios[i].name + "' is also the name of " +
                         scenarios[k].source + " (both would write " + scenarios[i].model + "-" + scenarios[i].name +
                         ".*); give each scenario its own name");
}


/// n − Σ ρ_i: the states the output's chains do not cover (0: an exact linearization of all states).
long zero_dynamics_dim(const verify::RunData& r) {
  long covered = 0;
  for (int o : r.orders) covered += o;
  return static_cast<long>(r.x.cols()) - covered;
}

void print_table(const verify::RunData& r, std::ostream& os) {
  char line[512];
  os << "\n" << r.model << "/" << r.scenario << " (output " << r.output << ", orders";
  for (int o : r.orders) os << " " << o;
  if (!r.integral_poles.empty()) {
    os << ", integral action, poles";
    for (double p : r.integral_poles) os << " " << p;
  }
  os << ")  " << (r.pass ? "PASS" : "FAIL") << "\n";
  if (const long zd = zero_dynamics_dim(r); zd > 0)
    os << "  WARNING: output " << r.output << " is NOT a full linearization: zero dynamics of dimension " << zd
       << " (the checks judge z̃ only; the internal dynamics are neither linearized nor checked: verify --analyze)\n";
  if (!r.ideal) os << "  loop: " << r.loop << " (robustness run: linearity and decay are not checked)\n";
  std::snprintf(line, sizeof line, "  %-14s %14s %4s %12s  %-11s %-4s  ", "check", "value", "", "limit", "unit", "");
  os << line << "detail\n";
  for (const auto& c : r.checks) {  // (the detail streamed: a fixed buffer would cut it)
    std::snprintf(line, sizeof line, "  %-14s %14.6g %4s %12.6g  %-11s %-4s  ", c.name.c_str(), c.value, c.relation.c_str(),
                  c.limit, verify::check_unit(c, r).c_str(), c.pass ? "ok" : "FAIL");
    os << line << c.detail << "\n";
  }
  std::snprintf(line, sizeof line,
                "  solver %s rtol %.1e atol %.1e: %ld steps, %ld RHS evaluations, %ld QSF evaluations (%.2f per RHS, %s: %ld RHS, %ld root checks, %ld log samples), %.3f s wall\n",
                r.solver.method.c_str(), r.solver.rtol, r.solver.atol, r.solver.steps, r.solver.rhs_evals, r.solver.qsf_evals,
                r.solver.rhs_evals > 0 ? static_cast<double>(r.solver.qsf_evals) / static_cast<double>(r.solver.rhs_evals) : 0.0,
                r.solver.qsf_engine.c_str(), r.solver.qsf_evals_rhs, r.solver.qsf_evals_roots, r.solver.qsf_evals_log,
                r.solver.wall_s);
  os << line;
}

template <typename Model>
int analyze_and_print(const Model& model, bool json) {
  const qsf::Structure S = qsf::analyze(model);
  using Trait = registry::ModelTrait<Model>;
  std::vector<std::string> y, u;
  for (const auto& c : Trait::output_coordinates(model)) y.push_back(c.name);
  for (const auto& c : Trait::inputs()) u.push_back(c.name);
  if (json)
    std::cout << verify::structure_json(S).dump(2) << "\n";
  else
    verify::print_structure(S, std::cout, y, u);
  return S.supported ? 0 : 1;
}

/// "car: flat; sls: centre | load; …" for --help.
/// `--list-states`: the model's coordinates with units and meanings, per output, and its domain
/// indicators, as Markdown tables (the README's tables are this output).
template <typename Model>
void print_coordinates(std::ostream& os) {
  using Trait = registry::ModelTrait<Model>;
  auto cell = [](const std::string& text) {  // a '|' (as in |cos φ|) would end the table cell
    std::string out;
    for (const char c : text) out += c == '|' ? std::string("\\|") : std::string(1, c);
    return out;
  };
  auto table = [&](const char* title, const std::vector<registry::Coordinate>& cs, const char* sym) {
    os << "**" << Model::name << " — " << title << "**\n\n| # | name | unit | meaning |\n|---|---|---|---|\n";
    for (std::size_t i = 0; i < cs.size(); ++i)
      os << "| " << sym << i + 1 << " | `" << cs[i].name << "` | " << cs[i].unit << " | " << cell(cs[i].meaning) << " |\n";
    os << "\n";
  };
  os << "frame: " << Trait::frame << "\n\n";
  table("state x", Trait::states(), "x");
  table("input u", Trait::inputs(), "u");
  for (const auto& o : Trait::outputs())
    table(("output y (" + o + ")").c_str(), Trait::output_coordinates(Trait::with_output(Model{}, o)), "y");
  os << "**" << Model::name << " — domain indicators** (the run stops when one falls below its threshold)\n\n"
     << "| name | threshold | meaning |\n|---|---|---|\n";
  for (const auto& i : Trait::indicators()) os << "| `" << i.name << "` | " << i.threshold << " | " << cell(i.description) << " |\n";
}

/// `--list-params`: the model's parameters (name, default, unit, meaning, accepted range) as a
/// Markdown table (the README's per-model tables are this output).
template <typename Model>
void print_params(std::ostream& os) {
  const models::ParamList defaults = Model{}.params();
  os << "**" << Model::name << " — parameters** (`--param NAME=VALUE`: plant and controller; `--plant-param`: the plant only)\n\n"
     << "| name | default | unit | meaning | accepted |\n|---|---|---|---|---|\n";
  for (std::size_t i = 0; i < Model::param_specs.size(); ++i) {
    const models::ParamSpec& p = Model::param_specs[i];
    os << "| `" << p.name << "` | " << core::fmt_g(defaults[i].second) << " | " << p.unit << " | " << p.meaning << " | "
       << (p.lo_closed ? "[" : "(") << core::fmt_g(p.lo) << ", " << core::fmt_g(p.hi) << "] |\n";
  }
}

std::string output_choices() {
  std::string s;
  for (const auto& m : registry::model_names()) {
    std::string o = registry::outputs_text(m);
    for (std::size_t p; (p = o.find(", ")) != std::string::npos;) o.replace(p, 2, " | ");
    s += (s.empty() ? "" : "; ") + m + ": " + o;
  }
  return s;
}

/// --output must name one of the model's outputs.
void check_output(const std::string& model, const std::string& output) {
  registry::visit_model(model, [&]<typename M>(std::type_identity<M>) {
    try {
      (void)registry::ModelTrait<M>::with_output(M{}, output);
    } catch (const models::ParamError& e) {
      throw InputError("--output " + output.substr(0, 60) + ": " + e.what() + " (outputs of " + model + ": " +
                       registry::outputs_text(model) + ")");
    }
  });
}

std::string disturbance_field_list() {
  std::string s;
  for (const auto& f : verify::disturbance_fields()) s += (s.empty() ? "" : ", ") + f;
  return s;
}

/// --wind / --wind-direction / --gusts / --noise, then each --disturbance NAME=VALUE, as disturbance
/// fields (validated when the run applies them; a field given twice is an error).
std::vector<std::pair<std::string, double>> disturbance_overrides(std::optional<double> wind, std::optional<double> direction,
                                                                  std::optional<double> gusts, std::optional<double> noise,
                                                                  const std::vector<std::string>& fields) {
  std::vector<std::pair<std::string, double>> d;
  auto add = [&](const std::string& k, double v, const std::string& where) {
    for (const auto& [name, value] : d)
      if (name == k) throw InputError(where + ": disturbance field " + k + " is given twice");
    verify::DisturbanceSpec scratch;
    verify::set_disturbance_field(scratch, k, v, where);  // its range, named after the option given
    d.emplace_back(k, v);
  };
  if (wind) add("wind_speed", *wind, "--wind");
  if (direction) add("wind_direction", *direction, "--wind-direction");
  if (gusts) add("gust_w20", *gusts, "--gusts");
  if (noise) add("noise_std", *noise, "--noise");
  for (const auto& f : fields) {
    const auto eq = f.find('=');
    const std::string where = "--disturbance '" + f.substr(0, 60) + "'";
    if (eq == std::string::npos || eq == 0 || eq + 1 == f.size()) throw InputError(where + ": expected NAME=VALUE");
    double v = 0;
    try {
      std::size_t used = 0;
      v = std::stod(f.substr(eq + 1), &used);
      if (used != f.size() - eq - 1) throw std::invalid_argument("trailing");
    } catch (const std::exception&) {
      throw InputError(where + ": VALUE must be a number");
    }
    add(f.substr(0, eq), v, where);
  }
  return d;
}

/// Write one run (the replayed worst run, or --replay i) as DIR/<stem>.h5 + .json.
std::string write_one_run(core::OutputDir& out, const verify::RunData& r, const std::string& stem) {
  const auto h5 = out.file(stem + ".h5"), js = out.file(stem + ".json");
  out.stage(h5, verify::run_h5_image(r, h5.string()));
  out.stage(js, verify::run_summary_json(r).dump(2) + "\n");
  return h5.string();
}

struct CampaignArgs {
  std::string file;
  long runs = -1, replay = -1;
  std::string replay_text;  ///< --replay: a run index with --campaign, else a log file
  std::string columns, time_unit;  ///< --replay LOG: its column map, its time unit
  std::optional<std::uint64_t> seed;
  int threads = 0;
  double max_failing = 0;
};

bool make_report(const std::vector<std::string>& files, const std::string& out, bool quiet);

/// --columns / --time-unit: how the log's columns map onto the model (verify/replay/log_map.hpp).
verify::LogMap log_map_of(const CampaignArgs& c) {
  verify::LogMap map;
  if (!c.columns.empty()) map = verify::parse_log_map(c.columns.ends_with(".json") ? core::shipped_path(c.columns) : c.columns);
  if (!c.time_unit.empty()) {
    verify::seconds_per(c.time_unit, "--time-unit");
    map.time_unit = c.time_unit;
  }
  return map;
}

void print_replay(const verify::ReplayResult& r, const std::string& log, const verify::Scenario& sc) {
  std::cout << "replay of " << log << " (" << r.samples << " samples) against the exact QSF of " << sc.model << "/" << sc.name << "  "
            << (r.pass ? "PASS" : "FAIL") << "\n";
  for (const auto& c : r.checks) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "  %-15s %14.6g %-6s %-2s %12.6g  %s  ", c.name.c_str(), c.value, verify::check_unit(c, r.run).c_str(),
                  c.relation.c_str(), c.limit, c.pass ? "ok  " : "FAIL");
    std::cout << buf << c.detail << "\n";
  }
}

/// verify --replay LOG: the logged inputs against the exact QSF (README "Replaying a log"); writes
/// DIR/<model>-replay-<log>.json and .h5 (the log as a run, with /u_qsf, for report's figures).
int replay_job(const verify::Scenario& sc, const std::string& log, const verify::RunOptions& opt, const CampaignArgs& camp,
               const std::string& out_dir, bool quiet, bool report) {
  core::OutputDir out(out_dir);  // proven writable before the work
  const verify::ReplayResult r = verify::replay_log(sc, log, opt, log_map_of(camp));
  std::string stem = std::filesystem::path(log).filename().stem().string();
  if (stem.empty()) stem = std::filesystem::path(log).parent_path().filename().string();  // "dir/"
  if (!core::is_safe_name(stem)) stem = "log";
  const std::string base = sc.model + "-replay-" + stem;
  const auto js = out.file(base + ".json"), h5 = out.file(base + ".h5");
  out.stage(js, r.summary.dump(2) + "\n");
  out.stage(h5, verify::run_h5_image(r.run, h5.string()));
  out.commit();
  const std::string report_dir = (std::filesystem::path(out_dir) / "report").string();
  if (quiet) {
    std::cout << r.summary.dump(2) << "\n";
  } else {
    print_replay(r, log, sc);
    for (const auto& note : r.notes) std::cout << "  log: " << note << "\n";
    std::cout << "wrote " << js.string() << " and " << h5.string() << "\nnext: " << core::job_command("report") << " "
              << core::shell_word(h5.string()) << " --out " << core::shell_word(report_dir)
              << "   (u_log against u_QSF per input, their difference, margins)\n";
  }
  if (report && !make_report({h5.string()}, report_dir, quiet)) return core::kExitIo;
  return r.pass ? core::kExitPass : core::kExitCheckFailed;
}

/// The campaign's file stem: its name, and with --gains the poles' hash, so that the campaign of
/// other gains never replaces the campaign of the scenario's own poles.
std::string campaign_stem(const verify::CampaignSpec& spec, const verify::RunOptions& opt) {
  std::string stem = spec.name;
  if (opt.poles) stem += "-gains-" + core::fnv1a64_hex(verify::poles_to_json(*opt.poles).dump()).substr(0, 8);
  if (opt.integral_pole) stem += "-integral-" + core::fnv1a64_hex(core::fmt_g(*opt.integral_pole)).substr(0, 8);
  else if (opt.integral && !opt.poles) stem += "-integral";
  if (opt.no_integral) stem += "-no-integral";
  return stem;
}

/// " --gains FILE" when the campaign runs other gains (for the printed commands).
std::string gains_words(const verify::RunOptions& opt) {
  std::string w = opt.poles ? " --gains " + core::shell_word(opt.poles_source) : std::string();
  if (opt.integral_pole) w += " --integral-pole " + core::fmt_g(*opt.integral_pole);
  else if (opt.integral && !opt.integral_poles) w += " --integral";
  if (opt.no_integral) w += " --no-integral";
  return w;
}

/// Rank 0: the campaign files, the worst run replayed, the summary; the exit code (errors are
/// reported here so that the other ranks, waiting for the code, never hang).
int write_campaign(const verify::CampaignSpec& spec, const verify::CampaignResult& res, const verify::Scenario& base,
                   const verify::RunOptions& opt, core::OutputDir& out, const CampaignArgs& a, const std::string& model) {
  try {
    const nlohmann::json stats = verify::campaign_statistics(res);
    const std::string stem = campaign_stem(spec, opt);
    const auto h5 = out.file(stem + ".campaign.h5"), js = out.file(stem + ".campaign.json");
    out.stage(h5, verify::campaign_h5_image(res, stats, opt.provenance, h5.string()));
    out.stage(js, stats.dump(2) + "\n");
    std::string worst_file;
    const long w = verify::worst_run(res);
    if (w >= 0) {  // the worst run replayed alone: its full qsfv-run file, for report
      const verify::RunSetup s = verify::setup_run(spec, base, opt, w);
      worst_file = write_one_run(out, verify::run_scenario(s.scenario, s.options), stem + "-run" + std::to_string(w));
    }
    out.commit();
    const double ff = stats["failing_fraction"].get<double>();
    char buf[300];
    std::snprintf(buf, sizeof buf, "campaign %s: %ld runs on %d rank(s) x %d thread(s) in %.1f s (%.2f runs/s); failing %.1f %% (%ld)\n",
                  spec.name.c_str(), static_cast<long>(res.runs.size()), res.ranks, res.threads, res.wall_s,
                  res.runs.size() / std::max(res.wall_s, 1e-9), 100 * ff, stats["failing_count"].get<long>());
    std::cout << buf << "wrote " << h5.string() << " (qsfv-campaign/1) and " << js.string() << " (statistics)\n";
    if (w >= 0)
      std::cout << "worst run " << w << " (replayed): " << worst_file << "\nnext: " << core::job_command("report") << " " << core::shell_word(h5.string()) << " "
                << core::shell_word(worst_file) << " --out " << core::shell_word((std::filesystem::path(out.path()) / "report").string())
                << "\n      " << core::job_command("verify") << " --model " << model
                << " --campaign " << core::shell_word(a.file) << gains_words(opt) << " --replay " << w
                << "   (rerun it alone)\n";
    return ff <= a.max_failing ? core::kExitPass : core::kExitCheckFailed;
  } catch (...) {
    return core::exit_code_of("verify", std::current_exception(), true);
  }
}

/// verify --campaign FILE [--runs N] [--seed S] [--replay I] (README "Campaigns").
int campaign_job(const std::string& model, const CampaignArgs& a, const verify::RunOptions& opt,
                 const std::string& out_dir, bool quiet, const verify::ranks::World& world) {
  verify::CampaignSpec spec = verify::load_campaign_for(a.file, model);
  verify::apply_overrides(spec, a.runs >= 0 ? std::optional<long>(a.runs) : std::nullopt,
                          a.seed);
  const verify::Scenario base = verify::campaign_base_scenario(spec);
  std::map<std::string, double> limits(spec.limits.begin(), spec.limits.end());
  verify::check_limits(model, limits, a.file);
  if (a.replay >= 0) {
    if (a.replay >= spec.runs)
      throw InputError("--replay " + std::to_string(a.replay) + ": the campaign has runs 0 … " + std::to_string(spec.runs - 1));
    if (world.size > 1) throw InputError("--replay: one run, no mpirun needed");
    core::OutputDir out(out_dir);  // proven writable before the work
    const verify::RunSetup s = verify::setup_run(spec, base, opt, a.replay);
    verify::RunData r = verify::run_scenario(s.scenario, s.options);
    const std::string h5 = write_one_run(out, r, campaign_stem(spec, opt) + "-run" + std::to_string(a.replay));
    out.commit();
    if (!quiet) print_table(r, std::cout);
    std::cout << "\nreplayed run " << a.replay << " of campaign " << spec.name << " → " << h5
              << "\nnext: " << core::job_command("report") << " " << core::shell_word(h5) << " --out "
              << core::shell_word((std::filesystem::path(out_dir) / "report").string()) << "\n";
    return r.pass ? core::kExitPass : core::kExitCheckFailed;
  }
  // Every run's plant and controller are built before any work: a value a run cannot use is bad
  // input naming the file, the variable and the first such run (exit 2, nothing written).
  for (long i = 0; i < spec.runs; ++i) {
    const verify::RunSetup s = verify::setup_run(spec, base, opt, i);
    verify::check_run_setup(s.scenario, s.options);
  }
  std::optional<core::OutputDir> out;
  std::exception_ptr refused;
  if (world.rank == 0) try {
      out.emplace(out_dir);  // proven writable before the runs
    } catch (...) {
      refused = std::current_exception();
    }
  if (verify::ranks::broadcast(world, refused ? 1 : 0)) {  // every rank stops, none waits for rank 0
    verify::ranks::mark_failure_agreed();
    if (refused) std::rethrow_exception(refused);
    throw InputError("--out: refused on rank 0 (rank 0 names the reason)");
  }
  const verify::CampaignResult res = verify::run_campaign(spec, base, opt, world, a.threads, {true, 5.0});
  // Rank 0 writes; every rank then exits with rank 0's code (mpirun reports the first non-zero).
  int rc = core::kExitPass;
  if (world.rank == 0) rc = write_campaign(spec, res, base, opt, *out, a, model);
  return verify::ranks::broadcast(world, rc);
}

/// Every option of the command line, as given (an empty optional: not given; RunOptions holds the
/// resolved optionals).
struct CliArgs {
  std::string model;
  std::vector<std::string> scenarios, params, plant_params, disturbance;
  // Not given = empty (a given -1 is a value, and refused where it makes no sense).
  std::optional<double> control_rate, control_delay, rotor_lag, wind, wind_direction, gusts, noise, integral_pole;
  std::string actuator, gains_file, out_dir = "qsfv-out", method, output, dump, controller, export_dir;
  std::optional<int> airmode;
  double rtol = 0, atol = 0;
  bool quiet = false, analyze = false, json = false, list = false, force = false, list_models = false,
       list_states = false, integral = false, no_integral = false, list_campaigns = false, list_params = false,
       report = false, export_float = false;
  verify::ExternalIsolation isolation;
  CampaignArgs camp;
};

std::string default_scenarios_text() {
  std::string defaults;
  for (const auto& m : registry::model_names()) {
    defaults += (defaults.empty() ? "" : "; ") + m;
    for (const auto& s : verify::default_scenario_names(m)) defaults += " " + s;
  }
  return defaults;
}

/// The model, scenarios, solver, parameters and the informational flags.
void add_run_options(CLI::App& app, CliArgs& a) {
  app.add_option("--model", a.model, registry::model_choices() + " (required unless a --scenario FILE.json, --campaign or --gains file names it)")->check(CLI::IsMember(registry::model_names()));
  app.add_flag("--list-models", a.list_models, "list the registered models (name and summary) and exit");
  app.add_flag("--list-states", a.list_states,
               "print the model's state, input and output coordinates (name, unit, meaning), its frame and its\n"
               "domain indicators as Markdown tables, and exit");
  app.add_flag("--report", a.report,
               "after the runs, write their Markdown/HTML report with figures to OUT/report (the report job; one page\n"
               "for the first look)");
  app.add_flag("--list-params", a.list_params,
               "print the model's parameters (name, default, unit, meaning, accepted range) as a Markdown table, and exit");
  app.add_option("--scenario", a.scenarios, "built-in scenario name or FILE.json (repeatable; default: " + default_scenarios_text() + ")");
  app.add_option("--gains", a.gains_file,
                 "poles file (qsfv-gains/1, as written by gain_opt) overriding the scenario's; with --campaign, every run's");
  app.add_flag("--integral", a.integral,
               "integral action on every output chain: xi = integral of (y - y_d) dt, one extra pole per chain — the "
               "scenario's \"integral\" poles, else each chain's slowest pole (continuous loop: xi integrated with the "
               "plant; sampled: xi += T e per sample)");
  app.add_flag("--no-integral", a.no_integral, "no integral action, even where the scenario or the gains file asks for it");
  app.add_option("--integral-pole", a.integral_pole, "with integral action: this pole [1/s, < 0] on every chain (implies --integral)")
      ->check(core::cli::finite_in(-1e6, 0.0));
  app.add_option("--rtol", a.rtol, "CVODE relative tolerance in (0, 0.1] (default: scenario's, 1e-10)")
      ->check(core::cli::finite_in(0.0, 0.1));
  app.add_option("--atol", a.atol, "CVODE absolute tolerance in (0, 1] (default: scenario's, 1e-12)")
      ->check(core::cli::finite_in(0.0, 1.0));
  app.add_option("--method", a.method,
                 "the loop's integrator: auto | adams | bdf | erk | arkode-erk (default: the scenario's, auto = CVODE "
                 "Adams for the continuous loop, erk — Dormand-Prince 5(4) — for a sampled one; arkode-erk: the same "
                 "table through ARKODE, a cross-check)")
      ->check(CLI::IsMember({"auto", "adams", "bdf", "erk", "arkode-erk"}));
  app.add_option("--out", a.out_dir, "output directory")->capture_default_str();
  app.add_option("--output", a.output, "the output to control (default: the model's first): " + output_choices());
  app.add_option("--param", a.params, "model parameter NAME=VALUE (repeatable), e.g. --param m_C=0");
  app.add_flag("--quiet", a.quiet, "print the JSON summaries on stdout instead of the table and the progress line (files are written either way)");
  app.add_flag("--analyze", a.analyze, "print the QSFA structure analysis and exit");
  app.add_flag("--json", a.json, "with --analyze: print it as JSON");
  app.add_flag("--list", a.list, "list the built-in scenarios of the model and exit");
  app.add_option("--dump-scenario", a.dump, "print the JSON of a built-in scenario (a starting point for your own) and exit");
  app.add_flag("--force", a.force,
               "overwrite result files written by a different configuration (scenario, gains, parameters, output)");
}

/// The loop that flies: sampled control, mismatch, actuators, disturbances (docs/verify.md, "Robustness runs").
void add_robustness_options(CLI::App& app, CliArgs& a) {
  app.add_option("--plant-param", a.plant_params,
                 "plant-only parameter NAME=VALUE or NAME=+P% / NAME=-P% (repeatable): the controller keeps the\n"
                 "nominal value (model mismatch), e.g. --plant-param m_L=+20%");
  app.add_option("--actuator", a.actuator,
                 "ideal | clip | px4 (rotor models; default: the scenario's, ideal): clip sends the controller\n"
                 "output through the PX4 mixer and clips each rotor command to [0, 1] (thesis 3.18); px4 is PX4's\n"
                 "control allocation (sequential desaturation: thrust shifted, roll/pitch reduced, yaw last)")
      ->check([](const std::string& s) {
        return verify::actuator_kind(s) ? std::string() : "unknown actuator " + core::printable(s) + " (known: " + verify::kActuatorChoices + ")";
      });
  app.add_option("--airmode", a.airmode, "PX4's MC_AIRMODE for --actuator px4: 0 disabled (default), 1 roll/pitch, 2 roll/pitch/yaw")
      ->check(CLI::IsMember({0, 1, 2}));
  app.add_option("--control-rate", a.control_rate,
                 "sampled-data controller: evaluate the QSF at this rate [Hz] and hold its input (zero-order\n"
                 "hold); default: the scenario's control.rate, else continuous");
  app.add_option("--control-delay", a.control_delay,
                 "computational delay [control periods, may be fractional] between a sample and the input it\n"
                 "produces; needs a control rate; default: the scenario's control.delay, else 0");
  app.add_option("--rotor-lag", a.rotor_lag,
                 "first-order rotor time constant [s] of the rotors (needs --actuator px4 or clip and a control rate)");
  app.add_option("--wind", a.wind, "mean horizontal wind speed [m/s] (drag acts on the drone and the load; rotor models)");
  app.add_option("--wind-direction", a.wind_direction, "direction the wind blows towards [deg, clockwise from north], default 0");
  app.add_option("--gusts", a.gusts, "Dryden turbulence (MIL-F-8785C low altitude) with this wind speed at 20 ft, W20 [m/s]");
  app.add_option("--noise", a.noise, "measurement noise: standard deviation added to every state the sampled controller sees");
  app.add_option("--disturbance", a.disturbance,
                 "disturbance field NAME=VALUE (repeatable): " + disturbance_field_list() + "\n(docs/verify.md, \"Robustness runs\")");
}

/// External controllers, log replay and campaigns.
void add_external_and_campaign_options(CLI::App& app, CliArgs& a) {
  app.add_option("--controller", a.controller,
                 "verify an external implementation: a shared library with the C ABI of qsfv/external_controller.h\n"
                 "drives the loop; adds the check `agreement` (its input against the exact QSF along the exact loop\n"
                 "and at 1000 states around it) and `degradation` against the exact loop (docs/verify.md, \"External controllers\")");
  app.add_flag("--isolate", a.isolation.isolate,
               "with --controller: run the library in a child process, so that a crash, an exit or a hang in it is\n"
               "reported (time, state, signal) instead of taking verify down; a new process serves the next call");
  app.add_option("--isolate-timeout", a.isolation.call_timeout, "with --isolate: seconds one call may take before the child is killed\n"
                 "(loading the library may take up to 60 s, or this, whichever is longer)")
      ->check(CLI::Range(1e-3, 3600.0))
      ->capture_default_str();
  app.add_option("--export", a.export_dir,
                 "write the scenario's exact QSF (model, output, parameters, gains) as standalone C99 into DIR:\n"
                 "qsf_<model>.h and .c (only <math.h>, no heap, a status instead of NaN, the --controller ABI\n"
                 "included); nothing is integrated. Check it: compile it with cc -shared and run the same scenario\n"
                 "with --controller (docs/export.md)")
      ->type_name("DIR");
  app.add_flag("--export-float", a.export_float, "with --export: single precision throughout (as PX4 computes)");
  app.add_option("--campaign", a.camp.file,
                 "run a campaign: a shipped one by NAME (--list-campaigns) or FILE.json (qsfv-campaign-spec/1: N runs\n"
                 "with drawn parameters, offsets, rates, disturbances, or a grid); writes DIR/<name>.campaign.h5 and\n"
                 ".campaign.json (docs/verify.md, \"Campaigns\")");
  app.add_flag("--list-campaigns", a.list_campaigns, "list the shipped campaigns (name, model, runs, description) and exit");
  app.add_option("--runs", a.camp.runs, "with --campaign: number of runs (overrides the file)")->check(CLI::Range(1L, 100000L));
  app.add_option("--seed", a.camp.seed, "with --campaign: seed (overrides the file)")->check(CLI::Range(std::uint64_t{0}, verify::kMaxSeed));
  app.add_option("--replay", a.camp.replay_text,
                 "with --campaign: rerun run I alone and write its full qsfv-run file; without: a logged flight\n"
                 "(LOG.csv or LOG.h5 of t, x, u, or a directory of per-topic CSVs from pyulog's ulog2csv) checked against\n"
                 "the exact QSF of the scenario; writes DIR/<model>-replay-<log>.json and .h5 (docs/verify.md, \"Replaying a log\")");
  app.add_option("--columns", a.camp.columns,
                 "with --replay LOG: which log column holds which coordinate, NAME=COLUMN,... (t=timestamp,thrust=T) or\n"
                 "MAP.json (qsfv-log-map/1: scales, a quaternion turned into the Euler angles, topics of a ulog2csv directory)");
  app.add_option("--time-unit", a.camp.time_unit, "with --replay LOG: the unit of the log's time column: s (default), ms, us (PX4), ns");
  app.add_option("--threads", a.camp.threads, "with --campaign: OpenMP threads per process (default: all cores)")
      ->check(CLI::Range(1, 1024));
  app.add_option("--max-failing", a.camp.max_failing,
                 "with --campaign: exit 0 when at most this fraction of runs fails (default 0)")
      ->check(core::cli::finite_in(0.0, 1.0, /*lo_closed=*/true));  // NaN passes CLI::Range
}

/// --list-states, --dump-scenario, --list: print and return the exit code; nullopt otherwise.
std::optional<int> listing_job(const CliArgs& a) {
  if (a.list_states) {
    registry::visit_model(a.model, []<typename M>(std::type_identity<M>) { print_coordinates<M>(std::cout); });
    return 0;
  }
  if (a.list_params) {
    registry::visit_model(a.model, []<typename M>(std::type_identity<M>) { print_params<M>(std::cout); });
    return 0;
  }
  if (!a.dump.empty()) {
    std::cout << verify::builtin_scenario_text(a.model, a.dump);
    return 0;
  }
  if (!a.list) return std::nullopt;
  for (const auto& n : verify::builtin_scenario_names(a.model)) std::cout << n << "  " << verify::builtin_scenario(a.model, n).description << "\n";
  return 0;
}

/// --analyze [--json]: the QSFA structure of the model with --param and --output.
int analyze_job(const CliArgs& a, const std::map<std::string, double>& pmap) {
  return registry::visit_model(a.model, [&]<typename M>(std::type_identity<M>) {
    M m;
    for (const auto& [k, v] : pmap) m = m.with_param(k, v);
    if (!a.output.empty()) m = registry::ModelTrait<M>::with_output(m, a.output);
    return analyze_and_print(m, a.json);
  });
}

/// Options that only make sense together (exit 2 otherwise); parses --replay I with --campaign.
void check_combinations(CliArgs& a, const CLI::App& app, const verify::ranks::World& world) {
  CampaignArgs& camp = a.camp;
  if (!camp.file.empty() && !camp.replay_text.empty()) {
    std::size_t used = 0;
    try {
      camp.replay = std::stol(camp.replay_text, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != camp.replay_text.size() || camp.replay < 0)
      throw InputError("--replay '" + camp.replay_text.substr(0, 40) + "': with --campaign, a run index (0, 1, …)");
  }
  if (camp.file.empty() && (camp.runs >= 0 || camp.seed || camp.threads > 0 || camp.max_failing > 0))
    throw InputError("--runs, --seed, --threads and --max-failing need --campaign FILE");
  if (a.controller.empty() && (a.isolation.isolate || app.count("--isolate-timeout")))
    throw InputError("--isolate and --isolate-timeout need --controller LIB");
  if (camp.file.empty() && world.size > 1) throw InputError("mpirun: only --campaign runs across ranks");
  if ((app.count("--columns") || app.count("--time-unit")) && (camp.replay_text.empty() || !camp.file.empty()))
    throw InputError("--columns and --time-unit describe a log: they need --replay LOG (without --campaign)");
  if (app.count("--columns") && camp.columns.empty()) throw InputError("--columns '': give NAME=COLUMN,... or MAP.json");
  if (app.count("--time-unit") && camp.time_unit.empty()) throw InputError("--time-unit '': give s, ms, us or ns");
  if (!camp.replay_text.empty() && camp.file.empty() && !a.controller.empty())
    throw InputError("--replay LOG judges the logged inputs against the exact QSF; --controller does not apply (run it without --replay)");
  if (app.count("--export") && a.export_dir.empty()) throw InputError("--export '': give the directory to write the C files into");
  if (a.export_float && a.export_dir.empty()) throw InputError("--export-float needs --export DIR");
  if (!a.export_dir.empty() && (!a.controller.empty() || !camp.file.empty() || !camp.replay_text.empty() || a.report))
    throw InputError("--export DIR writes the QSF as C and runs nothing: --controller, --campaign, --replay and --report do not apply");
  if (!camp.file.empty() && (!a.scenarios.empty() || a.analyze))
    throw InputError("--campaign: the campaign file names the scenario; --scenario/--analyze do not apply");
}

/// The --plant-param values, each name once.
std::vector<verify::PlantOverride> plant_overrides(const std::vector<std::string>& given) {
  std::vector<verify::PlantOverride> out;
  for (const auto& p : given) {
    verify::PlantOverride o = verify::parse_plant_override(p);
    for (const auto& k : out)
      if (k.name == o.name) throw InputError("--plant-param " + k.name + " is given twice");
    out.push_back(std::move(o));
  }
  return out;
}

/// What every result file records of how it was asked for (docs/verify.md, "Provenance").
void add_provenance(verify::RunOptions& opt, const CliArgs& a, const std::map<std::string, double>& pmap, int argc, char** argv) {
  opt.provenance["command_line"] = command_line(argc, argv);
  opt.provenance["param_overrides"] = nlohmann::json(pmap).dump();
  opt.provenance["output_override"] = a.output;
  if (opt.control_rate) opt.provenance["control_rate_override"] = *opt.control_rate;
  if (opt.control_delay) opt.provenance["control_delay_override"] = *opt.control_delay;
  if (!opt.plant_params.empty()) opt.provenance["plant_param_overrides"] = nlohmann::json(a.plant_params).dump();
  if (!opt.disturbance.empty()) opt.provenance["disturbance_overrides"] = nlohmann::json(opt.disturbance).dump();
  if (opt.rotor_lag) opt.provenance["rotor_lag_override"] = *opt.rotor_lag;
  if (opt.actuator) opt.provenance["actuator_override"] = verify::actuator_name(*opt.actuator);
  if (opt.airmode) opt.provenance["airmode_override"] = *opt.airmode;
}

/// The run options the command line asks for, resolved once.
verify::RunOptions run_options(const CliArgs& a, const std::map<std::string, double>& pmap, int argc, char** argv) {
  verify::RunOptions opt;
  if (a.rtol > 0) opt.rtol = a.rtol;
  if (a.atol > 0) opt.atol = a.atol;
  if (!a.method.empty()) opt.method = a.method;
  if (!a.output.empty()) opt.output = a.output;
  opt.params = pmap;
  opt.control_rate = a.control_rate;
  if (!a.actuator.empty()) opt.actuator = verify::parse_actuator(a.actuator, "--actuator");
  opt.airmode = a.airmode;
  opt.control_delay = a.control_delay;
  opt.rotor_lag = a.rotor_lag;
  opt.disturbance = disturbance_overrides(a.wind, a.wind_direction, a.gusts, a.noise, a.disturbance);
  opt.plant_params = plant_overrides(a.plant_params);
  opt.integral = a.integral || a.integral_pole.has_value();
  if (a.no_integral && opt.integral) throw InputError("--no-integral: contradicts --integral / --integral-pole");
  opt.no_integral = a.no_integral;
  if (a.integral_pole) {
    if (!(*a.integral_pole < 0)) throw InputError("--integral-pole: must be negative (Hurwitz), got " + core::fmt_g(*a.integral_pole));
    opt.integral_pole = *a.integral_pole;
  }
  opt.progress = !a.quiet;
  if (!a.controller.empty()) {
    core::keep_stdout_for_results();  // what the library prints goes to stderr, never into results on stdout
    opt.external = std::make_shared<const verify::ExternalLibrary>(a.controller, a.isolation);
    opt.provenance["controller"] = opt.external->describe();
  }
  if (!a.gains_file.empty()) {
    const auto g = verify::load_gains_file(a.gains_file);
    if (g.model != a.model) throw InputError(core::field_where(a.gains_file, "model") + ": gains are for " + core::printable(g.model) + ", not '" + a.model + "'");
    opt.poles = g.poles;
    opt.poles_source = a.gains_file;
    if (!g.integral_poles.empty() && !a.integral_pole) opt.integral_poles = g.integral_poles, opt.integral = true;
    opt.provenance["gains_file"] = std::filesystem::absolute(a.gains_file).string();
    opt.provenance["gains_json"] = core::read_input_file(a.gains_file);
  }
  add_provenance(opt, a, pmap, argc, argv);
  return opt;
}

/// The scenarios through verify: run them all, then write DIR/<stem>.h5 + .json each, print.
/// --report: the report job (the binary beside this one, a separate program: verify does not link
/// the reports layer) on the runs just written; its output goes to OUT/report.log. False when it
/// cannot run or fails (the runs stay written).
bool make_report(const std::vector<std::string>& files, const std::string& out, bool quiet) {
  const std::string exe = core::job_executable("report");
  if (exe.empty()) {
    std::cerr << "verify: --report: no report program beside verify (build it: ./qsfv report --help)\n";
    return false;
  }
  std::vector<std::string> argv{exe};
  argv.insert(argv.end(), files.begin(), files.end());
  argv.insert(argv.end(), {"--out", out, "--quiet"});
  std::filesystem::create_directories(out);
  const std::string log = (std::filesystem::path(out) / "report.log").string();
  const int status = core::wait_process(core::spawn_process(argv, std::filesystem::current_path(), log));
  if (!core::exited_ok(status)) {
    std::cerr << "verify: --report: the report failed (" << core::describe_status(status) << "); see " << log << "\n";
    return false;
  }
  if (!quiet) std::cout << "report: " << (std::filesystem::path(out) / "index.html").string() << "  (and index.md)\n";
  return true;
}

int scenarios_job(const CliArgs& a, const std::vector<verify::Scenario>& list_sc, const verify::RunOptions& opt,
                  bool overridden) {
  // --out is proven writable before any work; a failed invocation removes what it wrote.
  core::OutputDir out(a.out_dir);
  // A run with overrides gets its own file name, <model>-<scenario>-<first 8 hex digits of its
  // config_hash>, so it never replaces the plain run; a file of the same name but another
  // configuration (e.g. a user scenario named like a built-in) is refused without --force.
  auto stem_of = [&](const verify::Scenario& sc) {
    return sc.model + "-" + sc.name + (overridden ? "-" + verify::config_hash(sc, opt).substr(0, 8) : std::string());
  };
  if (!a.force)
    for (const auto& sc : list_sc) refuse_foreign_overwrite(out.file(stem_of(sc) + ".h5"), verify::config_hash(sc, opt));
  // Run everything first, so that bad input leaves no files behind.
  std::vector<verify::RunData> runs;
  for (const auto& sc : list_sc) runs.push_back(verify::run_scenario(sc, opt));
  bool all = true;
  std::string files;
  std::vector<std::string> written;
  nlohmann::json all_json = nlohmann::json::array();
  for (std::size_t i = 0; i < runs.size(); ++i) {
    written.push_back(write_one_run(out, runs[i], stem_of(list_sc[i])));
    files += " " + core::shell_word(written.back());
    if (a.quiet) all_json.push_back(verify::run_summary_json(runs[i]));
    if (!a.quiet) print_table(runs[i], std::cout);
    all = all && runs[i].pass;
  }
  out.commit();  // every file of this invocation at once, or none (the previous ones stay)
  if (!a.quiet)
    std::cout << "\nwrote " << runs.size() << " run(s) to " << a.out_dir << "/  — " << (all ? "all checks pass" : "SOME CHECKS FAILED")
              << (!runs.empty() && zero_dynamics_dim(runs.front()) > 0
                      ? " (of the linearized coordinates only: output " + runs.front().output + " leaves zero dynamics of dimension " +
                            std::to_string(zero_dynamics_dim(runs.front())) + ")"
                      : std::string())
              << "\nnext: " << core::job_command("report") << files << " --out "
              << core::shell_word((std::filesystem::path(a.out_dir) / "report").string())
              << "   (Markdown/HTML with figures)\n";
  if (a.quiet) std::cout << all_json.dump(2) << "\n";
  if (a.report && !make_report(written, (std::filesystem::path(a.out_dir) / "report").string(), a.quiet)) return core::kExitIo;
  return all ? core::kExitPass : core::kExitCheckFailed;
}

/// --model left out: the files given say it — every scenario FILE.json's "model", the campaign's
/// and the gains file's must agree (a contradiction is refused, naming both files; so is a file that
/// contradicts a given --model, later, where it is read). Empty when no file names one.
std::string model_from_files(const CliArgs& a) {
  std::string model, from;
  auto take = [&](const std::string& m, const std::string& file) {
    if (model.empty()) {
      model = m, from = file;
    } else if (m != model) {
      throw InputError(core::field_where(file, "model") + ": '" + m + "', but " + from + " is for '" + model +
                       "' — files for one model, or give --model");
    }
  };
  for (const auto& sc : a.scenarios)
    if (sc.size() > 5 && sc.ends_with(".json")) take(verify::load_scenario_file(sc).model, sc);
  if (!a.camp.file.empty()) take(verify::load_campaign_file(a.camp.file, {}).model, a.camp.file);
  if (!a.gains_file.empty()) take(verify::load_gains_file(a.gains_file).model, a.gains_file);
  return model;
}

/// --export DIR: the one scenario's QSF as C99 files, and how to check them.
int export_job(const CliArgs& a, const std::vector<verify::Scenario>& list_sc, const verify::RunOptions& opt, int argc,
               char** argv) {
  if (list_sc.size() != 1)
    throw InputError("--export DIR: give the one scenario whose design (parameters, gains) to export (--scenario)");
  const verify::Scenario& sc = list_sc.front();
  const verify::ExportResult r = verify::export_scenario(sc, opt, {a.export_dir, a.export_float, command_line(argc, argv)});
  const std::filesystem::path lib = std::filesystem::path(a.export_dir) / ("lib" + r.stem + ".so");
  if (!a.quiet)
    std::cout << "wrote " << r.header_path << " and " << r.source_path << " (" << (a.export_float ? "float" : "double")
              << "; " << r.operations << " recorded operations, " << r.transcendental << " transcendental; reads "
              << r.nyd << " reference derivatives per output)\n"
              << "next: cc -std=c99 -O2 -shared -fPIC " << core::shell_word(r.source_path) << " -o "
              << core::shell_word(lib.string()) << " -lm\n"
              << "      " << core::job_command("verify") << " --model " << sc.model << " --scenario "
              << core::shell_word(sc.source.ends_with(".json") ? sc.source : sc.name) << " --controller "
              << core::shell_word(lib.string()) << "\n";
  return 0;
}

/// After parsing: the informational jobs, then a campaign, a log replay or the scenarios.
/// Shipped files named by their repository-relative paths, and campaigns by name, resolved once,
/// so the README's commands work from any directory (core::shipped_path, verify::campaign_path).
void resolve_shipped_files(CliArgs& a) {
  if (!a.camp.file.empty()) a.camp.file = verify::campaign_path(a.camp.file);
  a.gains_file = core::shipped_path(a.gains_file);
  a.controller = core::shipped_path(a.controller);
  if (a.camp.file.empty()) a.camp.replay_text = core::shipped_path(a.camp.replay_text);
  for (auto& s : a.scenarios)
    if (s.ends_with(".json")) s = core::shipped_path(s);
}

/// --list-campaigns: the shipped campaigns (name, model, runs, description).
void print_campaigns(std::ostream& os) {
  for (const auto& c : verify::shipped_campaigns())
    os << c.name << "  (" << c.model << ", " << c.runs << " runs)  " << c.description << "\n";
}

int dispatch(CliArgs& a, const CLI::App& app, const verify::ranks::World& world, int argc, char** argv) {
  if (a.list_campaigns) {
    print_campaigns(std::cout);
    return 0;
  }
  resolve_shipped_files(a);
  if (a.list_models) {
    for (const auto& m : registry::model_names())
      std::cout << m << "  "
                << registry::visit_model(m, []<typename M>(std::type_identity<M>) { return registry::ModelTrait<M>::summary; })
                << "\n";
    return 0;
  }
  if (a.model.empty()) a.model = model_from_files(a);
  if (a.model.empty())
    throw InputError("--model is required unless a scenario, campaign or gains file names it (known: " + registry::known_models() + ")");
  if (const auto rc = listing_job(a)) return *rc;
  const std::map<std::string, double> pmap = parse_params(a.params);
  if (!a.output.empty()) check_output(a.model, a.output);
  if (a.json && !a.analyze) throw InputError("--json: only with --analyze (the run summary is always written as JSON)");
  if (a.analyze) return analyze_job(a, pmap);
  check_combinations(a, app, world);
  if (a.scenarios.empty()) a.scenarios = verify::default_scenario_names(a.model);
  std::vector<verify::Scenario> list_sc;
  for (const auto& s : a.scenarios) list_sc.push_back(verify::resolve_scenario(a.model, s));
  require_distinct_names(list_sc);
  const verify::RunOptions opt = run_options(a, pmap, argc, argv);
  if (!a.camp.file.empty()) return campaign_job(a.model, a.camp, opt, a.out_dir, a.quiet, world);
  if (!a.camp.replay_text.empty()) {
    if (list_sc.size() != 1) throw InputError("--replay LOG: give the one scenario whose reference the log flew (--scenario)");
    return replay_job(list_sc.front(), a.camp.replay_text, opt, a.camp, a.out_dir, a.quiet, a.report);
  }
  if (!a.export_dir.empty()) return export_job(a, list_sc, opt, argc, argv);
  const bool overridden = !a.gains_file.empty() || !pmap.empty() || !a.output.empty() || a.rtol > 0 || a.atol > 0 ||
                          !a.method.empty() || opt.control_rate || opt.control_delay || !opt.plant_params.empty() ||
                          opt.actuator.has_value() || opt.airmode || opt.rotor_lag || !opt.disturbance.empty() ||
                          opt.external || opt.integral || opt.no_integral;
  return scenarios_job(a, list_sc, opt, overridden);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "qsfv verify: integrate a QSF closed loop with CVODE and check exact linearization, decay, tracking,\n"
      "input realizability, domain margins and (where the model has one) the energy balance. Writes\n"
      "DIR/<model>-<scenario>.h5\n"
      "(qsfv-run/2) and .json per scenario. Exit 0: all checks pass; 1: a check failed; 2: bad input or\n"
      "usage (nothing written); 4: the results could not be written (disk full, read-only; nothing kept)."};
  CliArgs a;
  add_run_options(app, a);
  add_robustness_options(app, a);
  add_external_and_campaign_options(app, a);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  core::install_signal_cleanup();
  const verify::ranks::World world = verify::ranks::init(&argc, &argv);
  struct Finalize {
    const verify::ranks::World& w;
    ~Finalize() { verify::ranks::finalize(w); }
  } finalize{world};
  try {
    return dispatch(a, app, world, argc, argv);
  } catch (...) {
    // Under mpirun an agreed error is printed by rank 0 and ends every rank with its code; any
    // other error is printed by the rank that saw it and ends all ranks (none may wait forever).
    const bool agreed = world.size == 1 || verify::ranks::failure_agreed();
    const int code = core::exit_code_of("verify", std::current_exception(), world.rank == 0 || !agreed);
    if (!agreed) verify::ranks::abort_all(world, code);
    return code;
  }
}
