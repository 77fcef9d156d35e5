// verify/config/scenario.hpp — closed-loop scenarios (JSON format `qsfv-scenario/1`, README "Scenario files").
//
// A scenario names the model, parameter overrides, the output choice, the initial state, the
// reference (per output a set point, or a sum of sinusoids plus a polynomial), the chain poles,
// tolerances, duration and sample rate, and optional thresholds / limits for the checks.
// Reference derivatives of any order come from jets (Reference::derivatives), not formulas.
#pragma once

#include "core/errors.hpp"
#include "qsf/jet.hpp"
#include "verify/config/actuator.hpp"
#include "verify/robust/disturbance.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <complex>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace verify {

/// Bad input: the message names the file and the field (or the JSON line/column). Exit code 2.
using core::InputError;

/// y_d(t) = Σ A sin(ω t + φ) + Σ c_k t^k for one output.
struct Sinusoid {
  double amplitude = 0, omega = 0, phase = 0;
};
struct ReferenceSignal {
  std::vector<Sinusoid> sinusoids;
  std::vector<double> polynomial;  ///< c_0, c_1, … (a set point is {c_0})

  template <typename T>
  T eval(const T& t) const {
    using qsf::sin;
    using std::sin;
    T y = t * 0.0;
    for (const auto& s : sinusoids) y += s.amplitude * sin(s.omega * t + s.phase);
    T tk = t * 0.0 + 1.0;
    for (double c : polynomial) {
      y += c * tk;
      tk = tk * t;
    }
    return y;
  }
  /// d[k] = y_d^(k)(t) for k = 0 … D, in closed form: (A sin(ωt + φ))^(k) = A ωᵏ sin(ωt + φ + kπ/2),
  /// one sincos per sinusoid, and the polynomial's derivatives term by term. The same numbers as
  /// eval() on a jet of order D (to rounding: tests/reference_signal_test.cpp) at a fraction of its
  /// cost — the QSF asks for 2N + 1 derivatives of every output at every evaluation.
  template <int D>
  void derivatives(double t, double* d) const {
    for (int k = 0; k <= D; ++k) d[k] = 0;
    for (const auto& s : sinusoids) {
      const double th = s.omega * t + s.phase, sn = std::sin(th), cs = std::cos(th);
      const double cycle[4] = {sn, cs, -sn, -cs};
      double a = s.amplitude;
      for (int k = 0; k <= D; ++k, a *= s.omega) d[k] += a * cycle[k % 4];
    }
    const int P = static_cast<int>(polynomial.size());
    for (int k = 0; k <= D && k < P; ++k) {
      // Σ_{i ≥ 0} c_{k+i} (k+i)!/i! tⁱ
      double ff = 1, ti = 1, sum = 0;
      for (int j = 2; j <= k; ++j) ff *= j;  // k!
      for (int i = 0; k + i < P; ++i) {
        sum += polynomial[static_cast<std::size_t>(k + i)] * ff * ti;
        ff *= static_cast<double>(k + i + 1) / (i + 1);
        ti *= t;
      }
      d[k] += sum;
    }
  }
};

/// Bounds that keep a run's memory and time finite (README "Scenario files").
inline constexpr long kMaxSamples = 200000;    ///< duration × sample_rate
inline constexpr long kMaxControlSamples = 10000000;  ///< duration × control rate (≈ 20 min of QSF evaluations)
inline constexpr double kMaxDuration = 1e5;    ///< s
inline constexpr double kMaxPoleMagnitude = 1e6;  ///< 1/s (faster poles overflow the chain gains)
/// The loop's integrator ("method", --method): auto = CVODE Adams for the continuous loop and ERK
/// for a sampled one; adams / bdf = CVODE's; erk = qsfv's Dormand–Prince 5(4); arkode-erk = the same
/// table through ARKODE's ERKStep, a cross-check (verify/loop/cvode.hpp).
inline constexpr const char* kSolverMethods = "auto, adams, bdf, erk, arkode-erk";
inline bool is_solver_method(std::string_view s) { return s == "auto" || s == "adams" || s == "bdf" || s == "erk" || s == "arkode-erk"; }

