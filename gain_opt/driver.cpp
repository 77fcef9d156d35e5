#include "gain_opt/driver.hpp"
#include "qsf/gains.hpp"
#include "core/text.hpp"

#include "core/clock.hpp"
#include "core/files.hpp"
#include "core/process.hpp"
#include "registry/registry.hpp"
#include "core/h5io.hpp"
#include "core/progress.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <ostream>
#include <sstream>

namespace gain_opt {

using nlohmann::json;
using verify::InputError;

namespace {



std::string fmt(double v, int prec = 4) { return std::isnan(v) ? "n/a" : core::fmt_g(v, prec); }

/// "-1.5×6" for repeated poles, "-0.3±0.4i" for pairs.
std::string chain_string(const ChainPoles& c) {
  std::string out;
  for (std::size_t k = 0; k < c.size();) {
    std::size_t n = 1;
    while (k + n < c.size() && c[k + n] == c[k]) ++n;
    std::string p;
    if (c[k].imag() > 0 && k + 1 < c.size() && c[k + 1] == std::conj(c[k])) {
      p = fmt(c[k].real(), 5) + "±" + fmt(c[k].imag(), 5) + "i";
      n = 2;
    } else {
      p = fmt(c[k].real(), 5);
      if (c[k].imag() != 0) {
        std::ostringstream os;
        os << "(" << p << std::showpos << c[k].imag() << "i)";
        p = os.str();
      }
      if (n > 1) {
        p += "×";
        p += std::to_string(n);
      }
    }
    if (!out.empty()) out += ", ";
    out += p;
    k += n;
  }
  return "[" + out + "]";
}

std::string poles_string(const Poles& P) {
  std::string s;
  for (const auto& c : P) {
    if (!s.empty()) s += " ";
    s += chain_string(c);
  }
  return s;
}

json metrics_json(const RunMetrics& m, const std::string& model) {
  const registry::InputCheckSpec input =
      registry::visit_model(model, []<typename M>(std::type_identity<M>) { return registry::ModelTrait<M>::input_check; });
  json j;
  j["ok"] = m.ok;
  j["completed"] = m.completed;
  if (!m.error.empty()) j["error"] = m.error;
  if (!m.ok) return j;
  j["t_end"] = m.t_end;
  j["ise"] = m.ise;
  j["settling_2pct"] = m.settling;
  j["settled"] = m.settled;
  j["effort"] = m.effort;
  j["margin_ratio"] = m.margin_ratio;
  j["margin_worst"] = m.margin_worst;
  j["indicator_min"] = m.indicator_min;
  if (input.kind == registry::InputCheckKind::rotors) {
    j["rotor_min"] = m.rotor_min;
    j["rotor_max"] = m.rotor_max;
    j[input.metric] = std::min(m.rotor_min, 1.0 - m.rotor_max);
  } else {
    j[input.metric] = m.bound_max;
  }
  j["verify_pass"] = m.verify_pass;
  j["severity"] = m.severity;
  j["failed_checks"] = m.failed_checks;
  return j;
}

void write_text_atomic(const std::string& path, const std::string& text) { core::write_file_atomic(path, text); }

json spec_json(const GainProblem& P) {
  const ObjectiveSpec& s = P.spec();
  json j;
  j["format"] = "qsfv-objective/1";
  j["weights"] = {{"ise", s.w_ise}, {"settling", s.w_settling}, {"effort", s.w_effort}};
  if (!s.output_weights.empty()) j["output_weights"] = s.output_weights;
  j["normalize"] = s.normalize;
  j["constraints"] = {{"indicator_factor", s.indicator_factor}};
  if (P.campaign())
    j["constraints"]["verdict"] = "the campaign's checks and limits (ln severity <= 0)";
  else if (P.rotors())
    j["constraints"]["rotor_margin"] = s.rotor_margin;
  else
    j["constraints"]["input_bound"] = P.input_bound();
  j["failure_objective"] = s.failure_objective;
  json chains = json::array();
  for (const auto& c : P.parameterization().specs()) {
    json cj = {{"mode", to_string(c.mode)}};
    if (c.mode == ChainMode::complex) {
      cj["omega"] = {c.lambda_min, c.lambda_max};
      cj["zeta"] = {c.zeta_min, c.zeta_max};
    } else if (c.mode != ChainMode::fixed) {
      cj["lambda"] = {c.lambda_min, c.lambda_max};
      if (c.mode == ChainMode::spread) cj["ratio_max"] = c.ratio_max;
    }
    chains.push_back(cj);
  }
  j["chains"] = chains;
  return j;
}

/// The output the gains are for, as `verify` names it (the scenario parser resolves the default).
std::string output_name(const GainProblem& P) { return P.scenarios()[0].output; }

void write_history(const std::string& path, const GainProblem& P, const Config& cfg, const Outcome& o) {
  const auto& H = o.result.history;
  const std::size_t E = H.size(), p = static_cast<std::size_t>(P.parameterization().dimension());
  const auto cnames = P.constraint_names();
  const auto mnames = P.metric_names();
  core::h5::Writer w(path);
  w.attr("/", "format", "qsfv-gainopt/1");
  w.attr("/", "model", P.model());
  w.attr("/", "output", output_name(P));
  w.attr("/", "scenarios", core::join(o.scenario_names, ","));
  w.attr("/", "perturbations", core::join(o.plant_labels, ";"));
  w.attr("/", "algorithm", cfg.algorithm);
  w.attr("/", "seed", static_cast<std::int64_t>(cfg.seed));
  w.attr("/", "max_evals", cfg.max_evals);
  w.attr("/", "evals", static_cast<std::int64_t>(E));
  w.attr("/", "feasible", o.result.feasible ? 1 : 0);
  w.attr("/", "best_index", o.result.best_index);
  w.attr("/", "wall_s", o.wall_s);
  w.attr("/", "cpu_s", o.cpu_s);
  w.attr("/", "qsfv_version", QSFV_VERSION);
  w.attr("/", "created", core::iso8601_now());
  w.attr("/", "objective", spec_json(P).dump());
  core::h5::RowMatrix params(E, p), u(E, p), cons(E, cnames.size()), met(E, mnames.size());
  std::vector<double> obj(E), feas(E), stage(E);
  const auto& rows = P.metric_rows();
  for (std::size_t i = 0; i < E; ++i) {
    const auto v = P.parameterization().values(H[i].u);
    for (std::size_t j = 0; j < p; ++j) params(i, j) = v[j], u(i, j) = H[i].u[j];
    for (std::size_t k = 0; k < cnames.size(); ++k) cons(i, k) = H[i].eval.constraints[k];
    for (std::size_t k = 0; k < mnames.size(); ++k)
      met(i, k) = i < rows.size() && k < rows[i].size() ? rows[i][k] : std::numeric_limits<double>::quiet_NaN();
    obj[i] = H[i].eval.objective;
    feas[i] = H[i].feasible ? 1.0 : 0.0;
    stage[i] = H[i].stage == "start" ? 0.0 : H[i].stage == "global" ? 1.0 : 2.0;
  }
  std::vector<std::string> pnames;
  for (const auto& pi : P.parameterization().params()) pnames.push_back(pi.name);
  w.dataset("/history/params", params);
  w.attr("/history/params", "names", core::join(pnames, ","));
  w.dataset("/history/u", u);
  w.dataset("/history/objective", std::span<const double>(obj));
  w.dataset("/history/constraints", cons);
  w.attr("/history/constraints", "names", core::join(cnames, ","));
  w.dataset("/history/feasible", std::span<const double>(feas));
  w.dataset("/history/stage", std::span<const double>(stage));
  w.dataset("/history/metrics", met);
  w.attr("/history/metrics", "names", core::join(mnames, ","));
  w.attr("/best", "index", o.result.best_index);
  w.attr("/best", "objective", o.result.best.objective);
  w.attr("/best", "feasible", o.result.feasible ? 1 : 0);
  w.attr("/best", "orders", std::span<const int>(P.orders()));
  std::vector<double> re_im;
  for (const auto& c : o.best_poles)
    for (const auto& z : c) re_im.push_back(z.real()), re_im.push_back(z.imag());
  w.dataset("/best/poles", re_im.size() / 2, 2, std::span<const double>(re_im));
  w.commit();
}

/// Convergence plot with gnuplot: objective per evaluation (feasible / infeasible) and the best
/// feasible so far; below, the largest constraint value. Returns "" or why there is no plot.
std::string write_plot(const std::string& base, const Outcome& o, const std::string& title) {
  const std::string png = base + ".png";
  const core::TempPath dat_file(base + ".dat");
  const std::string dat = dat_file.path().filename().string();  // gnuplot runs in the output folder
  std::ostringstream d;
  d << "# eval objective feasible best_feasible_so_far max_constraint stage(0 start,1 global,2 local)\n";
  double best = std::numeric_limits<double>::quiet_NaN();
  bool positive = true;
  for (std::size_t i = 0; i < o.result.history.size(); ++i) {
    const auto& h = o.result.history[i];
    if (h.feasible && !(h.eval.objective >= best)) best = h.eval.objective;
    double cmax = -std::numeric_limits<double>::infinity();
    for (double c : h.eval.constraints) cmax = std::max(cmax, c);
    positive = positive && h.eval.objective > 0;
    d << i + 1 << " " << std::setprecision(10) << h.eval.objective << " " << (h.feasible ? 1 : 0) << " "
      << (std::isnan(best) ? std::string("NaN") : fmt(best, 10)) << " " << cmax << " "
      << (h.stage == "start" ? 0 : h.stage == "global" ? 1 : 2) << "\n";
  }
  write_text_atomic(dat_file.path(), d.str());
  const auto q = core::gnuplot_quote;
  std::ostringstream g;
  g << "set terminal pngcairo size 1000,750 noenhanced\n"
    << "set output outfile\n"
    << "set datafile missing 'NaN'\n"
    << "set multiplot layout 2,1 title " << q(title) << "\n"
    << "set grid\nset key top right\n"
    << "set ylabel 'objective J'\n"
    << (positive ? "set logscale y\n" : "")
    << "plot " << q(dat) << " u 1:($3==1?$2:1/0) w p pt 7 ps 0.6 lc rgb '#1f77b4' t 'feasible', "
    << q(dat) << " u 1:($3==0?$2:1/0) w p pt 6 ps 0.6 lc rgb '#d62728' t 'infeasible', "
    << q(dat) << " u 1:4 w steps lw 2 lc rgb '#2ca02c' t 'best feasible so far'\n"
    << "unset logscale y\n"
    << "set xlabel 'evaluation'\nset ylabel 'max constraint c_k (<= 0 feasible)'\n"
    << "plot " << q(dat) << " u 1:5 w p pt 7 ps 0.5 lc rgb '#555555' t 'max_k c_k', 0 w l lc rgb '#d62728' t ''\n"
    << "unset multiplot\n";
  return core::render_gnuplot(png, g.str());
}

}  // namespace

namespace {

/// The configuration with the model's defaults filled in; --out and --algorithm proven first.
Config resolved_config(const Config& cfg_in) {
  Config cfg = cfg_in;
  registry::require_model(cfg.model, "--model");
  if (cfg.campaign_runs && cfg.campaign_file.empty()) throw InputError("--runs needs --campaign FILE");
  // Shipped files by their repository paths (and campaigns by name) work from any directory.
  if (!cfg.campaign_file.empty()) cfg.campaign_file = verify::campaign_path(cfg.campaign_file);
  cfg.objective_file = core::shipped_path(cfg.objective_file);
  cfg.perturb_file = core::shipped_path(cfg.perturb_file);
  for (auto& s : cfg.scenarios)
    if (s.ends_with(".json")) s = core::shipped_path(s);
  if (cfg.max_evals <= 0)
    cfg.max_evals = registry::visit_model(
        cfg.model, []<typename M>(std::type_identity<M>) { return registry::ModelTrait<M>::gain_opt_max_evals; });
  core::prepare_output_dir(cfg.out_dir);  // before the optimization, not after it
  try {
    (void)parse_algorithm(cfg.algorithm);
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("--algorithm: ") + e.what());
  }
  return cfg;
}

/// The scenarios (names made distinct for the labels) and the plants: a campaign's runs, the
/// --perturb file's or none.
std::vector<verify::Scenario> scenarios_and_plants(Config& cfg, std::vector<PlantVariant>& plants) {
  std::vector<verify::Scenario> scs;
  if (!cfg.campaign_file.empty()) {
    if (!cfg.scenarios.empty() || !cfg.perturb_file.empty())
      throw InputError("--campaign: the campaign names the scenario and the plants; --scenario/--perturb do not apply");
    scs.emplace_back();
    plants = campaign_plants(cfg.campaign_file, cfg.model, scs.back(), cfg.campaign_runs);
  } else if (!cfg.perturb_file.empty()) {
    plants = load_perturb_file(cfg.perturb_file);
  }
  if (cfg.scenarios.empty() && cfg.campaign_file.empty()) cfg.scenarios = verify::default_scenario_names(cfg.model);
  for (const auto& s : cfg.scenarios) scs.push_back(verify::resolve_scenario(cfg.model, s));
  for (std::size_t i = 0; i < scs.size(); ++i)
    for (std::size_t k = 0; k < i; ++k)
      if (scs[k].name == scs[i].name) {
        scs[i].name += "#";
        scs[i].name += std::to_string(i);
      }
  return scs;
}

/// Names of the problem and the defaults: every scenario with its own poles (they also set the
/// normalization). A scenario that cannot run as given is bad input, not a bad candidate.
void evaluate_defaults(Outcome& o, GainProblem& P) {
  for (const auto& s : P.scenarios()) o.scenario_names.push_back(s.name);
  for (const auto& p : P.plants()) o.plant_labels.push_back(p.label);
  o.default_poles = P.scenarios()[0].poles;
  o.constraint_names = P.constraint_names();
  for (const auto& pi : P.parameterization().params()) o.param_names.push_back(pi.name);
  o.default_metrics = P.calibrate();
  o.default_eval = P.assess(o.default_metrics);
  o.default_objective = o.default_eval.objective;
  for (std::size_t s = 0; s < P.scenarios().size(); ++s) {
    const RunMetrics& m = o.default_metrics[s][0];
    if (!m.ok) throw InputError(P.scenarios()[s].source + ": the scenario does not run with its own poles: " + m.error);
  }
}

/// NLopt over the parameterization; the best candidate, its runs and verify's verdict on them.
void optimize(Outcome& o, GainProblem& P, const Config& cfg, const ObjectiveSpec& spec) {
  OptimizerSettings os;
  os.algorithm = cfg.algorithm;
  os.max_evals = cfg.max_evals;
  os.seed = cfg.seed;
  os.global_fraction = cfg.global_fraction;
  os.x0 = P.start();
  os.failure_objective = spec.failure_objective * 2.0 * static_cast<double>(P.scenarios().size());
  core::Progress progress(cfg.progress, "gain_opt " + cfg.model, cfg.max_evals);
  int count = 0;
  const EvalFn f = [&](const std::vector<double>& u) {
    Evaluation e = P.evaluate(u);
    progress.update(++count);
    return e;
  };
  o.result = minimize(f, P.parameterization().dimension(), static_cast<int>(o.constraint_names.size()), os);
  progress.finish();
  o.best_poles = P.parameterization().poles(o.result.u);
  o.best_values = P.parameterization().values(o.result.u);
  o.best_metrics = P.run_metrics().at(static_cast<std::size_t>(o.result.best_index));
  o.verify_pass = verify_verdict(o.best_metrics, o.scenario_names, spec.max_failing, o.verify_failures);
}

/// The qsfv-gains/1 text, checked to read back as the poles meant (what `verify --gains` sees).
std::string gains_file_text(const Outcome& o, const GainProblem& P, const Config& cfg) {
  json g;
  g["format"] = "qsfv-gains/1";
  g["model"] = cfg.model;
  g["output"] = output_name(P);
  g["poles"] = verify::poles_to_json(o.best_poles);
  if (P.integral()) g["integral_poles"] = qsf::slowest_poles(o.best_poles);
  json design = json::object();  // the model the QSF was designed with (the scenario's parameters)
  for (const auto& [k, v] : P.scenarios().front().params) design[k] = v;
  g["design_params"] = design;
  g["gain_opt"] = {{"scenarios", o.scenario_names}, {"plants", o.plant_labels}, {"objective", o.result.best.objective},
                   {"feasible", o.result.feasible}, {"evals", o.result.history.size()}, {"algorithm", cfg.algorithm},
                   {"seed", cfg.seed}, {"created", core::iso8601_now()}};
  // How to make it again: the files and options it came from, as given on the command line.
  if (!cfg.campaign_file.empty()) g["gain_opt"]["campaign"] = cfg.campaign_file;
  if (cfg.campaign_runs) g["gain_opt"]["runs"] = *cfg.campaign_runs;
  if (!cfg.objective_file.empty()) g["gain_opt"]["objective_file"] = cfg.objective_file;
  g["gain_opt"]["integral"] = P.integral();
  g["gain_opt"]["max_evals"] = cfg.max_evals;
  const std::string text = g.dump(2) + "\n";
  const verify::GainsFile back = verify::parse_gains(text, o.gains_path);
  if (back.poles != o.best_poles) throw std::runtime_error(o.gains_path + ": gains do not read back identically");
  return text;
}

/// One side (defaults or best) of the summary: poles, objective, constraints, metrics per run.
json summary_side(const Outcome& o, const Config& cfg, const Poles& poles, const Evaluation& e,
                  const std::vector<std::vector<RunMetrics>>& m) {
  json j;
  j["poles"] = verify::poles_to_json(poles);
  j["objective"] = e.objective;
  json c = json::object();
  for (std::size_t k = 0; k < o.constraint_names.size(); ++k) c[o.constraint_names[k]] = e.constraints[k];
  j["constraints"] = c;
  j["feasible"] = is_feasible(e, OptimizerSettings{}.feasibility_tol);
  json per = json::object();
  for (std::size_t sc = 0; sc < m.size(); ++sc) {
    json pl = json::object();
    for (std::size_t p = 0; p < m[sc].size(); ++p) pl[o.plant_labels[p]] = metrics_json(m[sc][p], cfg.model);
    per[o.scenario_names[sc]] = pl;
  }
  j["metrics"] = per;
  return j;
}

/// qsfv-gainopt-summary/1.
json summary_json(const Outcome& o, const GainProblem& P, const Config& cfg) {
  json s;
  s["format"] = "qsfv-gainopt-summary/1";
  s["model"] = cfg.model;
  s["scenarios"] = o.scenario_names;
  s["plants"] = o.plant_labels;
  s["algorithm"] = cfg.algorithm;
  s["seed"] = cfg.seed;
  s["max_evals"] = cfg.max_evals;
  s["evals"] = o.result.history.size();
  s["wall_s"] = o.wall_s;
  s["cpu_s"] = o.cpu_s;
  s["feasible"] = o.result.feasible;
  s["stages"] = o.result.stage_messages;
  s["objective_settings"] = spec_json(P);
  json params = json::object();
  for (std::size_t j = 0; j < o.param_names.size(); ++j) params[o.param_names[j]] = o.best_values[j];
  s["best_params"] = params;
  s["defaults"] = summary_side(o, cfg, o.default_poles, o.default_eval, o.default_metrics);
  s["best"] = summary_side(o, cfg, o.best_poles, o.result.best, o.best_metrics);
  s["verify_pass"] = o.verify_pass;  // the optimized design passes verify's checks (exit 0 needs it)
  s["verify_failures"] = o.verify_failures;
  return s;
}

/// History, summary, then the gains file (which verify consumes) last; a failure removes what
/// this run already wrote, so no result file of a failed run is left. Then the plot.
void write_files(Outcome& o, const GainProblem& P, const Config& cfg) {
  const std::string base = cfg.out_dir + "/" + cfg.model;
  o.gains_path = base + "-gains.json";
  o.history_path = base + "-history.h5";
  o.summary_path = base + "-summary.json";
  const std::string gains_text = gains_file_text(o, P, cfg);
  std::vector<std::string> written;
  try {
    write_history(o.history_path, P, cfg, o);
    written.push_back(o.history_path);
    write_text_atomic(o.summary_path, summary_json(o, P, cfg).dump(2) + "\n");
    written.push_back(o.summary_path);
    write_text_atomic(o.gains_path, gains_text);
  } catch (...) {
    for (const auto& f : written) ::unlink(f.c_str());
    throw;
  }
  if (cfg.plot) {
    o.plot_note = write_plot(base + "-convergence", o,
                             "gain_opt " + cfg.model + " (" + core::join(o.scenario_names, ", ") + "), " + cfg.algorithm);
    if (o.plot_note.empty()) o.plot_path = base + "-convergence.png";
  }
}

}  // namespace

