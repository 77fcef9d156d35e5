#include "verify/config/scenario.hpp"

#include "core/text.hpp"
#include "core/json.hpp"
#include "core/json_fields.hpp"

#include "core/clock.hpp"
#include "core/files.hpp"
#include "registry/registry.hpp"

#include <algorithm>

#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <sstream>

namespace verify {

namespace {

struct Builtin {
  const char* model;
  const char* name;
  const char* json;
};
const Builtin kBuiltins[] = {
#include "builtin_scenarios.inc"
};

using nlohmann::json;


/// Field access (core/json_fields.hpp) plus the scenario's pole lists.
class Fields : public core::JsonFields<json> {
 public:
  using JsonFields::JsonFields;

  std::vector<std::vector<std::complex<double>>> poles(const json& j, const std::string& path) const {
    array(j, path);
    std::vector<std::vector<std::complex<double>>> chains;
    for (std::size_t i = 0; i < j.size(); ++i) {
      const std::string p = core::indexed(path, i);
      array(j[i], p);
      std::vector<std::complex<double>> c;
      for (std::size_t k = 0; k < j[i].size(); ++k) {
        const std::string q = core::indexed(p, k);
        const auto z = pole(j[i][k], q);
        if (!(z.real() < 0)) fail(q, "pole must have a negative real part (Hurwitz)");
        if (std::abs(z) > kMaxPoleMagnitude) fail(q, "pole magnitude must be at most 1e6 1/s, got " + core::fmt_g(std::abs(z)));
        c.push_back(z);
      }
      chains.push_back(c);
    }
    return chains;
  }
  /// Integral poles: one negative real number per output.
  std::vector<double> integral_poles(const json& j, const std::string& path, std::size_t m) const {
    array(j, path);
    if (j.size() != m) fail(path, "expected one integral pole per output (" + std::to_string(m) + "), got " + std::to_string(j.size()));
    std::vector<double> p;
    for (std::size_t i = 0; i < j.size(); ++i) {
      const std::string q = core::indexed(path, i);
      const double v = number(j[i], q);
      if (!(v < 0)) fail(q, "an integral pole must be a negative real number (Hurwitz), got " + core::fmt_g(v));
      if (-v > kMaxPoleMagnitude) fail(q, "pole magnitude must be at most 1e6 1/s, got " + core::fmt_g(-v));
      p.push_back(v);
    }
    return p;
  }
};

json parse_json(const std::string& text, const std::string& source) { return core::parse_json(text, source); }

std::string read_file(const std::string& path) { return core::read_input_file(path); }

/// What the parser needs to know about the scenario's model (from the registry).
struct ModelShape {
  std::size_t n = 0, m = 0;
  std::vector<std::string> outputs;  ///< the first is the default
  registry::InputCheckSpec input_check;
  bool has_energy = false;
};
ModelShape model_shape(const std::string& model) {
  return registry::visit_model(model, []<typename M>(std::type_identity<M>) {
    using Trait = registry::ModelTrait<M>;
    return ModelShape{M::n, M::m, Trait::outputs(), Trait::input_check, Trait::has_energy};
  });
}

/// Check limits: known keys for this model and their valid ranges (README "What each check means").
void validate_limits(const Fields& F, const std::map<std::string, double>& limits, const ModelShape& shape) {
  std::vector<std::string> known = {"linearity", "decay", "tracking_final", "tracking_rms", "degradation", "agreement", "saturation"};
  if (shape.has_energy) known.push_back("energy");
  const std::string input_key = shape.input_check.limit_key;
  known.push_back(input_key);
  // Rotors: the tolerated excess outside [0, 1] may be 0; a bound must be positive.
  const bool may_be_zero = shape.input_check.kind == registry::InputCheckKind::rotors;
  std::string list;
  for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
  for (const auto& [k, v] : limits) {
    if (std::find(known.begin(), known.end(), k) == known.end())
      F.fail("limits." + k, "unknown limit for this model (known: " + list + ")");
    const bool zero_ok = k == input_key && may_be_zero;
    if (zero_ok ? v < 0 : !(v > 0)) F.fail("limits." + k, std::string("must be ") + (zero_ok ? ">= 0" : "> 0") + ", got " + core::fmt_g(v));
  }
}

/// "integral": {"poles": [p_1, …, p_m]} or {"poles": {"<output>": [...], …}} like "poles".
void parse_integral(const Fields& F, const json& j, Scenario& s, const ModelShape& shape, std::size_t m) {
  F.object(j, "integral");
  F.known_keys(j, "integral", {"poles"});
  const json& p = F.required(j, "poles", "integral");
  if (!p.is_object()) {
    s.integral_poles = F.integral_poles(p, "integral.poles", m);
    return;
  }
  for (auto it = p.begin(); it != p.end(); ++it) {
    if (std::find(shape.outputs.begin(), shape.outputs.end(), it.key()) == shape.outputs.end())
      F.fail("integral.poles." + it.key().substr(0, 40),
             "not an output of model " + s.model + " (known: " + registry::outputs_text(s.model) + ")");
    s.integral_poles_by_output[it.key()] = F.integral_poles(it.value(), "integral.poles." + it.key(), m);
  }
  const auto own = s.integral_poles_by_output.find(s.output);
  if (own == s.integral_poles_by_output.end()) F.fail("integral.poles", "no integral poles for the scenario's output '" + s.output + "'");
  s.integral_poles = own->second;
}

}  // namespace

void check_limits(const std::string& model, const std::map<std::string, double>& limits, const std::string& source) {
  validate_limits(Fields(source), limits, model_shape(model));
}

namespace {

ReferenceSignal parse_reference(const Fields& F, const json& j, const std::string& path) {
  ReferenceSignal r;
  if (j.is_number()) {
    r.polynomial = {F.number(j, path)};
    return r;
  }
  F.object(j, path);
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string key = it.key(), p = path + "." + key;
    if (key == "setpoint") {
      r.polynomial.push_back(F.number(*it, p));
    } else if (key == "polynomial") {
      if (!r.polynomial.empty()) F.fail(p, "give either 'setpoint' or 'polynomial', not both");
      r.polynomial = F.numbers(*it, p);
    } else if (key == "sinusoids") {
      F.array(*it, p);
      for (std::size_t i = 0; i < it->size(); ++i) {
        const std::string q = core::indexed(p, i);
        const json& s = F.object((*it)[i], q);
        Sinusoid sn;
        sn.amplitude = F.number(F.required(s, "amplitude", q), q + ".amplitude");
        sn.omega = F.number(F.required(s, "omega", q), q + ".omega");
        if (s.contains("phase")) sn.phase = F.number(s["phase"], q + ".phase");
        r.sinusoids.push_back(sn);
      }
    } else {
      F.fail(p, "unknown reference field (known: setpoint, polynomial, sinusoids)");
    }
  }
  if (r.polynomial.empty() && r.sinusoids.empty()) F.fail(path, "empty reference");
  return r;
}

std::map<std::string, double> parse_number_map(const Fields& F, const json& j, const std::string& path) {
  F.object(j, path);
  std::map<std::string, double> m;
  for (auto it = j.begin(); it != j.end(); ++it) m[it.key()] = F.number(*it, path + "." + it.key());
  return m;
}

}  // namespace