struct Scenario {
  std::string name;
  std::string description;
  std::string model;                       ///< a registered model (registry/models.cmake)
  std::map<std::string, double> params;    ///< overrides of the model defaults
  /// "plant": values of the plant only (the controller keeps `params`): a model the QSF does not
  /// know, e.g. {"rotor_drag": 0.23}. --plant-param applies after these.
  std::map<std::string, double> plant_params;
  std::string output;                      ///< one of the model's outputs (default: its first)
  std::vector<double> x0;
  /// "x0": "on_reference": start on the reference, x0 solved from y_d(0) and its derivatives
  /// (z̃(0, x0) = 0, Newton from x0_guess or the zero state); x0 is then the guess.
  bool x0_on_reference = false;
  std::vector<ReferenceSignal> reference;  ///< one per output
  std::vector<std::vector<std::complex<double>>> poles;  ///< one chain per output (the scenario's output)
  /// "poles": {"centre": [...], "load": [...]}: chain poles per output name (--output picks one);
  /// `poles` is then the set of the scenario's own output.
  std::map<std::string, std::vector<std::vector<std::complex<double>>>> poles_by_output;
  /// "integral": {"poles": [p_1, …, p_m]} (or {"poles": {"<output>": [...]}}): integral action on
  /// every output chain, ξ_i = ∫ (y_i − y_d,i) dt, with one extra real pole per chain; empty: none.
  std::vector<double> integral_poles;
  std::map<std::string, std::vector<double>> integral_poles_by_output;
  double duration = 10;
  double sample_rate = 100;
  /// Sampled-data controller ("control": {"rate": Hz, "delay": periods}); rate 0 = continuous.
  /// The QSF is evaluated at t_k = k / rate on x(t_k) and its u held (zero-order hold) from
  /// t_k + delay / rate to t_{k+1} + delay / rate (README "Robustness runs").
  double control_rate = 0;
  double control_delay = 0;
  /// "actuator": "ideal" | "clip" (rotor models: each rotor command clipped to [0, 1], thesis (3.18))
  /// | "px4" (PX4's control allocation: sequential desaturation, models/px4_allocation.hpp).
  ActuatorKind actuator = ActuatorKind::ideal;
  int airmode = 0;  ///< "airmode": PX4's MC_AIRMODE 0 | 1 | 2 (px4 actuator only)
  /// "ground_altitude" [m]: rotor models stop ("ground") when a body's altitude (NED: −z) falls
  /// below it. Default 0: the frame's origin lies on the ground (the built-ins fly at 10 m).
  double ground_altitude = 0;
  /// "full_saturation_limit" [s]: rotor models stop ("saturated") when every rotor command the
  /// controller asks for stays outside [0, 1] this long: no rotor can follow, the craft is lost.
  double full_saturation_limit = 2.0;
  /// "rotor_lag": first-order time constant of the rotors [s] (px4 actuator, sampled control); 0 = none.
  double rotor_lag = 0;
  /// "disturbance": wind, Dryden gusts, drag, measurement noise (verify/robust/disturbance.hpp).
  DisturbanceSpec disturbance;
  double rtol = 1e-10, atol = 1e-12;
  std::string method = "auto";  ///< one of kSolverMethods
  std::map<std::string, double> thresholds;  ///< domain-indicator thresholds (override defaults)
  std::map<std::string, double> limits;      ///< check limits (override defaults)
  std::string source;                        ///< file path or "builtin:<model>/<name>"
  std::string text;                          ///< the JSON exactly as given (provenance)
};

/// Bounds of the sampled-data controller: rate 0 (continuous) or in [1/duration, 1e5] Hz, delay in
/// [0, 100] periods and only with a rate. Throws InputError naming rate_where / delay_where.
void check_control(double rate, double delay, double duration, const std::string& rate_where,
                   const std::string& delay_where);

/// PX4's airmode: 0, 1 or 2, and not 0 only with the px4 actuator. Throws InputError naming `where`.
void check_airmode(int airmode, ActuatorKind actuator, const std::string& where);

/// Bounds of the rotor lag: [0, 1] s, only with a rotor actuator (clip, px4) and a sampled controller.
void check_rotor_lag(double lag, ActuatorKind actuator, double rate, const std::string& where);

/// Check limit overrides (names known for the model, values in range). Throws InputError naming
/// `source` and the field limits.NAME.
void check_limits(const std::string& model, const std::map<std::string, double>& limits, const std::string& source);

/// The top-level fields a scenario may have (scenarios/scenario.schema.json lists the same).
const std::vector<std::string>& scenario_field_names();
/// Parse a scenario from JSON text; `source` is used in error messages. Throws InputError.
Scenario parse_scenario(const std::string& text, const std::string& source);
/// Read a scenario file. Throws InputError (missing file, malformed JSON with line/column, bad field).
Scenario load_scenario_file(const std::string& path);
/// Names of the built-in scenarios of a model (in the order verify runs them).
std::vector<std::string> builtin_scenario_names(const std::string& model);
/// The default set run by a bare `verify --model M` (excludes deliberately failing variants).
std::vector<std::string> default_scenario_names(const std::string& model);
/// A built-in scenario (the same JSON as scenarios/<model>/<name>.json).
Scenario builtin_scenario(const std::string& model, const std::string& name);

/// A built-in scenario name, or a path ending in .json whose "model" must equal `model`.
Scenario resolve_scenario(const std::string& model, const std::string& spec);

/// The current UTC time as ISO 8601 (for the `created` attributes of result files).
std::string iso8601_now();

/// The JSON text of a built-in scenario (what `verify --dump-scenario` prints).
std::string builtin_scenario_text(const std::string& model, const std::string& name);

/// Chain poles from a gains file (`qsfv-gains/1`): {"model", "output", "poles": [[…], …]}.
struct GainsFile {
  std::string model, output;
  std::vector<std::vector<std::complex<double>>> poles;
  std::vector<double> integral_poles;  ///< "integral_poles": one per chain (integral action); empty: none
};
GainsFile load_gains_file(const std::string& path);
/// The same from text; `source` names it in error messages.
GainsFile parse_gains(const std::string& text, const std::string& source);
nlohmann::json poles_to_json(const std::vector<std::vector<std::complex<double>>>& poles);

}  // namespace verify
