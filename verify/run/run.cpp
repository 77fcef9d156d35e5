#include "verify/run/run.hpp"
#include "core/text.hpp"

#include "verify/checks/checks.hpp"
#include "verify/external/external.hpp"
#include "core/h5io.hpp"

#include "core/files.hpp"
#include "core/hash.hpp"
#include "registry/registry.hpp"

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>

namespace verify {

PlantOverride parse_plant_override(const std::string& p) {
  const std::string where = "--plant-param " + p.substr(0, 60);
  const auto eq = p.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == p.size())
    throw InputError(where + ": expected NAME=VALUE or NAME=+P% / NAME=-P% (a signed percentage of the nominal value)");
  PlantOverride o{p.substr(0, eq), 0.0, false, where};
  std::string number = p.substr(eq + 1);
  o.relative = number.back() == '%';
  if (o.relative) number.pop_back();
  char* end = nullptr;
  const double v = number.empty() ? 0.0 : std::strtod(number.c_str(), &end);
  if (number.empty() || end != number.c_str() + number.size() || !std::isfinite(v) ||
      (o.relative && number[0] != '+' && number[0] != '-'))
    throw InputError(where + ": expected NAME=VALUE or NAME=+P% / NAME=-P% (a signed percentage of the nominal value)");
  o.value = o.relative ? v / 100.0 : v;
  return o;
}

void check_run_setup(const Scenario& sc, const RunOptions& opt) {
  registry::visit_model(
      sc.model, [&]<typename Model>(std::type_identity<Model>) { check_loop_models<Model>(sc, opt); }, core::field_where(sc.source, "model"));
}

RunData run_scenario(const Scenario& sc, const RunOptions& opt) {
  return registry::visit_model(
      sc.model, [&]<typename Model>(std::type_identity<Model>) { return run_model<Model>(sc, opt); }, core::field_where(sc.source, "model"));
}

RunData run_ideal_loop(const Scenario& sc, const RunOptions& opt) {
  return registry::visit_model(
      sc.model, [&]<typename Model>(std::type_identity<Model>) { return run_ideal_model<Model>(sc, opt); },
      core::field_where(sc.source, "model"));
}


std::string config_hash(const Scenario& sc, const RunOptions& opt) {
  nlohmann::json c;
  c["model"] = sc.model;
  c["scenario"] = sc.text.empty() ? sc.source : sc.text;
  c["params"] = opt.params;
  c["controller_params"] = opt.controller_params;
  if (opt.poles) c["poles"] = poles_to_json(*opt.poles);
  if (opt.integral) c["integral"] = true;
  if (opt.no_integral) c["no_integral"] = true;
  if (opt.integral_poles) c["integral_poles"] = *opt.integral_poles;
  if (opt.integral_pole) c["integral_pole"] = *opt.integral_pole;
  if (opt.planted_integral_gain_scale != 1.0) c["planted_integral_gain_scale"] = opt.planted_integral_gain_scale;
  if (opt.output) c["output"] = *opt.output;
  if (opt.rtol) c["rtol"] = *opt.rtol;
  if (opt.atol) c["atol"] = *opt.atol;
  if (opt.method) c["method"] = *opt.method;
  if (opt.control_rate) c["control_rate"] = *opt.control_rate;
  if (opt.control_delay) c["control_delay"] = *opt.control_delay;
  for (const PlantOverride& o : opt.plant_params) c["plant_params"].push_back({o.name, o.value, o.relative});
  if (opt.actuator) c["actuator"] = actuator_name(*opt.actuator);
  if (opt.airmode) c["airmode"] = *opt.airmode;
  if (opt.rotor_lag) c["rotor_lag"] = *opt.rotor_lag;
  if (opt.external) c["controller"] = opt.external->describe();
  if (!opt.disturbance.empty()) c["disturbance"] = opt.disturbance;
  return core::fnv1a64_hex(c.dump());
}

nlohmann::json disturbance_json(const DisturbanceSpec& d) {
  if (!d.enabled) return nlohmann::json::object();
  return {{"wind_speed_mps", d.wind_speed}, {"wind_direction_deg", d.wind_direction},
          {"gust_w20_mps", effective_w20(d)}, {"gusts_from_wind", d.gusts == 1 && d.gust_w20 == 0},
          {"gust_altitude_m", d.gust_altitude},
          {"drag_drone_kg_per_m", d.drag_drone}, {"drag_load_kg_per_m", d.drag_load},
          {"noise_std", d.noise_std}, {"seed", d.seed}};
}