void check_control(double rate, double delay, double duration, const std::string& rate_where,
                   const std::string& delay_where) {
  if (!std::isfinite(rate) || (rate != 0 && !(rate * duration >= 1.0 && rate <= 1e5)))
    throw InputError(rate_where + ": the control rate must be in [1/duration, 1e5] Hz (duration " + core::fmt_g(duration) +
                     " s), got " + core::fmt_g(rate));
  if (rate * duration > static_cast<double>(kMaxControlSamples))
    throw InputError(rate_where + ": rate x duration = " + core::fmt_g(rate * duration) + " control samples, more than " +
                     core::fmt_g(static_cast<double>(kMaxControlSamples)) + " (a bounded run time)");
  if (!(delay >= 0 && delay <= 100))
    throw InputError(delay_where + ": the delay is in control periods, in [0, 100], got " + core::fmt_g(delay));
  if (delay > 0 && rate == 0)
    throw InputError(delay_where + ": a delay needs a control rate (control.rate in the scenario or --control-rate)");
}

void check_rotor_lag(double lag, ActuatorKind actuator, double rate, const std::string& where) {
  if (!(std::isfinite(lag) && lag >= 0 && lag <= 1))
    throw InputError(where + ": the rotor time constant must be in [0, 1] s, got " + core::fmt_g(lag));
  if (lag > 0 && !uses_rotors(actuator))
    throw InputError(where + ": a rotor lag needs a rotor actuator (--actuator px4 or clip)");
  if (lag > 0 && !(rate > 0))
    throw InputError(where + ": a rotor lag needs a sampled controller (control.rate or --control-rate)");
}

