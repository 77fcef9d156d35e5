// verify/robust/disturbance.hpp — wind, Dryden gusts, drag and measurement noise in a robustness run.
//
// The air moves with w(t) = w̄ + C gust(t): a mean horizontal wind w̄ (speed, direction it blows
// towards, clockwise from north) plus Dryden turbulence (verify/robust/turbulence.hpp, MIL-F-8785C /
// MIL-HDBK-1797) in the mean-wind axes C = [along, right, down]. Relative to the air, each body
// feels quadratic drag F = −k |v − w| (v − w) (k = ½ ρ C_d A [kg/m]). Rotor drag is the plant's
// parameter rotor_drag (d [kg/s], models/sls.hpp, models/quadrotor.hpp): its model has the still-air
// force −d (I − n nᵀ) v across the thrust axis n = R n3, and the wind adds +d (I − n nᵀ) w, so the
// drone feels −d (I − n nᵀ)(v − w) (linear in the in-plane airspeed). The model turns the forces into ẋ
// (ModelTrait::external_force_rate) and the energy balance gains their power F·v, so the energy
// check stays exact in a disturbed run. Measurement noise is additive, per state, on the state
// the sampled-data controller sees. All randomness is seeded (core/random.hpp).
#pragma once

#include "core/errors.hpp"
#include "core/random.hpp"
#include "registry/trait.hpp"
#include "verify/robust/turbulence.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

namespace verify {

/// Scenario field "disturbance" (README "Robustness runs"); the same names are the campaign
/// variables `disturbance.<name>` and the keys of `verify --disturbance NAME=VALUE`.
struct DisturbanceSpec {
  bool enabled = false;          ///< any disturbance configured (then drag acts even in calm air)
  double wind_speed = 0;         ///< mean horizontal wind [m/s]
  double wind_direction = 0;     ///< direction the wind blows towards [deg, clockwise from north]
  double gust_w20 = 0;           ///< Dryden intensity: wind speed at 20 ft [m/s]; 0 = none (or from the wind, `gusts`)
  double gusts = 0;              ///< 1: Dryden gusts with W20 from the mean wind (dryden_w20_from_wind) when gust_w20 is 0
  double gust_altitude = 10;     ///< height above ground for the Dryden scales [m]
  double drag_drone = 0.025;     ///< k_Q [kg/m] (½ ρ C_d A of a 1.6 kg quadrotor, C_d A ≈ 0.04 m²)
  double drag_load = 0.003;      ///< k_L [kg/m] (a small load, C_d A ≈ 0.005 m²)
  std::vector<double> noise_std; ///< empty: none; one value: every state; else one per state [state units]
  std::uint64_t seed = 1;        ///< gusts use stream 1 of this seed, noise stream 2

  bool aero() const { return enabled; }
  bool noise() const;
};

/// The field names DisturbanceSpec accepts (for messages and the campaign's variable check).
const std::vector<std::string>& disturbance_fields();
/// Set one field by name, validating its range; `where` names the source in the error (exit 2).
/// "noise_std" sets one value for every state.
void set_disturbance_field(DisturbanceSpec& d, const std::string& name, double value, const std::string& where);
/// Check noise_std's length against the state dimension.
void check_noise_size(const DisturbanceSpec& d, int n, const std::string& where);

/// W20, the wind speed at 20 ft, from the mean wind W(h) at the gust altitude h by the logarithmic
/// profile of MIL-F-8785C / MIL-HDBK-1797: W(h) = W20 ln(h/z0) / ln(20 ft/z0), z0 = 0.15 ft
/// (h clamped to 10 … 1000 ft as the Dryden scales are).
double dryden_w20_from_wind(double wind_speed, double altitude_m);
/// The W20 of a run: gust_w20, else (gusts = 1) from the mean wind, else 0 (no gusts).
double effective_w20(const DisturbanceSpec& d);

/// The wind field of a run: mean wind plus the seeded gust series over [0, duration]. The frozen
/// turbulence is flown through at `airspeed` [m/s] (the drone's speed relative to the mean wind;
/// 0: a hovering drone, i.e. the mean wind speed), floored at 1 m/s so that calm hover keeps a
/// finite time scale.
class WindField {
 public:
  WindField(const DisturbanceSpec& d, double duration, double airspeed = 0);
  /// w(t) in NED [m/s]. Does not allocate.
  Eigen::Vector3d at(double t) const;
  const GustSeries& gusts() const { return gusts_; }

 private:
  Eigen::Vector3d mean_, along_, right_;
  GustSeries gusts_;
};

/// Aerodynamic forces of a disturbance on a model with aero bodies (ModelTrait::aero_bodies).
template <typename Model>
class AeroDisturbance {
 public:
  using Trait = registry::ModelTrait<Model>;
  using X = Eigen::Matrix<double, Model::n, 1>;
  AeroDisturbance(const DisturbanceSpec& d, double duration, double airspeed = 0)
      : d_(d), wind_(d, duration, airspeed) {}

  /// ẋ += the state rate of the drag forces at (t, x); power += their power (energy balance).
  void add(const Model& plant, double t, const X& x, X& dx, double& power) const {
    const registry::AeroBodies b = Trait::aero_bodies(plant, x);
    const Eigen::Vector3d w = wind_.at(t);
    const Eigen::Vector3d vq = b.v_drone - w;
    // Rotor drag −d (I − n nᵀ)(v − w): the model's f(x) has the still-air part −d (I − n nᵀ) v.
    const Eigen::Vector3d w_across = w - b.thrust_axis.dot(w) * b.thrust_axis;
    const Eigen::Vector3d F_drone = -d_.drag_drone * vq.norm() * vq + b.rotor_drag * w_across;
    Eigen::Vector3d F_load = Eigen::Vector3d::Zero();
    if (b.has_load) {
      const Eigen::Vector3d vl = b.v_load - w;
      F_load = -d_.drag_load * vl.norm() * vl;
    }
    dx += Trait::external_force_rate(plant, x, F_drone, F_load);
    power += F_drone.dot(b.v_drone) + F_load.dot(b.v_load);
  }
  const WindField& wind() const { return wind_; }

 private:
  DisturbanceSpec d_;
  WindField wind_;
};

/// Does the model say what the air acts on?
template <typename Model>
concept HasAeroBodies = requires(const Model& m, const Eigen::Matrix<double, Model::n, 1>& x) {
  registry::ModelTrait<Model>::aero_bodies(m, x);
};

/// Additive measurement noise on the state the sampled controller sees (stream 2 of the seed).
class MeasurementNoise {
 public:
  MeasurementNoise(const DisturbanceSpec& d, int n);
  /// x += σ ⊙ ν, ν standard normal. Does not allocate.
  void corrupt(double* x, int n);

 private:
  std::vector<double> std_;
  core::RandomStream rng_;
};

}  // namespace verify
