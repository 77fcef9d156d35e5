// verify/plant_checks.hpp — what `verify` knows about each shipped model beyond the generic
// QSF: its domain indicators (thesis §6.3, §5), input realizability, and energy balance.
// The QSF engine (qsf/) stays model-free; this is the one place that names the car and the SLS.
#pragma once

#include "models/car.hpp"
#include "models/rotors.hpp"
#include "models/sls.hpp"
#include "qsf/flow.hpp"
#include "verify/run.hpp"

#include <array>
#include <cmath>
#include <vector>

namespace verify {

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

template <typename Model>
struct PlantChecks;

// ---- SLS ------------------------------------------------------------------------------
template <>
struct PlantChecks<models::SlungLoad> {
  using Model = models::SlungLoad;
  static constexpr bool has_energy = true;
  static constexpr bool has_rotors = true;

  static std::vector<IndicatorSpec> indicators() {
    return {
        {"cos_phi", "|cos φ| (roll chart of the QSF, (6.18a))", 0.1},
        {"q_dot_Rn3", "q·R n3: rod direction against the thrust axis (6.18b)", 0.1},
        {"thrust", "ū [N]: zero thrust is singular (6.18c)", 0.1},
        {"g_minus_acc", "g − P̈3 [m/s²] (or g − p̈_L3): free fall of the output is singular (6.18d)", 0.5},
        {"cos_theta", "|cos θ| (Euler-angle chart)", 0.1},
        {"cos_beta", "|cos β| (pendulum-angle chart)", 0.1},
        {"cos_alpha", "|cos α|: horizontal rod, ū ∝ 1/cos α (centre output)", 0.1},
        {"sigma_rel", kSigmaRelDescription, kSigmaRelThreshold},
    };
  }

  /// Indicator values at x with input u and σ_rel (see kSigmaRelDescription).
  static void indicator_values(const Model& model, const Eigen::Matrix<double, Model::n, 1>& x,
                               const Eigen::Matrix<double, Model::m, 1>& u, double sigma_rel, double* out) {
    const auto P = Model::pendulum(x(3), x(4));
    const Eigen::Vector3d Rn3 = Model::thrust_axis(x(5), x(6), x(7));
    // ÿ3 along the flow with this input (Taylor step of order 2): the output's vertical acceleration.
    typename qsf::FlowTypes<Model, 2>::XJ X;
    qsf::constant_input_flow<Model, 2>(model, x, u, 2, X);
    const double acc3 = model.h(X)(2).derivative(2);
    out[0] = std::abs(std::cos(x(5)));
    out[1] = P.q.dot(Rn3);
    out[2] = u(0);
    out[3] = model.g - acc3;
    out[4] = std::abs(std::cos(x(6)));
    out[5] = std::abs(std::cos(x(4)));
    out[6] = std::abs(std::cos(x(3)));
    out[7] = sigma_rel;
  }

  /// Indicators that are |s| of a signed quantity s (indices into indicators()), and those s.
  /// The root functions watch s − threshold and s + threshold: |s| − threshold has a V-shaped
  /// minimum at s = 0 that one integrator step can jump over without a sign change.
  static constexpr std::array<int, 4> abs_indicators{0, 4, 5, 6};
  static void abs_indicator_signed(const Model&, const Eigen::Matrix<double, Model::n, 1>& x,
                                   const Eigen::Matrix<double, Model::m, 1>&, double* out) {
    out[0] = std::cos(x(5));
    out[1] = std::cos(x(6));
    out[2] = std::cos(x(4));
    out[3] = std::cos(x(3));
  }

  static double energy(const Model& model, const Eigen::Matrix<double, Model::n, 1>& x) { return model.energy(x); }
  /// dE/dt = −ū (R n3)·v_Q + τ·ω (docs/MODEL-NOTES.md).
  static double power(const Model& model, const Eigen::Matrix<double, Model::n, 1>& x,
                      const Eigen::Matrix<double, Model::m, 1>& u) {
    const Eigen::Vector3d Rn3 = Model::thrust_axis(x(5), x(6), x(7));
    return -u(0) * Rn3.dot(model.drone_velocity(x)) + u.tail<3>().dot(x.tail<3>());
  }

  static Eigen::Vector4d rotor_commands(const Eigen::Matrix<double, Model::m, 1>& u) {
    static const models::RotorConfig rotors{};
    return rotors.px4_commands(u);
  }
};

// ---- kinematic car ----------------------------------------------------------------------
template <>
struct PlantChecks<models::KinematicCar> {
  using Model = models::KinematicCar;
  static constexpr bool has_energy = false;
  static constexpr bool has_rotors = false;

  static std::vector<IndicatorSpec> indicators() {
    return {
        {"cos_theta", "|cos θ|: v = δ1 / cos θ (5.17)", 0.01},
        {"delta1", "|δ1| = |ẏ1| [m/s]: (5.18) divides by δ1²", 1e-5},
        {"cos_phi", "|cos φ|: steering at ±90°", 0.01},
        {"sigma_rel", kSigmaRelDescription, kSigmaRelThreshold},
    };
  }
  static void indicator_values(const Model&, const Eigen::Matrix<double, Model::n, 1>& x,
                               const Eigen::Matrix<double, Model::m, 1>& u, double sigma_rel, double* out) {
    out[0] = std::abs(std::cos(x(2)));
    out[1] = std::abs(u(0) * std::cos(x(2)));  // δ1 = ẏ1 = v cos θ
    out[2] = std::abs(std::cos(x(3)));
    out[3] = sigma_rel;
  }
  /// As for the SLS: cos θ, δ1 and cos φ cross zero, their absolute values are the indicators.
  static constexpr std::array<int, 3> abs_indicators{0, 1, 2};
  static void abs_indicator_signed(const Model&, const Eigen::Matrix<double, Model::n, 1>& x,
                                   const Eigen::Matrix<double, Model::m, 1>& u, double* out) {
    out[0] = std::cos(x(2));
    out[1] = u(0) * std::cos(x(2));
    out[2] = std::cos(x(3));
  }
  static double energy(const Model&, const Eigen::Matrix<double, Model::n, 1>&) { return 0; }
  static double power(const Model&, const Eigen::Matrix<double, Model::n, 1>&, const Eigen::Matrix<double, Model::m, 1>&) {
    return 0;
  }
  static Eigen::Vector4d rotor_commands(const Eigen::Matrix<double, Model::m, 1>&) { return Eigen::Vector4d::Zero(); }
};

}  // namespace verify
