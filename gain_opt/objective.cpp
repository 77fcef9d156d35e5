#include "gain_opt/objective.hpp"
#include "qsf/gains.hpp"

#include "core/json.hpp"
#include "core/json_fields.hpp"
#include "core/text.hpp"

#include "core/files.hpp"

#include "registry/registry.hpp"

#include <memory>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

namespace gain_opt {

using nlohmann::json;
using verify::InputError;

namespace {

// Field access with errors that name the file and the field (core/json_fields.hpp).
using Fields = core::JsonFields<json>;

json parse_json_file(const std::string& path) { return core::parse_json(core::read_input_file(path), path); }

ChainSpec parse_chain(const Fields& F, const json& j, const std::string& path, ChainSpec c) {
  F.object(j, path);
  F.known_keys(j, path, {"mode", "lambda", "omega", "ratio_max", "zeta"});
  if (j.contains("mode")) {
    if (!j["mode"].is_string()) F.fail(path + ".mode", "expected a string");
    try {
      c.mode = chain_mode_from_string(j["mode"].get<std::string>());
    } catch (const std::invalid_argument& e) {
      F.fail(path + ".mode", "unknown chain mode " + core::printable(j["mode"].get<std::string>()) + " (" + e.what() + ")");
    }
  }
  if (j.contains("lambda")) std::tie(c.lambda_min, c.lambda_max) = F.range(j["lambda"], path + ".lambda", true);
  if (j.contains("omega")) std::tie(c.lambda_min, c.lambda_max) = F.range(j["omega"], path + ".omega", true);
  if (j.contains("ratio_max")) {
    c.ratio_max = F.number(j["ratio_max"], path + ".ratio_max");
    if (!(c.ratio_max >= 1)) F.fail(path + ".ratio_max", "must be at least 1");
  }
  if (j.contains("zeta")) {
    std::tie(c.zeta_min, c.zeta_max) = F.range(j["zeta"], path + ".zeta", true);
    if (c.zeta_max > 1) F.fail(path + ".zeta", "damping must not exceed 1");
  }
  return c;
}

double trapezoid(const std::vector<double>& t, const std::vector<double>& f) {
  double s = 0;
  for (std::size_t k = 1; k < t.size(); ++k) s += 0.5 * (t[k] - t[k - 1]) * (f[k] + f[k - 1]);
  return s;
}

/// Nominal value of a parameter: the scenario's override, else the model default.
double nominal_param(const verify::Scenario& sc, const std::string& key) {
  if (auto it = sc.params.find(key); it != sc.params.end()) return it->second;
  const models::ParamList defaults =
      registry::visit_model(sc.model, []<typename M>(std::type_identity<M>) { return M{}.params(); });
  for (const auto& [k, v] : defaults)
    if (k == key) return v;
  throw InputError("--perturb: unknown " + sc.model + " parameter '" + key + "'");
}

void add_note(std::string& note, const std::string& what) {
  if (!note.empty()) note += "; ";
  note += what;
}

/// The margins constraint from the smallest indicator ratio (C¹ at r = 1).
double margin_constraint(double r) {
  if (!std::isfinite(r)) return 1.0;
  return r >= 1.0 ? -std::log(r) : 1.0 - r;
}

}  // namespace

// ---- objective file ----------------------------------------------------------------------------

std::vector<ChainSpec> default_chain_specs(const std::string& model, const std::vector<int>& orders) {
  const registry::ChainBounds b = registry::visit_model(
      model, [&]<typename M>(std::type_identity<M>) { return registry::ModelTrait<M>::chain_bounds(orders); });
  std::vector<ChainSpec> v(orders.size());
  for (std::size_t i = 0; i < v.size() && i < b.size(); ++i) v[i].lambda_min = b[i].first, v[i].lambda_max = b[i].second;
  return v;
}

ObjectiveSpec parse_objective(const json& j, const std::string& source) {
  const Fields F(source);
  ObjectiveSpec s;
  s.source = source;
  F.object(j, "");
  F.known_keys(j, "", {"format", "description", "weights", "output_weights", "normalize", "constraints",
                  "failure_objective", "chains", "initial", "percentile", "max_failing"});
  if (j.contains("format") && j["format"] != "qsfv-objective/1")
    F.fail("format", "expected \"qsfv-objective/1\", got " + Fields::echo(j["format"]));
  if (j.contains("weights")) {
    const json& w = F.object(j["weights"], "weights");
    F.known_keys(w, "weights", {"ise", "settling", "effort"});
    if (w.contains("ise")) s.w_ise = F.nonnegative(w["ise"], "weights.ise");
    if (w.contains("settling")) s.w_settling = F.nonnegative(w["settling"], "weights.settling");
    if (w.contains("effort")) s.w_effort = F.nonnegative(w["effort"], "weights.effort");
  }
  if (j.contains("output_weights")) {
    if (!j["output_weights"].is_array()) F.fail("output_weights", "expected an array of numbers");
    for (std::size_t i = 0; i < j["output_weights"].size(); ++i)
      s.output_weights.push_back(F.nonnegative(j["output_weights"][i], core::indexed("output_weights", i)));
  }
  if (j.contains("normalize")) {
    if (!j["normalize"].is_boolean()) F.fail("normalize", "expected true or false");
    s.normalize = j["normalize"].get<bool>();
  }
  if (j.contains("constraints")) {
    const json& c = F.object(j["constraints"], "constraints");
    F.known_keys(c, "constraints", {"rotor_margin", "indicator_factor", "input_bound"});
    if (c.contains("rotor_margin")) {
      s.rotor_margin = F.number(c["rotor_margin"], "constraints.rotor_margin");
      if (!(s.rotor_margin >= 0 && s.rotor_margin < 0.5)) F.fail("constraints.rotor_margin", "must lie in [0, 0.5)");
    }
    if (c.contains("indicator_factor")) {
      s.indicator_factor = F.number(c["indicator_factor"], "constraints.indicator_factor");
      if (!(s.indicator_factor > 0)) F.fail("constraints.indicator_factor", "must be positive");
    }
    if (c.contains("input_bound")) {
      s.input_bound = F.number(c["input_bound"], "constraints.input_bound");
      if (!(*s.input_bound > 0)) F.fail("constraints.input_bound", "must be positive");
    }
  }
  if (j.contains("percentile")) {
    s.percentile = F.number(j["percentile"], "percentile");
    if (!(s.percentile > 0 && s.percentile <= 100)) F.fail("percentile", "must be in (0, 100]");
  }
  if (j.contains("max_failing")) {
    s.max_failing = F.number(j["max_failing"], "max_failing");
    if (!(s.max_failing >= 0 && s.max_failing < 1)) F.fail("max_failing", "must be in [0, 1)");
  }
  if (j.contains("failure_objective")) {
    s.failure_objective = F.number(j["failure_objective"], "failure_objective");
    if (!(s.failure_objective > 0)) F.fail("failure_objective", "must be positive");
  }
  if (j.contains("chains")) {
    if (!j["chains"].is_object() && !j["chains"].is_array())
      F.fail("chains", "expected an object (for every chain) or an array (one per chain)");
    s.chains_json = j["chains"];
  }
  if (j.contains("initial")) {
    const json& p = j["initial"];
    if (!p.is_array()) F.fail("initial", "expected one list of poles per chain");
    Poles P;
    for (std::size_t i = 0; i < p.size(); ++i) {
      const std::string path = core::indexed("initial", i);
      if (!p[i].is_array()) F.fail(path, "expected a list of poles");
      ChainPoles c;
      for (std::size_t k = 0; k < p[i].size(); ++k) {
        const auto z = F.pole(p[i][k], core::indexed(path, k));
        if (!(z.real() < 0)) F.fail(core::indexed(path, k), "pole must have a negative real part");
        c.push_back(z);
      }
      P.push_back(c);
    }
    s.initial = P;
  }
  return s;
}

ObjectiveSpec load_objective_file(const std::string& path) { return parse_objective(parse_json_file(path), path); }

std::vector<PlantVariant> load_perturb_file(const std::string& path) {
  const json j = parse_json_file(path);
  const Fields F(path);
  F.object(j, "");
  F.known_keys(j, "", {"format", "description", "params", "controller"});
  bool matched = false;
  if (j.contains("controller")) {
    if (j["controller"] == "nominal")
      matched = false;
    else if (j["controller"] == "matched")
      matched = true;
    else
      F.fail("controller", "expected \"nominal\" (controller keeps the nominal model, default) or \"matched\"");
  }
  if (!j.contains("params") || !j["params"].is_array() || j["params"].empty())
    F.fail("params", "expected a non-empty array of parameter sets, e.g. [{\"m_L\": 0.192}, {\"L\": 1.05}]");
  std::vector<PlantVariant> v;
  for (std::size_t i = 0; i < j["params"].size(); ++i) {
    const std::string p = core::indexed("params", i);
    const json& o = F.object(j["params"][i], p);
    if (o.empty()) F.fail(p, "empty parameter set");
    PlantVariant pv;
    pv.matched = matched;
    for (auto it = o.begin(); it != o.end(); ++it) {
      pv.params[it.key()] = F.number(*it, p + "." + it.key());
      std::ostringstream os;
      os << it.key() << "=" << pv.params[it.key()];
      if (!pv.label.empty()) pv.label += ",";
      pv.label += os.str();
    }
    v.push_back(pv);
  }
  return v;
}

// ---- metrics -----------------------------------------------------------------------------------

namespace {
/// 2 % settling of ‖z̃‖ (the file comment): the first sample from which ‖z̃‖ ≤ 0.02 ‖z̃(0)‖ for good,
/// else the end extrapolated with the designed rate.
void set_settling(const verify::RunData& r, RunMetrics& M) {
  const std::size_t N = r.t.size();
  const double e0 = r.z.row(0).norm();
  if (!(e0 > 0)) {
    M.settled = true;
    M.settling = 0;
    return;
  }
  std::size_t first = N;  // first index from which ‖z‖ ≤ 2 % for good
  for (std::size_t k = N; k-- > 0;) {
    if (r.z.row(static_cast<Eigen::Index>(k)).norm() > 0.02 * e0) break;
    first = k;
  }
  if (first < N) {
    M.settled = true;
    M.settling = r.t[first];
    return;
  }
  const double eT = r.z.row(static_cast<Eigen::Index>(N - 1)).norm();
  const double lam = r.designed_rate > 0 ? r.designed_rate : 1.0;
  M.settling = r.t.back() + std::max(0.0, std::log(eT / (0.02 * e0))) / lam;
}
}  // namespace

RunMetrics compute_metrics(const verify::RunData& r, const ObjectiveSpec& spec) {
  RunMetrics M;
  M.ok = true;
  M.completed = r.completed;
  M.error = r.stop_reason;
  M.t_end = r.t_end;
  M.duration = r.completed ? r.t_end : std::numeric_limits<double>::quiet_NaN();
  const std::size_t N = r.t.size();
  const int m = static_cast<int>(r.y.cols());
  if (N == 0) {
    M.ok = false;
    M.error = "run has no samples";
    return M;
  }
  // ISE
  {
    std::vector<double> e2(N, 0.0);
    for (std::size_t k = 0; k < N; ++k)
      for (int i = 0; i < m; ++i) {
        const double w = i < static_cast<int>(spec.output_weights.size()) ? spec.output_weights[i] : 1.0;
        const double e = r.y(static_cast<Eigen::Index>(k), i) - r.yd(static_cast<Eigen::Index>(k), i);
        e2[k] += w * e * e;
      }
    M.ise = trapezoid(r.t, e2);
  }
  set_settling(r, M);
  // input activity
  {
    const verify::RowMatrix& c = r.rotor.size() > 0 ? r.rotor : r.u;
    const double T = r.t.back() - r.t.front();
    std::vector<double> f(N, 0.0);
    for (Eigen::Index j = 0; j < c.cols(); ++j) {
      std::vector<double> col(N);
      for (std::size_t k = 0; k < N; ++k) col[k] = c(static_cast<Eigen::Index>(k), j);
      const double mean = T > 0 ? trapezoid(r.t, col) / T : col[0];
      for (std::size_t k = 0; k < N; ++k) f[k] += (col[k] - mean) * (col[k] - mean);
    }
    M.effort = trapezoid(r.t, f);
  }
  // margins
  M.margin_ratio = std::numeric_limits<double>::infinity();
  for (const auto& ind : r.indicators) {
    const auto it = r.margins.find(ind.name);
    if (it == r.margins.end() || it->second.empty()) continue;
    const double mn = *std::min_element(it->second.begin(), it->second.end());
    M.indicator_min[ind.name] = mn;
    const double ratio = mn / ind.threshold;
    if (ratio < M.margin_ratio) M.margin_ratio = ratio, M.margin_worst = ind.name;
  }
  if (r.rotor.size() > 0) {
    M.rotor_min = r.rotor.minCoeff();
    M.rotor_max = r.rotor.maxCoeff();
  }
  if (!r.input_quantity.empty()) M.bound_max = *std::max_element(r.input_quantity.begin(), r.input_quantity.end());
  M.verify_pass = r.pass;
  for (const auto& c : r.checks) {
    if (!c.pass) M.failed_checks.push_back(c.name);
    M.severity = std::max(M.severity, verify::check_ratio(c));
  }
  return M;
}

// ---- the problem -------------------------------------------------------------------------------

namespace {

std::vector<int> orders_of(const std::vector<verify::Scenario>& sc) {
  if (sc.empty()) throw InputError("gain_opt: no scenario");
  std::vector<int> o;
  for (const auto& c : sc[0].poles) o.push_back(static_cast<int>(c.size()));
  for (const auto& s : sc) {
    if (s.model != sc[0].model)
      throw InputError(core::field_where(s.source, "model") + ": '" + s.model + "' differs from '" + sc[0].model + "'");
    if (s.output != sc[0].output)
      throw InputError(core::field_where(s.source, "output") + ": '" + s.output + "' differs from '" + sc[0].output +
                       "' (one gain set serves one output choice)");
    std::vector<int> oi;
    for (const auto& c : s.poles) oi.push_back(static_cast<int>(c.size()));
    if (oi != o) throw InputError(core::field_where(s.source, "poles") + ": chain orders differ from those of " + sc[0].source);
  }
  return o;
}

std::vector<ChainSpec> resolve_specs(const ObjectiveSpec& spec, const std::string& model, const std::vector<int>& orders) {
  if (!spec.chains.empty()) return spec.chains;
  std::vector<ChainSpec> d = default_chain_specs(model, orders);
  const json& c = spec.chains_json;
  if (c.is_null()) return d;
  const Fields F(spec.source);
  if (c.is_object()) {
    for (std::size_t i = 0; i < d.size(); ++i) d[i] = parse_chain(F, c, "chains", d[i]);
    return d;
  }
  if (c.size() != orders.size())
    F.fail("chains", "expected " + std::to_string(orders.size()) + " chain specs for model " + model + ", got " +
                         std::to_string(c.size()));
  for (std::size_t i = 0; i < d.size(); ++i) d[i] = parse_chain(F, c[i], core::indexed("chains", i), d[i]);
  return d;
}

}  // namespace

GainProblem::GainProblem(std::vector<verify::Scenario> scenarios, ObjectiveSpec spec, std::vector<PlantVariant> perturbations)
    : scenarios_(std::move(scenarios)),
      spec_(std::move(spec)),
      orders_(orders_of(scenarios_)),
      param_([&] {
        try {
          const Poles fixed = spec_.initial ? *spec_.initial : scenarios_[0].poles;
          return PoleParameterization(orders_, resolve_specs(spec_, scenarios_[0].model, orders_), fixed);
        } catch (const std::invalid_argument& e) {
          throw InputError(core::field_where(spec_.source.empty() ? "--objective" : spec_.source, "chains") + ": " +
                           e.what());
        }
      }()) {
  model_ = scenarios_[0].model;
  input_ = registry::visit_model(model_, []<typename M>(std::type_identity<M>) { return registry::ModelTrait<M>::input_check; });
  if (spec_.initial) {
    std::vector<int> oi;
    for (const auto& c : *spec_.initial) oi.push_back(static_cast<int>(c.size()));
    if (oi != orders_)
      throw InputError(core::field_where(spec_.source.empty() ? "--objective" : spec_.source, "initial") +
                       ": chain orders do not match the scenarios'");
  }
  plants_.push_back(PlantVariant{"nominal", {}, true, std::nullopt});
  for (auto& p : perturbations) {
    // Validate the names and values now: a bad --perturb entry is bad input, not a failed candidate.
    for (const auto& [k, v] : p.params) {
      try {
        registry::visit_model(model_, [&]<typename M>(std::type_identity<M>) { (void)M{}.with_param(k, v); });
      } catch (const models::ParamError& e) {
        throw InputError(std::string("--perturb: ") + e.what());
      }
    }
    campaign_ = campaign_ || p.campaign_run.has_value();
    plants_.push_back(std::move(p));
  }
  const std::size_t S = scenarios_.size();
  ref_ise_.assign(S, 1.0);
  ref_settling_.assign(S, 1.0);
  ref_effort_.assign(S, 1.0);
}

namespace {
/// "FILE: run I: WHAT", unless WHAT already names the file (a campaign draw names file, variable and run).
std::string named_once(const std::string& path, long run, const std::string& what) {
  return what.rfind(path, 0) == 0 ? what : path + ": run " + std::to_string(run) + ": " + what;
}
}  // namespace

std::vector<PlantVariant> campaign_plants(const std::string& path, const std::string& model, verify::Scenario& base,
                                          std::optional<long> runs) {
  verify::CampaignSpec spec = verify::load_campaign_for(path, model);
  verify::apply_overrides(spec, runs, std::nullopt);  // --runs: the first N runs, as verify's --runs
  base = verify::campaign_base_scenario(spec);
  std::vector<PlantVariant> plants;
  for (long i = 0; i < spec.runs; ++i) {
    PlantVariant p;
    p.label = "run " + std::to_string(i);
    p.matched = true;  // the campaign run carries its own plant parameters (controller nominal)
    p.campaign_run = verify::setup_run(spec, base, {}, i);
    try {  // a non-physical drawn plant is bad input (exit 2, nothing written), not a failed candidate
      verify::check_run_setup(p.campaign_run->scenario, p.campaign_run->options);
    } catch (const models::ParamError& e) {
      throw InputError(named_once(path, i, e.what()));
    } catch (const InputError& e) {
      throw InputError(named_once(path, i, e.what()));
    }
    plants.push_back(std::move(p));
  }
  return plants;
}

std::vector<double> GainProblem::start() const {
  return param_.project(spec_.initial ? *spec_.initial : scenarios_[0].poles);
}

std::vector<std::string> GainProblem::constraint_names() const {
  std::vector<std::string> v;
  for (const auto& s : scenarios_) {
    v.push_back(s.name + ".completed");
    v.push_back(s.name + ".margins");
    v.push_back(s.name + (campaign_ ? ".verdict" : rotors() ? ".rotor" : "." + std::string(input_.metric)));
  }
  return v;
}

std::vector<std::string> GainProblem::metric_names() const {
  std::vector<std::string> v;
  for (const auto& s : scenarios_) {
    for (const char* k : {".ise", ".settling", ".effort", ".margin_ratio"}) v.push_back(s.name + k);
    v.push_back(s.name + "." + input_.metric);
  }
  return v;
}

namespace {
/// The ideal loop (the `degradation` yardstick) of a candidate, shared by the campaign's runs when
/// they all start from one x0 (their draws change only what it ignores; verify's campaigns do the
/// same); null otherwise, or if it cannot be computed (each run then reports its own error).
std::shared_ptr<const verify::RunData> campaign_ideal_loop(const std::vector<PlantVariant>& plants,
                                                           const std::optional<Poles>& poles, bool integral) {
  const verify::RunSetup* first = nullptr;
  for (const auto& p : plants) {
    if (!p.campaign_run) continue;
    if (!first) first = &*p.campaign_run;
    if (p.campaign_run->scenario.x0 != first->scenario.x0 ||
        p.campaign_run->scenario.x0_on_reference != first->scenario.x0_on_reference)
      return nullptr;
  }
  if (!first || first->options.external) return nullptr;
  try {
    verify::RunOptions opt = first->options;
    if (poles) opt.poles.emplace(*poles);
    if (integral) {
      opt.integral = true;
      if (poles) opt.integral_poles.emplace(qsf::slowest_poles(*poles));
    }
    return std::make_shared<const verify::RunData>(verify::run_ideal_loop(first->scenario, opt));
  } catch (const std::exception&) {
    return nullptr;
  }
}
}  // namespace

std::vector<std::vector<RunMetrics>> GainProblem::run_all(const std::optional<Poles>& poles) const {
  const int S = static_cast<int>(scenarios_.size()), P = static_cast<int>(plants_.size());
  std::vector<std::vector<RunMetrics>> out(S, std::vector<RunMetrics>(P));
  const std::shared_ptr<const verify::RunData> ideal = campaign_ideal_loop(plants_, poles, integral_);
#ifdef _OPENMP
#pragma omp parallel for schedule(dynamic, 1)
#endif
  for (int task = 0; task < S * P; ++task) {
    const int s = task / P, p = task % P;
    RunMetrics& M = out[s][p];
    try {
      const auto& camp = plants_[p].campaign_run;
      verify::RunOptions opt = camp ? camp->options : verify::RunOptions{};
      // emplace, not optional assignment: GCC 12 at -O2 -g (RelWithDebInfo, the sanitizer
      // build) reports a false -Wmaybe-uninitialized inside the optional's copy-assignment.
      if (poles) opt.poles.emplace(*poles);
      if (integral_) {
        opt.integral = true;
        if (poles) opt.integral_poles.emplace(qsf::slowest_poles(*poles));
      }
      if (camp) opt.ideal_reference = ideal;
      if (!camp) opt.params = plants_[p].params;
      if (!plants_[p].matched)
        for (const auto& [k, v] : plants_[p].params) opt.controller_params[k] = nominal_param(scenarios_[s], k);
      const verify::RunData run = verify::run_scenario(camp ? camp->scenario : scenarios_[s], opt);
      M = compute_metrics(run, spec_);
      M.duration = scenarios_[s].duration;
    } catch (const std::exception& e) {
      M = RunMetrics{};
      M.ok = false;
      M.error = e.what();
      M.duration = scenarios_[s].duration;
    } catch (...) {
      M = RunMetrics{};
      M.ok = false;
      M.error = "unknown exception";
      M.duration = scenarios_[s].duration;
    }
  }
  return out;
}

std::vector<std::vector<RunMetrics>> GainProblem::calibrate() {
  auto m = run_all(std::nullopt);
  for (std::size_t s = 0; s < scenarios_.size(); ++s) {
    const RunMetrics& r = m[s][0];
    const bool use = spec_.normalize && r.ok && r.completed;
    ref_ise_[s] = use && r.ise > 0 ? r.ise : 1.0;
    ref_settling_[s] = use && r.settling > 0 ? r.settling : 1.0;
    ref_effort_[s] = use && r.effort > 0 ? r.effort : 1.0;
  }
  return m;
}

namespace {
/// The campaign's verdict on a run as a constraint: ln(severity) ≤ 0 passes (a stopped run
/// fails: ≥ 1), capped so one diverged run cannot dominate a percentile's neighbours.
double verdict_constraint(const RunMetrics& r) {
  const double v = std::log(std::clamp(r.severity, 1e-6, 1e6));
  return r.completed ? v : std::max(v, 1.0);
}
}  // namespace

/// The k-th smallest value (k in 1 … size; clamped), k = size: the maximum.
double order_statistic(std::vector<double> v, std::size_t k) {
  k = std::clamp<std::size_t>(k, 1, v.size());
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k - 1), v.end());
  return v[k - 1];
}