namespace {
/// "disturbance": {"wind_speed": …, …, "noise_std": x | [x, …], "seed": k} (verify/robust/disturbance.hpp).
DisturbanceSpec parse_disturbance(const Fields& F, const json& j, int n) {
  F.object(j, "disturbance");
  DisturbanceSpec d;
  d.enabled = true;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string path = "disturbance." + it.key();
    const std::string where = F.where(path);
    if (it.key() == "noise_std" && it.value().is_array()) {
      d.noise_std = F.numbers(it.value(), path);
      check_noise_size(d, n, where);
    } else {
      set_disturbance_field(d, it.key(), F.number(it.value(), path), where);
    }
  }
  return d;
}
}  // namespace

void check_airmode(int airmode, ActuatorKind actuator, const std::string& where) {
  if (airmode < 0 || airmode > 2)
    throw InputError(where + ": PX4's airmode (MC_AIRMODE) is 0, 1 or 2, got " + std::to_string(airmode));
  if (airmode != 0 && actuator != ActuatorKind::px4) throw InputError(where + ": an airmode needs the px4 actuator (--actuator px4)");
}

const std::vector<std::string>& scenario_field_names() {
  static const std::vector<std::string> names = {
      "format", "name",     "description", "model", "params",  "plant", "output",   "x0",         "x0_guess",
      "reference", "poles", "integral", "duration",    "sample_rate", "tolerances", "method", "thresholds", "limits",
      "control", "actuator", "airmode", "rotor_lag",  "disturbance", "ground_altitude", "full_saturation_limit"};
  return names;
}

namespace {

/// "x0": n numbers, or "on_reference" with an optional "x0_guess" (n numbers, default zeros).
void parse_x0(const Fields& F, const json& j, Scenario& s, std::size_t n) {
  const json& x0 = F.required(j, "x0", "");
  auto count = [&](const std::vector<double>& v, const char* field) {
    if (v.size() != n)
      F.fail(field, "expected " + std::to_string(n) + " numbers for model " + s.model + ", got " + std::to_string(v.size()));
  };
  if (x0.is_string()) {
    if (x0.get<std::string>() != "on_reference")
      F.fail("x0", "expected " + std::to_string(n) + " numbers or \"on_reference\", got " + Fields::echo(x0));
    s.x0_on_reference = true;
    s.x0.assign(n, 0.0);
    if (j.contains("x0_guess")) s.x0 = F.numbers(j["x0_guess"], "x0_guess");
    count(s.x0, "x0_guess");
    return;
  }
  if (j.contains("x0_guess")) F.fail("x0_guess", "only with \"x0\": \"on_reference\"");
  s.x0 = F.numbers(x0, "x0");
  count(s.x0, "x0");
}

/// "poles": one chain per output, or {"<output>": chains, …} naming the model's outputs; the
/// scenario's own output must be among them.
void parse_poles(const Fields& F, const json& j, Scenario& s, const ModelShape& shape, std::size_t m) {
  auto chains = [&](const json& v, const std::string& path) {
    auto p = F.poles(v, path);
    if (p.size() != m)
      F.fail(path, "expected one pole list per output (" + std::to_string(m) + "), got " + std::to_string(p.size()));
    return p;
  };
  if (!j.is_object()) {
    s.poles = chains(j, "poles");
    return;
  }
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (std::find(shape.outputs.begin(), shape.outputs.end(), it.key()) == shape.outputs.end())
      F.fail("poles." + it.key().substr(0, 40), "not an output of model " + s.model + " (known: " + registry::outputs_text(s.model) + ")");
    s.poles_by_output[it.key()] = chains(it.value(), "poles." + it.key());
  }
  const auto own = s.poles_by_output.find(s.output);
  if (own == s.poles_by_output.end()) F.fail("poles", "no poles for the scenario's output '" + s.output + "'");
  s.poles = own->second;
}

}  // namespace

