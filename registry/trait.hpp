// registry/trait.hpp — what the jobs know about a model beyond its equations: one trait per
// model, `registry::ModelTrait<Model>`, specialized next to the model's registration
// (registry/<name>.hpp). verify, domain, gain_opt and report read it through the registry
// (registry/registry.hpp) and never name a model (README "Adding a model").
//
// A specialization provides these static members (registry/car.hpp is the shortest example):
//
//   jet_order                        order of the QSF evaluator's jets (Structure::required_jet_order())
//   summary                          one line for `--help` and the README's model table
//   frame                            the coordinate frame of x and y (written into result files)
//   outputs(), with_output(m, name), output_name(m)
//                                    the outputs offered (the first is the default) and how to pick one
//   states(), inputs()               the coordinates: name, unit, meaning (result files, docs, figures);
//                                    state_names(), input_names() are their names
//   output_coordinates(m)            the same for the flat output y of the model's chosen output
//   default_scenarios()              the built-in scenarios `verify --model NAME` runs
//   indicators()                     domain indicators verify watches (IndicatorSpec, ≤ kMaxIndicators)
//   indicator_values(m, x, u, σ_rel, out)   their values (≥ 0; verify stops when one falls below its threshold)
//   abs_indicators, abs_indicator_signed(m, x, u, out)
//                                    indicators that are |s| of a signed s, and those s (root finding)
//   has_energy, energy(m, x), power(m, x, u)        energy balance (dE/dt = power) when the model has one
//   input_check                      input realizability: rotors through the PX4 mixer, or a bound on a
//                                    quantity (InputCheckSpec); rotor models: rotors(), a
//                                    models::RotorSet<R> (R rotors, PX4 mixer, scaling; registry/
//                                    rotorcraft.hpp: plain, clipped and PX4 allocation), and
//                                    lowest_altitude(m, x) (ground contact stops a run); bound
//                                    models: input_quantity(m, x, u)
//   conditions(m), condition_values(m, x, u, v1, out), place_on(probe, name, state, rng),
//   aliases(), reference(), default_slice(), default_box()
//                                    the singular conditions `domain` proves and how to reach them
//   chain_bounds(orders), gain_opt_max_evals        gain_opt's default search box and budget
//   tracking_plot(output), states_plot(), inputs_plot()   report's figure layouts (PlotLayout)
//   aero_bodies(m, x), external_force_rate(m, x, F_drone, F_load)   optional: the bodies the air acts
//                                    on and how external forces move the state (verify disturbances)
//   body_names(), body_positions(m, x, out)   optional: points drawn in report's 3-D path (e.g. the
//                                    drone and its load), 3 coordinates each in `frame`
#pragma once

#include <Eigen/Core>

#include <array>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace registry {

template <typename Model>
struct ModelTrait;

/// One coordinate of the state or the input: its name (as in files and `--param`-style options),
/// its unit ("rad", "m/s", "-" for dimensionless) and what it is, in words for the docs.
struct Coordinate {
  std::string name, unit, meaning;
};

inline std::vector<std::string> names_of(const std::vector<Coordinate>& cs) {
  std::vector<std::string> out;
  for (const auto& c : cs) out.push_back(c.name);
  return out;
}
inline std::vector<std::string> units_of(const std::vector<Coordinate>& cs) {
  std::vector<std::string> out;
  for (const auto& c : cs) out.push_back(c.unit);
  return out;
}

/// A domain indicator of the QSF (thesis §6.3) with its threshold: the run stops (and the
/// `margins` check fails) when the indicator falls below it.
struct IndicatorSpec {
  std::string name;
  std::string description;
  double threshold;
};

/// Room for the indicators of any registered model (fixed buffers on the hot path).
inline constexpr int kMaxIndicators = 16;

/// The generic indicator of every model: how much of its smallest singular value the row-scaled
/// final decoupling matrix has lost since the start of the run,
///     σ_rel(t) = σ_min(S D°(t)) / σ_min(S D°(0)),  S = diag(1 / ‖row i of D°(0)‖).
/// S fixes output units in which every top derivative responds with unit gain at the start (as
/// `domain` does at its reference state); scaling at the start rather than at a fixed nominal
/// state keeps the indicator meaningful for slow references (the car's thesis circle moves at
/// 1/300 m/s, where D° at a 1 m/s nominal would already look 10⁵ times "closer" to singular).
/// The raw σ_min(D°) has units that differ per row and cannot carry a threshold. 1e−4 (four
/// decades lost) trips well before the QSF input blows up (σ_rel ∝ δ1² for the car,
/// ∝ distance for the SLS conditions).
inline constexpr const char* kSigmaRelDescription = "σ_min(S D°)/σ_min(S D°(0)): row-scaled D°, relative to the start";
inline constexpr double kSigmaRelThreshold = 1e-4;
inline IndicatorSpec sigma_rel_indicator() { return {"sigma_rel", kSigmaRelDescription, kSigmaRelThreshold}; }