Evaluation GainProblem::assess(const std::vector<std::vector<RunMetrics>>& m) const {
  Evaluation e;
  const std::size_t S = scenarios_.size(), P = plants_.size();
  std::vector<double> Jp(P, 0.0);
  std::vector<std::vector<double>> cp(3 * S, std::vector<double>(P, 1.0));  // [constraint][plant]
  for (std::size_t s = 0; s < S; ++s)
    for (std::size_t p = 0; p < P; ++p) {
      const RunMetrics& r = m[s][p];
      double c[3];
      if (!r.ok) {
        Jp[p] += spec_.failure_objective;
        c[0] = c[1] = c[2] = 1.0;
        add_note(e.note, scenarios_[s].name + "/" + plants_[p].label + ": " + r.error);
      } else {
        const double frac = r.duration > 0 ? std::clamp(r.t_end / r.duration, 0.0, 1.0) : 1.0;
        if (!r.completed) {
          Jp[p] += spec_.failure_objective * (2.0 - frac);
          add_note(e.note, scenarios_[s].name + "/" + plants_[p].label + ": " + r.error);
        } else {
          Jp[p] += spec_.w_ise * r.ise / ref_ise_[s] + spec_.w_settling * r.settling / ref_settling_[s] +
                   spec_.w_effort * r.effort / ref_effort_[s];
        }
        c[0] = r.completed ? 0.0 : std::max(1.0 - frac, 1e-3);
        c[1] = margin_constraint(r.margin_ratio / spec_.indicator_factor);
        // The campaign judges its runs only: the nominal ideal loop (kept for the normalization)
        // is not part of its verdict.
        c[2] = campaign_ ? (plants_[p].campaign_run ? verdict_constraint(r) : -1.0)
               : rotors() ? std::max(r.rotor_max - (1.0 - spec_.rotor_margin), spec_.rotor_margin - r.rotor_min)
                          : r.bound_max - input_bound();
      }
      for (int k = 0; k < 3; ++k) cp[3 * s + k][p] = c[k];
    }
  // Over the plants: the objective's percentile (100: the worst plant) and each constraint in all
  // but the allowed failing fraction of them (0: every plant) — order statistics of the plants.
  e.objective = order_statistic(Jp, static_cast<std::size_t>(std::ceil(spec_.percentile / 100.0 * static_cast<double>(P))));
  const std::size_t keep = std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil((1.0 - spec_.max_failing) * static_cast<double>(P) - 1e-9)));
  for (const auto& c : cp) e.constraints.push_back(order_statistic(c, keep));
  e.ok = true;
  for (double& c : e.constraints)
    if (!std::isfinite(c)) c = 1.0;
  return e;
}