nlohmann::json run_summary_json(const RunData& r) {
  nlohmann::json j;
  j["format"] = "qsfv-summary/1";
  j["config_hash"] = r.config_hash;
  j["provenance"] = r.provenance;
  j["model"] = r.model;
  j["scenario"] = r.scenario;
  j["source"] = r.source;
  j["output"] = r.output;
  j["controller"] = r.controller;
  j["pass"] = r.pass;
  j["completed"] = r.completed;
  j["t_end"] = r.t_end;
  if (!r.stop_reason.empty()) j["stop_reason"] = r.stop_reason;
  nlohmann::json p = nlohmann::json::object();
  for (const auto& [k, v] : r.params) p[k] = v;
  j["params"] = p;
  nlohmann::json mismatch = nlohmann::json::object();
  for (const auto& [k, v] : r.plant_params) mismatch[k] = v;
  j["loop"] = {{"description", r.loop},       {"ideal", r.ideal},
               {"control_rate", r.control_rate}, {"control_delay_periods", r.control_delay},
               {"control_samples", r.control_samples}, {"actuator", actuator_name(r.actuator)}, {"airmode", r.airmode},
               {"plant_params", mismatch}, {"rotor_lag_s", r.rotor_lag},
               {"disturbance", disturbance_json(r.disturbance)}, {"gust_airspeed_mps", r.gust_airspeed}};
  j["x0"] = r.x0;
  j["x0_on_reference"] = r.x0_on_reference;
  j["orders"] = r.orders;
  j["designed_rate"] = r.designed_rate;
  j["poles"] = poles_to_json(r.poles);
  j["integral_poles"] = r.integral_poles;  // empty: no integral action; else each chain's pole is also the last of "poles"
  j["solver"] = {{"method", r.solver.method},       {"rtol", r.solver.rtol},
                 {"atol", r.solver.atol},           {"steps", r.solver.steps},
                 {"rhs_evals", r.solver.rhs_evals}, {"err_test_fails", r.solver.err_test_fails},
                 {"root_evals", r.solver.root_evals}, {"qsf_evals", r.solver.qsf_evals},
                 {"qsf_evals_rhs", r.solver.qsf_evals_rhs}, {"qsf_evals_roots", r.solver.qsf_evals_roots},
                 {"qsf_evals_log", r.solver.qsf_evals_log}, {"qsf_engine", r.solver.qsf_engine}, {"wall_s", r.solver.wall_s}};
  nlohmann::json checks = nlohmann::json::object();
  for (const auto& c : r.checks) {
    nlohmann::json cj = {{"value", c.value}, {"limit", c.limit}, {"relation", c.relation}, {"pass", c.pass}, {"detail", c.detail}};
    for (auto it = c.extra.begin(); it != c.extra.end(); ++it) cj[it.key()] = it.value();
    checks[c.name] = cj;
  }
  j["checks"] = checks;
  return j;
}