/// What wind and drag act on (verify disturbances, ModelTrait::aero_bodies): the drone's velocity
/// and thrust axis R n3 (linear rotor drag acts across it), and the load's velocity when there is one.
struct AeroBodies {
  Eigen::Vector3d v_drone, thrust_axis, v_load;
  bool has_load = false;
  /// The plant's rotor drag d [kg/s]: f(x) has −d (I − n nᵀ) v_drone (still air); in a wind w the
  /// disturbance adds the rest, +d (I − n nᵀ) w.
  double rotor_drag = 0;
};

/// How verify and gain_opt judge whether the commanded input can be realized.
///  - rotors: the input is a thrust and body torques [ū, τ] realized by the trait's rotors() (R
///    rotors through their PX4 mixer); every normalized command must lie in [0, 1] (limit
///    `rotor_margin`, default 0: how far outside is tolerated).
///  - bound: a scalar quantity of the run, input_quantity(model, x, u) ≥ 0, must stay at or below
///    the limit `limit_key` (e.g. the car's steering angle |φ| ≤ 85°).
enum class InputCheckKind { rotors, bound };

/// A rotor model's trait: rotors() gives its models::RotorSet<R> (R = rotor_count<Trait>).
template <typename Trait>
concept RotorTrait = requires { Trait::rotors().commands(Eigen::Vector4d::Zero()); };
template <RotorTrait Trait>
inline constexpr int rotor_count = std::remove_cvref_t<decltype(Trait::rotors())>::count;
struct InputCheckSpec {
  InputCheckKind kind = InputCheckKind::bound;
  const char* limit_key = "";  ///< scenario `limits.<key>` (and gain_opt constraint name)
  double default_limit = 0;    ///< in the quantity's units (rotors: tolerated excess, ≥ 0)
  const char* quantity = "";   ///< what is bounded, with units ("max |phi| [rad]")
  const char* metric = "";     ///< short name in gain_opt tables ("phi_max")
};

/// rank: D° loses rank on the condition (σ_min → 0); chart: the state is outside the model's
/// coordinate chart there and the evaluator refuses it (what D° does on the approach is measured).
enum class ConditionKind { rank, chart };

/// A singular condition `domain check` proves (soundness) and searches around (completeness).
struct ConditionSpec {
  std::string name;         ///< also the indicator name (verify's margin name where one exists)
  std::string description;
  std::string source;       ///< where the condition comes from (thesis equation, chart, this analysis)
  ConditionKind kind = ConditionKind::rank;
  double threshold = 0;     ///< |indicator| below this explains a near-singular slice point (verify's threshold)
  double eps = 0;           ///< completeness search: every |indicator| ≥ eps (times --eps-scale)
  /// Coordinate moved by d to approach the condition / step just off it; a comma-separated list
  /// when one coordinate can be tangent to the condition (per sample, `check` moves the one the
  /// indicator is most sensitive to).
  std::string perturb;
  bool thesis = true;       ///< listed a priori (the thesis or the model's derivation); false: found by `domain check`
};

/// A closed interval [lo, hi].
struct Range {
  double lo = 0, hi = 0;
};

/// A 2-D slice: x and y coordinate names and ranges.
struct SliceSpec {
  std::string x, y;
  Range xr, yr;
};

/// How `report` draws a model's time histories: panels of channels (columns of /x, /u or y − y_d)
/// with gnuplot enhanced-text labels. A model without layouts gets one panel per dataset.
struct PlotChannel {
  int index;          ///< column
  std::string label;  ///< legend (gnuplot enhanced text)
  std::string key;    ///< .dat column header (plain)
};
struct PlotPanel {
  std::vector<PlotChannel> channels;
  std::string title, ylabel;
  bool input_limit = false;  ///< draw ± the inputs check's limit (bound models)
};
struct PlotLayout {
  std::vector<PlotPanel> panels;
  std::string caption;
  int height = 600;  ///< pixels
};

/// gain_opt's default search interval [lo, hi] of |λ| per chain (orders as the QSFA found them).
using ChainBounds = std::vector<std::pair<double, double>>;

/// A condition built from one of verify's indicators (same name, description and threshold).
template <typename Model>
ConditionSpec condition_from_indicator(const std::string& name, const std::string& source, ConditionKind kind,
                                       double eps, const std::string& perturb) {
  for (const auto& s : ModelTrait<Model>::indicators())
    if (s.name == name) return {s.name, s.description, source, kind, s.threshold, eps, perturb, true};
  throw std::logic_error(std::string(Model::name) + ": no indicator " + name);
}

}  // namespace registry
