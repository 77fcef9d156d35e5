// verify/robust/turbulence.hpp — seeded Dryden wind turbulence (MIL-F-8785C §3.7, MIL-HDBK-1797,
// low-altitude model) for offline closed-loop simulation.
//
// The turbulence is a frozen spatial field flown through at the airspeed V (Taylor's hypothesis:
// time lag τ = distance / V), so each component is a stationary Gaussian process of time whose
// correlation depends on V τ / L only. With T = L / V the Dryden forms are (MIL-F-8785C §3.7)
//     u:    Φ_u(ω) = σ_u² (2T/π) / (1 + T²ω²)                       R_u(τ) = σ_u² e^{−τ/T}
//     v, w: Φ(ω)   = σ² (T/π) (1 + 3T²ω²) / (1 + T²ω²)²             R(τ)   = σ² (1 − τ/(2T)) e^{−τ/T}
// (one-sided spectra, ∫₀^∞ Φ dω = σ²; R(τ) = ∫₀^∞ Φ(ω) cos ωτ dω). These are the outputs of the
// standard's shaping filters H_u(s) = σ_u √(2T/π) / (1 + Ts) and
// H(s) = σ √(T/π) (1 + √3 Ts) / (1 + Ts)² driven by white noise of one-sided density 1.
//
// GustSeries samples them on a uniform grid with the EXACT discretization (the sampled process
// has exactly these correlations at every lag k·dt, whatever dt — an Euler step does not: at
// dt = T its u variance is 2σ², see tests/turbulence_test.cpp). Randomness comes only from
// core::RandomStream, so a seed gives the same series on every platform.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace verify {

/// Bounded memory: a GustSeries holds at most this many samples (24 bytes each, 240 MB).
inline constexpr std::size_t kMaxGustSamples = 10'000'000;

/// Dryden parameters, all SI: intensities [m/s], length scales [m], airspeed [m/s].
struct DrydenParams {
  double sigma_u = 0, sigma_v = 0, sigma_w = 0;  ///< gust intensities [m/s] (longitudinal, lateral, vertical)
  double L_u = 0, L_v = 0, L_w = 0;              ///< turbulence length scales [m]
  double airspeed = 0;                           ///< V [m/s]: Taylor's frozen-field hypothesis, time = distance / V
};

/// MIL-F-8785C §3.7 / MIL-HDBK-1797 low-altitude model (h < 1000 ft) from the altitude above
/// ground `altitude_m` [m] and the mean wind speed at 20 ft `w20_mps` [m/s]. The standard's
/// formulas are in feet, with h_ft = altitude_m / 0.3048:
///     L_w = h_ft,  L_u = L_v = h_ft / (0.177 + 0.000823 h_ft)^1.2     [ft, converted to m]
///     σ_w = 0.1 W20,  σ_u = σ_v = σ_w / (0.177 + 0.000823 h_ft)^0.4    [same unit as W20: m/s]
/// The standard defines these only for 10 ft ≤ h ≤ 1000 ft, so h_ft is clamped to that range
/// (below 3.048 m the values are those at 3.048 m; above 304.8 m those at 304.8 m — the
/// medium/high-altitude model is not implemented). `airspeed_mps` is passed through.
/// Throws std::invalid_argument for non-finite or negative inputs, or airspeed_mps <= 0.
DrydenParams dryden_low_altitude(double altitude_m, double w20_mps, double airspeed_mps);

/// Gust velocity samples [m/s] in the mean-wind axes (u along the mean wind, v horizontal to its
/// right, w down) at t_k = k·dt, k = 0 … size−1, size = ceil(duration/dt) + 1 (so the last sample
/// is at or just after `duration`). The three components are driven by independent white noise
/// from one core::RandomStream(seed); five normals are drawn per sample whatever the sigmas, so
/// switching one component off (σ = 0, then exactly 0) leaves the other two unchanged.
/// Exact discretization (MIL-HDBK-1797's filters, sampled without approximation):
///   u: first-order Gauss–Markov x_{k+1} = a x_k + σ_u √(1 − a²) n_k, a = e^{−V dt / L_u};
///   v, w: a two-state realization of H(s) with the repeated pole −V/L, stepped by its matrix
///         exponential (closed form for a Jordan block) with the exact discrete process-noise
///         covariance (the closed-form Van Loan integral) through its Cholesky factor.
/// The initial state is drawn from the stationary distribution, so the series is stationary
/// from t = 0. Throws std::invalid_argument on dt <= 0, duration < 0, a negative sigma, a length
/// scale <= 0 or airspeed <= 0 with a sigma > 0, any non-finite input, or more than
/// kMaxGustSamples samples (checked before allocating).
class GustSeries {
 public:
  GustSeries() = default;  ///< empty: at() returns zero
  GustSeries(const DrydenParams& p, double dt, double duration, std::uint64_t seed);

  /// The gust at time t [s]: linear interpolation between samples, clamped to the first/last
  /// sample outside [0, (size−1)·dt] (a NaN t gives the first sample). Allocates nothing: it is
  /// called in an ODE right-hand side.
  Eigen::Vector3d at(double t) const noexcept;
  double dt() const noexcept { return dt_; }
  std::size_t size() const noexcept { return samples_.size(); }
  const std::vector<Eigen::Vector3d>& samples() const noexcept { return samples_; }

 private:
  double dt_ = 0;
  std::vector<Eigen::Vector3d> samples_;
};

}  // namespace verify