Outcome run(const Config& cfg_in) {
  Config cfg = resolved_config(cfg_in);
  const auto t0 = std::chrono::steady_clock::now();
  const std::clock_t c0 = std::clock();
  std::vector<PlantVariant> plants;
  const std::vector<verify::Scenario> scs = scenarios_and_plants(cfg, plants);
  ObjectiveSpec spec = cfg.objective_file.empty() ? ObjectiveSpec{} : load_objective_file(cfg.objective_file);
  if (cfg.percentile) spec.percentile = *cfg.percentile;
  if (cfg.max_failing) spec.max_failing = *cfg.max_failing;
  GainProblem P(scs, spec, plants);
  P.set_integral(cfg.integral);
  Outcome o;
  evaluate_defaults(o, P);
  optimize(o, P, cfg, spec);
  o.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  o.cpu_s = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  write_files(o, P, cfg);
  return o;
}

bool verify_verdict(const std::vector<std::vector<RunMetrics>>& runs, const std::vector<std::string>& scenario_names,
                    double max_failing, std::string& failures) {
  failures.clear();
  for (std::size_t s = 0; s < runs.size(); ++s) {
    std::vector<std::string> checks;
    std::size_t failing = 0;
    for (const RunMetrics& m : runs[s]) {
      if (m.ok && m.verify_pass) continue;
      ++failing;
      for (const auto& c : m.ok ? m.failed_checks : std::vector<std::string>{"run failed"})
        if (std::find(checks.begin(), checks.end(), c) == checks.end()) checks.push_back(c);
    }
    const double allowed = runs[s].size() > 1 ? max_failing * static_cast<double>(runs[s].size()) : 0.0;
    if (static_cast<double>(failing) > allowed + 1e-9)
      failures += (failures.empty() ? "" : "; ") + scenario_names[s] + ": " + core::join(checks, ",") +
                  (runs[s].size() > 1 ? " (" + std::to_string(failing) + " of " + std::to_string(runs[s].size()) + " plants)" : "");
  }
  return failures.empty();
}