namespace {

/// `names` and `units` attributes of a dataset: one comma-separated entry per column.
void label(core::h5::Writer& w, const std::string& path, const std::vector<std::string>& names,
           const std::vector<std::string>& units) {
  w.attr(path, "names", core::join(names, ","));
  w.attr(path, "units", core::join(units, ","));
}

/// The column names of a per-output dataset: the output names with a suffix ("P1_d", "e_P1^(2)").
std::vector<std::string> suffixed(const std::vector<registry::Coordinate>& cs, const std::string& pre, const std::string& post) {
  std::vector<std::string> out;
  for (const auto& c : cs) out.push_back(pre + c.name + post);
  return out;
}

/// The unit of the k-th time derivative of a quantity in `unit` ("m" → "m/s^2" for k = 2).
std::string per_second(const std::string& unit, int k) {
  return k == 0 ? unit : unit + (k == 1 ? "/s" : "/s^" + std::to_string(k));
}

/// Names and units of the datasets (qsfv-run/2): the model's coordinates on /x /u /y, the tracking
/// errors z̃ chain by chain, the reference derivatives, the bodies.
void label_datasets(core::h5::Writer& w, const RunData& r) {
  using registry::names_of;
  using registry::units_of;
  label(w, "/t", {"t"}, {"s"});
  label(w, "/x", names_of(r.states), units_of(r.states));
  label(w, "/x0", names_of(r.states), units_of(r.states));
  label(w, "/u", names_of(r.inputs), units_of(r.inputs));
  if (!r.ideal && r.u_applied.size() > 0) label(w, "/u_applied", names_of(r.inputs), units_of(r.inputs));
  if (r.u_qsf.size() > 0) label(w, "/u_qsf", names_of(r.inputs), units_of(r.inputs));
  label(w, "/y", names_of(r.outputs), units_of(r.outputs));
  label(w, "/yd", suffixed(r.outputs, "", "_d"), units_of(r.outputs));
  std::vector<std::string> zn, zu, dn, du;
  for (std::size_t i = 0; i < r.outputs.size() && i < r.orders.size(); ++i) {
    if (!r.integral_poles.empty()) {  // ξ_i = ∫ e_i dt
      zn.push_back("xi_" + r.outputs[i].name);
      zu.push_back(r.outputs[i].unit + " s");
    }
    for (int k = 0; k < r.orders[i]; ++k) {
      zn.push_back("e_" + r.outputs[i].name + (k ? "^(" + std::to_string(k) + ")" : ""));
      zu.push_back(per_second(r.outputs[i].unit, k));
    }
  }
  label(w, "/z", zn, zu);
  label(w, "/z_lin", zn, zu);
  const int C = r.outputs.empty() ? 0 : static_cast<int>(r.yd_derivatives.cols()) / static_cast<int>(r.outputs.size());
  for (const auto& c : r.outputs)
    for (int k = 0; k < C; ++k) {
      dn.push_back(c.name + "_d^(" + std::to_string(k) + ")");
      du.push_back(per_second(c.unit, k));
    }
  label(w, "/yd_derivatives", dn, du);
  if (r.rotor.size() > 0) {
    std::vector<std::string> rn, ru;
    for (Eigen::Index i = 1; i <= r.rotor.cols(); ++i) {
      std::string name = "c";  // c1 … cR (appended: GCC 12 misreads "c" + to_string(i) under -Wrestrict)
      name += std::to_string(i);
      rn.push_back(name);
      ru.push_back("-");
    }
    label(w, "/rotor", rn, ru);
  }
  if (r.bodies.size() > 0) {
    std::vector<std::string> bn, bu;
    for (const auto& b : r.body_names)
      for (const char* axis : {"_1", "_2", "_3"}) bn.push_back(b + axis), bu.push_back("m");
    label(w, "/bodies", bn, bu);
    w.attr("/bodies", "bodies", core::join(r.body_names, ","));
  }
}

}  // namespace