namespace {

/// duration and sample_rate, with the bounded sample count.
void parse_timing(const Fields& F, const json& j, Scenario& s) {
  if (j.contains("duration")) s.duration = F.positive(j["duration"], "duration");
  if (j.contains("sample_rate")) s.sample_rate = F.positive(j["sample_rate"], "sample_rate");
  if (s.duration > kMaxDuration) F.fail("duration", "at most " + std::to_string(static_cast<long>(kMaxDuration)) + " s, got " + Fields::echo(j["duration"]));
  // Bounded memory: every sample stores the state, input, output, z̃ and margins.
  const double samples = s.duration * s.sample_rate;
  if (!(samples >= 1.0) || samples > static_cast<double>(kMaxSamples))
    F.fail(j.contains("sample_rate") ? "sample_rate" : "duration",
           "duration x sample_rate = " + core::fmt_g(samples) + " samples; must be between 1 and " +
               std::to_string(kMaxSamples));
}

/// The loop that flies: sampled control, actuator (airmode, crash limits, rotor lag), disturbance.
void parse_loop(const Fields& F, const json& j, Scenario& s, const ModelShape& shape) {
  if (j.contains("control")) {
    const json& c = F.object(j["control"], "control");
    F.known_keys(c, "control", {"rate", "delay"});
    if (c.contains("rate")) s.control_rate = F.positive(c["rate"], "control.rate");
    if (c.contains("delay")) s.control_delay = F.number(c["delay"], "control.delay");
    check_control(s.control_rate, s.control_delay, s.duration, F.where("control.rate"), F.where("control.delay"));
  }
  if (j.contains("actuator")) {
    const std::string name = F.string(j["actuator"], "actuator");
    const auto kind = actuator_kind(name);
    if (!kind) F.fail("actuator", "unknown actuator " + core::printable(name) + " (known: " + kActuatorChoices + ")");
    s.actuator = *kind;
    if (uses_rotors(s.actuator) && shape.input_check.kind != registry::InputCheckKind::rotors)
      F.fail("actuator", "'" + name + "' needs a rotor model; " + s.model + " has no rotors");
  }
  if (j.contains("airmode")) {
    const double a = F.number(j["airmode"], "airmode");
    if (!(a == 0 || a == 1 || a == 2)) F.fail("airmode", "PX4's airmode (MC_AIRMODE) is 0, 1 or 2, got " + core::fmt_g(a));
    s.airmode = static_cast<int>(a);
    check_airmode(s.airmode, s.actuator, F.where("airmode"));
  }
  if (j.contains("ground_altitude")) {
    s.ground_altitude = F.number(j["ground_altitude"], "ground_altitude");
    if (!(std::abs(s.ground_altitude) <= 1e5)) F.fail("ground_altitude", "must be in [-1e5, 1e5] m, got " + core::fmt_g(s.ground_altitude));
  }
  if (j.contains("full_saturation_limit"))
    s.full_saturation_limit = F.positive(j["full_saturation_limit"], "full_saturation_limit");
  if (j.contains("rotor_lag")) {
    s.rotor_lag = F.number(j["rotor_lag"], "rotor_lag");
    check_rotor_lag(s.rotor_lag, s.actuator, s.control_rate, F.where("rotor_lag"));
  }
  if (j.contains("disturbance")) s.disturbance = parse_disturbance(F, j["disturbance"], static_cast<int>(shape.n));
}

/// tolerances, method, thresholds and limits.
void parse_solver_and_limits(const Fields& F, const json& j, Scenario& s, const ModelShape& shape) {
  if (j.contains("tolerances")) {
    const json& t = F.object(j["tolerances"], "tolerances");
    if (t.contains("rtol")) s.rtol = F.positive(t["rtol"], "tolerances.rtol");
    if (t.contains("atol")) s.atol = F.positive(t["atol"], "tolerances.atol");
  }
  if (j.contains("method")) s.method = F.string(j["method"], "method");
  if (!is_solver_method(s.method)) F.fail("method", "unknown method " + core::printable(s.method) + " (known: " + kSolverMethods + ")");
  if (j.contains("thresholds")) s.thresholds = parse_number_map(F, j["thresholds"], "thresholds");
  for (const auto& [k, v] : s.thresholds)
    if (!(v > 0)) F.fail("thresholds." + k, "a threshold is a positive distance from the singular set, got " + core::fmt_g(v));
  if (j.contains("limits")) s.limits = parse_number_map(F, j["limits"], "limits");
  validate_limits(F, s.limits, shape);
}

}  // namespace