void print_summary(const Outcome& o, const std::string& model, std::ostream& os) {
  char line[512];
  const registry::InputCheckSpec input =
      registry::visit_model(model, []<typename M>(std::type_identity<M>) { return registry::ModelTrait<M>::input_check; });
  const bool rotors = input.kind == registry::InputCheckKind::rotors;
  os << "\ngain_opt " << model << ": " << o.scenario_names.size() << " scenario(s) x " << o.plant_labels.size()
     << " plant(s), " << o.result.history.size() << " evaluations, " << fmt(o.wall_s, 3) << " s wall, "
     << fmt(o.cpu_s, 3) << " s CPU\n";
  for (const auto& m : o.result.stage_messages) os << "  " << m << "\n";
  os << "  parameters:";
  for (std::size_t j = 0; j < o.param_names.size(); ++j) os << " " << o.param_names[j] << " = " << fmt(o.best_values[j], 6);
  os << "\n  default poles:   " << poles_string(o.default_poles) << "\n";
  os << "  optimized poles: " << poles_string(o.best_poles) << "\n";
  os << "  objective J:     defaults " << fmt(o.default_objective, 5) << (is_feasible(o.default_eval, 0.0) ? " (feasible)" : " (INFEASIBLE)")
     << "  ->  optimized " << fmt(o.result.best.objective, 5) << (o.result.feasible ? " (feasible)" : " (INFEASIBLE)") << "\n";
  os << "  constraints (<= 0 satisfied):\n";
  for (std::size_t k = 0; k < o.constraint_names.size(); ++k) {
    std::snprintf(line, sizeof line, "    %-28s %12.5g  ->  %12.5g\n", o.constraint_names[k].c_str(), o.default_eval.constraints[k],
                  o.result.best.constraints[k]);
    os << line;
  }
  auto row = [&](const char* metric, const std::string& a, const std::string& b) {
    std::snprintf(line, sizeof line, "    %-30s %22s %22s\n", metric, a.c_str(), b.c_str());
    os << line;
  };
  auto settle = [](const RunMetrics& m) {
    if (!m.ok) return std::string("n/a");
    return m.settled ? fmt(m.settling, 5) : "not reached (~" + fmt(m.settling, 4) + ")";
  };
  auto margin = [](const RunMetrics& m) { return m.ok ? fmt(m.margin_ratio, 4) + " (" + m.margin_worst + ")" : "n/a"; };
  auto headroom = [&](const RunMetrics& m) {
    if (!m.ok) return std::string("n/a");
    if (rotors) return fmt(std::min(m.rotor_min, 1.0 - m.rotor_max), 4) + " [" + fmt(m.rotor_min, 4) + ", " + fmt(m.rotor_max, 4) + "]";
    return fmt(m.bound_max, 5);
  };
  auto status = [](const RunMetrics& m) {
    if (!m.ok) return std::string("FAILED");
    if (!m.completed) return std::string("STOPPED at ") + fmt(m.t_end, 4);
    return m.verify_pass ? std::string("PASS") : "FAIL (" + core::join(m.failed_checks, ",") + ")";
  };
  for (std::size_t s = 0; s < o.scenario_names.size(); ++s) {
    for (std::size_t p = 0; p < o.plant_labels.size(); ++p) {
      const RunMetrics& a = o.default_metrics[s][p];
      const RunMetrics& b = o.best_metrics[s][p];
      os << "\n  " << model << "/" << o.scenario_names[s] << (o.plant_labels.size() > 1 ? "  plant " + o.plant_labels[p] : "") << "\n";
      row("metric", "defaults", "optimized");
      row("ISE  [sum of e^2 dt]", a.ok ? fmt(a.ise, 5) : "n/a", b.ok ? fmt(b.ise, 5) : "n/a");
      row("2 % settling time [s]", settle(a), settle(b));
      row("input activity", a.ok ? fmt(a.effort, 5) : "n/a", b.ok ? fmt(b.effort, 5) : "n/a");
      row("min margin / threshold", margin(a), margin(b));
      row(rotors ? "rotor headroom [min, max]" : input.quantity, headroom(a), headroom(b));
      row("verify checks", status(a), status(b));
    }
  }
  os << "\n  files: " << o.gains_path << "  " << o.history_path << "  " << o.summary_path;
  if (!o.plot_path.empty()) os << "  " << o.plot_path;
  os << "\n";
  if (!o.plot_note.empty()) os << "  (no plot: " << o.plot_note << ")\n";
  if (!o.result.feasible)
    os << "  NO FEASIBLE CANDIDATE FOUND: the gains file holds the least-violating one; see the constraints above.\n";
  else if (!o.verify_pass)
    os << "  THE OPTIMIZED DESIGN FAILS VERIFY'S CHECKS (" << o.verify_failures
       << "): do not fly it; the gains file is written for inspection.\n";
}

}  // namespace gain_opt