namespace {

/// The root attributes: what the file is, the run's verdict, provenance, parameters.
void write_root(core::h5::Writer& w, const RunData& r) {
  w.attr("/", "format", "qsfv-run/2");
  w.attr("/", "model", r.model);
  w.attr("/", "scenario", r.scenario);
  w.attr("/", "qsfv_version", QSFV_VERSION);
  w.attr("/", "created", verify::iso8601_now());
  w.attr("/", "output", r.output);
  w.attr("/", "controller", r.controller);
  w.attr("/", "pass", r.pass ? 1 : 0);
  w.attr("/", "completed", r.completed ? 1 : 0);
  w.attr("/", "stop_reason", r.stop_reason);
  w.attr("/", "config_hash", r.config_hash);
  w.attr("/", "frame", r.frame);
  w.attr("/", "x0_on_reference", r.x0_on_reference ? 1 : 0);
  for (auto it = r.provenance.begin(); it != r.provenance.end(); ++it)
    w.attr("/provenance", it.key(), it.value().is_string() ? it.value().get<std::string>() : it.value().dump());
  w.attr("/", "n", static_cast<int>(r.x.cols()));  // state dimension: /x is N x n
  w.attr("/", "m", static_cast<int>(r.u.cols()));  // input = output dimension
  for (const auto& [k, v] : r.params) w.attr("/params", k, v);
}

/// /loop: how the loop differs from the ideal one.
void write_loop(core::h5::Writer& w, const RunData& r) {
  w.attr("/loop", "description", r.loop);
  w.attr("/loop", "ideal", r.ideal ? 1 : 0);
  w.attr("/loop", "control_rate", r.control_rate);
  w.attr("/loop", "control_delay_periods", r.control_delay);
  w.attr("/loop", "actuator", std::string(actuator_name(r.actuator)));
  w.attr("/loop", "airmode", r.airmode);
  for (const auto& [k, v] : r.plant_params) w.attr("/loop/plant_params", k, v);
  w.attr("/loop", "rotor_lag_s", r.rotor_lag);
  if (r.disturbance.enabled) w.attr("/loop", "disturbance", disturbance_json(r.disturbance).dump());
}

/// /controller: output, orders, poles, gains, A_cl.
void write_controller(core::h5::Writer& w, const RunData& r) {
  w.attr("/controller", "output", r.output);
  w.attr("/controller", "orders", std::span<const int>(r.orders));
  std::vector<double> pre, pim;
  for (const auto& ch : r.poles)
    for (const auto& z : ch) pre.push_back(z.real()), pim.push_back(z.imag());
  w.attr("/controller", "poles", std::span<const double>(pre));
  w.attr("/controller", "poles_imag", std::span<const double>(pim));
  w.attr("/controller", "designed_rate", r.designed_rate);
  // Integral action: one pole per chain (also the last of each chain's poles); /z is then ζ = per
  // chain [xi_i, e_i, …] and K, Acl are of ζ.
  if (!r.integral_poles.empty()) w.attr("/controller", "integral_poles", std::span<const double>(r.integral_poles));
  w.dataset("/controller/K", r.K);
  w.dataset("/controller/Acl", r.Acl);
}

/// /solver: CVODE's settings and statistics.
void write_solver(core::h5::Writer& w, const RunData& r) {
  w.attr("/solver", "method", r.solver.method);
  w.attr("/solver", "rtol", r.solver.rtol);
  w.attr("/solver", "atol", r.solver.atol);
  w.attr("/solver", "steps", r.solver.steps);
  w.attr("/solver", "rhs_evals", r.solver.rhs_evals);
  w.attr("/solver", "err_test_fails", r.solver.err_test_fails);
  w.attr("/solver", "root_evals", r.solver.root_evals);
  w.attr("/solver", "qsf_evals", r.solver.qsf_evals);
  w.attr("/solver", "qsf_evals_rhs", r.solver.qsf_evals_rhs);
  w.attr("/solver", "qsf_evals_roots", r.solver.qsf_evals_roots);
  w.attr("/solver", "qsf_evals_log", r.solver.qsf_evals_log);
  w.attr("/solver", "qsf_engine", r.solver.qsf_engine);
  w.attr("/solver", "wall_s", r.solver.wall_s);
}

/// The sampled series, labelled with names and units.
void write_series(core::h5::Writer& w, const RunData& r) {
  w.dataset("/t", std::span<const double>(r.t));
  w.dataset("/x", r.x);
  w.dataset("/u", r.u);
  if (!r.ideal && r.u_applied.size() > 0) w.dataset("/u_applied", r.u_applied);  // after the actuator
  if (r.u_qsf.size() > 0) w.dataset("/u_qsf", r.u_qsf);  // a replayed log: the exact QSF at its states
  w.dataset("/y", r.y);
  w.dataset("/yd", r.yd);
  w.dataset("/z", r.z);
  w.dataset("/z_lin", r.z_lin);
  w.dataset("/x0", std::span<const double>(r.x0));
  w.dataset("/yd_derivatives", r.yd_derivatives);
  if (r.rotor.size() > 0) w.dataset("/rotor", r.rotor);
  if (r.bodies.size() > 0) w.dataset("/bodies", r.bodies);
  label_datasets(w, r);
}

/// /margins per indicator, /energy_residual, /checks.
void write_margins_and_checks(core::h5::Writer& w, const RunData& r) {
  for (const auto& ind : r.indicators) {
    w.dataset("/margins/" + ind.name, std::span<const double>(r.margins.at(ind.name)));
    w.attr("/margins/" + ind.name, "names", ind.name);
    // The unit is the one the description gives in brackets ("ū [N]: …"); else dimensionless.
    const auto lb = ind.description.find('['), rb = ind.description.find(']');
    w.attr("/margins/" + ind.name, "units", lb < rb && rb != std::string::npos ? ind.description.substr(lb + 1, rb - lb - 1) : "-");
    w.attr("/margins", "threshold_" + ind.name, ind.threshold);
    w.attr("/margins", "description_" + ind.name, ind.description);
  }
  if (!r.energy_residual.empty()) w.dataset("/energy_residual", std::span<const double>(r.energy_residual));
  for (const auto& c : r.checks) {
    w.attr("/checks", c.name + "_value", c.value);
    w.attr("/checks", c.name + "_limit", c.limit);
    w.attr("/checks", c.name + "_pass", c.pass ? 1 : 0);
    w.attr("/checks", c.name + "_detail", c.detail);
    w.attr("/checks", c.name + "_unit", check_unit(c, r));
  }
}

}  // namespace

std::string run_h5_image(const RunData& r, const std::string& path) {
  core::h5::Writer w(path);
  write_root(w, r);
  write_loop(w, r);
  write_controller(w, r);
  write_solver(w, r);
  write_series(w, r);
  write_margins_and_checks(w, r);
  return w.image();
}

void write_run_h5(const RunData& r, const std::string& path) { core::write_file_atomic(path, run_h5_image(r, path)); }

}  // namespace verify