Scenario parse_scenario(const std::string& text, const std::string& source) {
  const json j = parse_json(text, source);
  const Fields F(source);
  F.object(j, "");
  Scenario s;
  s.source = source;
  s.text = text;
  F.known_keys(j, "", scenario_field_names());
  if (j.contains("format") && F.string(j["format"], "format") != "qsfv-scenario/1")
    F.fail("format", "expected \"qsfv-scenario/1\", got " + Fields::echo(j["format"]));
  s.name = F.string(F.required(j, "name", ""), "name");
  // The name becomes part of the output file names: one safe component, never a path.
  if (!core::is_safe_name(s.name))
    F.fail("name", core::printable(s.name, 60) +
                       " is not a safe file name (1-100 characters of A-Z a-z 0-9 . _ + -, not starting with . or -)");
  if (j.contains("description")) s.description = F.string(j["description"], "description");
  s.model = F.string(F.required(j, "model", ""), "model");
  if (!registry::is_model(s.model))
    F.fail("model", "unknown model " + core::printable(s.model, 60) + " (known: " + registry::known_models() + ")");
  const ModelShape shape = model_shape(s.model);
  if (j.contains("params")) s.params = parse_number_map(F, j["params"], "params");
  if (j.contains("plant")) s.plant_params = parse_number_map(F, j["plant"], "plant");
  s.output = shape.outputs.front();
  if (j.contains("output")) s.output = F.string(j["output"], "output");
  if (std::find(shape.outputs.begin(), shape.outputs.end(), s.output) == shape.outputs.end())
    F.fail("output", "unknown output " + core::printable(s.output, 60) + " for model " + s.model + " (known: " +
                         registry::outputs_text(s.model) + ")");
  const std::size_t n = shape.n, m = shape.m;
  parse_x0(F, j, s, n);
  const json& ref = F.array(F.required(j, "reference", ""), "reference");
  if (ref.size() != m)
    F.fail("reference", "expected " + std::to_string(m) + " outputs for model " + s.model + ", got " + std::to_string(ref.size()));
  for (std::size_t i = 0; i < ref.size(); ++i) s.reference.push_back(parse_reference(F, ref[i], core::indexed("reference", i)));
  parse_poles(F, F.required(j, "poles", ""), s, shape, m);
  if (j.contains("integral")) parse_integral(F, j["integral"], s, shape, m);
  parse_timing(F, j, s);
  parse_loop(F, j, s, shape);
  parse_solver_and_limits(F, j, s, shape);
  return s;
}

Scenario load_scenario_file(const std::string& path) { return parse_scenario(read_file(path), path); }

std::vector<std::string> builtin_scenario_names(const std::string& model) {
  std::vector<std::string> v;
  for (const auto& b : kBuiltins)
    if (model == b.model) v.push_back(b.name);
  return v;
}

std::vector<std::string> default_scenario_names(const std::string& model) {
  if (!registry::is_model(model)) return {};
  return registry::visit_model(model, []<typename M>(std::type_identity<M>) { return registry::ModelTrait<M>::default_scenarios(); });
}

Scenario builtin_scenario(const std::string& model, const std::string& name) {
  for (const auto& b : kBuiltins)
    if (model == b.model && name == b.name) {
      Scenario s = parse_scenario(b.json, "builtin:" + model + "/" + name);
      return s;
    }
  std::string known;
  for (const auto& n : builtin_scenario_names(model)) known += (known.empty() ? "" : ", ") + n;
  throw InputError("unknown scenario '" + name + "' for model " + model + " (built in: " + known +
                   "; or give a path to a .json file)");
}

std::string builtin_scenario_text(const std::string& model, const std::string& name) {
  return builtin_scenario(model, name).text;
}

Scenario resolve_scenario(const std::string& model, const std::string& spec) {
  if (spec.size() > 5 && spec.substr(spec.size() - 5) == ".json") {
    Scenario s = load_scenario_file(spec);
    if (s.model != model)
      throw InputError(core::field_where(spec, "model") + ": scenario is for model '" + s.model + "', but --model is '" + model + "'");
    return s;
  }
  return builtin_scenario(model, spec);
}

std::string iso8601_now() { return core::iso8601_now(); }

GainsFile load_gains_file(const std::string& path) { return parse_gains(read_file(path), path); }

GainsFile parse_gains(const std::string& text, const std::string& path) {
  const json j = parse_json(text, path);
  const Fields F(path);
  F.object(j, "");
  if (j.contains("format") && F.string(j["format"], "format") != "qsfv-gains/1")
    F.fail("format", "expected \"qsfv-gains/1\", got " + Fields::echo(j["format"]));
  GainsFile g;
  g.model = F.string(F.required(j, "model", ""), "model");
  if (j.contains("output")) g.output = F.string(j["output"], "output");
  g.poles = F.poles(F.required(j, "poles", ""), "poles");
  if (j.contains("integral_poles")) g.integral_poles = F.integral_poles(j["integral_poles"], "integral_poles", g.poles.size());
  return g;
}

nlohmann::json poles_to_json(const std::vector<std::vector<std::complex<double>>>& poles) {
  json out = json::array();
  for (const auto& chain : poles) {
    json c = json::array();
    for (const auto& p : chain) {
      if (p.imag() == 0.0)
        c.push_back(p.real());
      else
        c.push_back(json::array({p.real(), p.imag()}));
    }
    out.push_back(c);
  }
  return out;
}

}  // namespace verify