std::vector<double> GainProblem::metric_row(const std::vector<std::vector<RunMetrics>>& m) const {
  std::vector<double> v;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t s = 0; s < scenarios_.size(); ++s) {
    const RunMetrics& r = m[s][0];
    if (!r.ok) {
      v.insert(v.end(), 5, nan);
      continue;
    }
    v.push_back(r.ise);
    v.push_back(r.settling);
    v.push_back(r.effort);
    v.push_back(r.margin_ratio);
    v.push_back(rotors() ? std::min(r.rotor_min, 1.0 - r.rotor_max) : r.bound_max);
  }
  return v;
}

Evaluation GainProblem::evaluate(const std::vector<double>& u) {
  try {
    const auto m = run_all(param_.poles(u));
    metric_rows_.push_back(metric_row(m));
    run_metrics_.push_back(m);
    return assess(m);
  } catch (const std::exception& ex) {
    metric_rows_.push_back(std::vector<double>(metric_names().size(), std::numeric_limits<double>::quiet_NaN()));
    run_metrics_.push_back(std::vector<std::vector<RunMetrics>>(scenarios_.size(), std::vector<RunMetrics>(plants_.size())));
    Evaluation e;
    e.ok = false;
    e.note = ex.what();
    return e;
  }
}

}  // namespace gain_opt
