// verify/robust/turbulence.cpp — Dryden turbulence (MIL-F-8785C §3.7, MIL-HDBK-1797): low-altitude
// parameters and the exact discretization of the shaping filters.
//
// Each component is generated as a unit-variance process in normalized time s = t / T
// (T = L / V; the Dryden correlations depend on t / T only) and scaled by its σ:
//   u: y = √2 / (1 + s) · w. Exact step: x ← a x + √(1 − a²) n, a = e^{−η}, η = dt / T.
//   v, w: y = (1 + √3 s) / (1 + s)² · w, realized with the Jordan block
//         x₁' = −x₁ + x₂, x₂' = −x₂ + w,   y = (1 − √3) x₁ + √3 x₂
//         (x₂ = w/(s+1), x₁ = w/(s+1)², so y = w (1 − √3 + √3 (s + 1)) / (s + 1)²).
// w is unit-intensity white noise; (1/2π) ∫ |G(jω)|² dω = 1 for both filters, so y has variance
// 1 (the standard's H(s) carry the extra √(1/π) of its one-sided spectral convention).
// Second-order exact step (Van Loan's integrals in closed form, A the Jordan block above):
//   Φ = e^{Aη} = e^{−η} [1 η; 0 1],   e^{Aτ} B = e^{−τ} [τ; 1],
//   Q = ∫₀^η e^{Aτ} B Bᵀ e^{Aᵀτ} dτ = ∫₀^η e^{−2τ} [τ² τ; τ 1] dτ
//     = [ P₂(2η)/4  P₁(2η)/4 ; P₁(2η)/4  P₀(2η)/2 ],
//   P_n(y) = 1 − e^{−y} Σ_{k≤n} y^k / k!  (the regularized incomplete gamma P(n+1, y)).
// The stationary covariance is Q at η → ∞: [1/4 1/4; 1/4 1/2] (and c P cᵀ = 1 for
// c = [1 − √3, √3]); its Cholesky factor is [1/2 0; 1/2 1/2].
#include "verify/robust/turbulence.hpp"

#include "core/random.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace verify {

namespace {

constexpr double kFoot = 0.3048;  // [m], exact by definition

void require(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("turbulence: ") + what);
}

/// P_n(y) = 1 − e^{−y} Σ_{k≤n} y^k/k!. For y < 1 as the tail e^{−y} Σ_{k>n} y^k/k!, because the
/// difference 1 − … loses all digits when y ≪ 1 (P₂(y) ≈ y³/6: a 1 ms step with T = 30 s).
double poisson_tail(int n, double y) {
  if (n == 0) return -std::expm1(-y);
  if (y > 745.0) return 1.0;  // e^{−y} underflows; the polynomial could overflow (0 · ∞)
  if (y < 1.0) {
    double term = 1.0;
    for (int k = 1; k <= n + 1; ++k) term *= y / k;  // y^{n+1} / (n+1)!
    double sum = 0.0;
    for (int k = n + 2; term > 1e-18 * sum; ++k) {
      sum += term;
      term *= y / k;
    }
    return std::exp(-y) * sum;
  }
  double term = 1.0, partial = 1.0;
  for (int k = 1; k <= n; ++k) partial += (term *= y / k);
  return 1.0 - std::exp(-y) * partial;
}

/// Unit-variance first-order Gauss–Markov process (the u filter), exact step of η = dt / T.
struct FirstOrder {
  double a = 0, b = 0;  // x ← a x + b n
  double x = 0;
  explicit FirstOrder(double eta) : a(std::exp(-eta)), b(std::sqrt(-std::expm1(-2.0 * eta))) {}
};

/// Unit-variance second-order Dryden process (the v and w filters), exact step of η = dt / T.
struct SecondOrder {
  Eigen::Matrix2d Phi, Lq;  // x ← Φ x + L_Q n,  L_Q L_Qᵀ = Q
  Eigen::Vector2d x = Eigen::Vector2d::Zero();
  explicit SecondOrder(double eta) {
    const double e = std::exp(-eta);
    Phi << e, eta * e, 0.0, e;
    const double q11 = poisson_tail(2, 2.0 * eta) / 4.0;
    const double q12 = poisson_tail(1, 2.0 * eta) / 4.0;
    const double q22 = poisson_tail(0, 2.0 * eta) / 2.0;
    // 2×2 Cholesky; det Q > 0 for every η > 0 (Cauchy–Schwarz, τ and 1 independent): the
    // guards only catch rounding and an underflowing q11 (η below ~1e-100).
    const double l11 = std::sqrt(q11), l21 = l11 > 0 ? q12 / l11 : 0.0;
    Lq << l11, 0.0, l21, std::sqrt(std::max(0.0, q22 - l21 * l21));
  }
  double output() const { return (1.0 - std::sqrt(3.0)) * x(0) + std::sqrt(3.0) * x(1); }
};

/// The number of samples, validated before anything is allocated.
std::size_t sample_count(double dt, double duration) {
  require(std::isfinite(dt) && dt > 0, "dt must be finite and > 0");
  require(std::isfinite(duration) && duration >= 0, "duration must be finite and >= 0");
  const double n = std::ceil(duration / dt) + 1.0;
  require(n <= static_cast<double>(kMaxGustSamples), "more than kMaxGustSamples samples");
  return static_cast<std::size_t>(n);
}

/// T = L / V of a component, validated; 0 for a component that is off (σ = 0).
double time_scale(double sigma, double L, double V, const char* what) {
  require(std::isfinite(sigma) && sigma >= 0, what);
  require(std::isfinite(L), what);
  if (sigma == 0) return 0;
  require(L > 0 && std::isfinite(V) && V > 0, what);
  return L / V;
}

}  // namespace

DrydenParams dryden_low_altitude(double altitude_m, double w20_mps, double airspeed_mps) {
  require(std::isfinite(altitude_m) && altitude_m >= 0, "altitude must be finite and >= 0");
  require(std::isfinite(w20_mps) && w20_mps >= 0, "W20 must be finite and >= 0");
  require(std::isfinite(airspeed_mps) && airspeed_mps > 0, "airspeed must be finite and > 0");
  // MIL-F-8785C §3.7: the low-altitude formulas hold for 10 ft <= h <= 1000 ft only.
  const double h_ft = std::clamp(altitude_m / kFoot, 10.0, 1000.0);
  const double d = 0.177 + 0.000823 * h_ft;
  DrydenParams p;
  p.L_w = h_ft * kFoot;
  p.L_u = p.L_v = h_ft / std::pow(d, 1.2) * kFoot;
  p.sigma_w = 0.1 * w20_mps;  // a ratio: σ in the unit of W20
  p.sigma_u = p.sigma_v = p.sigma_w / std::pow(d, 0.4);
  p.airspeed = airspeed_mps;
  return p;
}

GustSeries::GustSeries(const DrydenParams& p, double dt, double duration, std::uint64_t seed) {
  require(std::isfinite(p.airspeed), "airspeed must be finite");
  const double Tu = time_scale(p.sigma_u, p.L_u, p.airspeed, "sigma_u >= 0, L_u > 0, airspeed > 0 needed");
  const double Tv = time_scale(p.sigma_v, p.L_v, p.airspeed, "sigma_v >= 0, L_v > 0, airspeed > 0 needed");
  const double Tw = time_scale(p.sigma_w, p.L_w, p.airspeed, "sigma_w >= 0, L_w > 0, airspeed > 0 needed");
  const std::size_t n = sample_count(dt, duration);
  dt_ = dt;
  samples_.assign(n, Eigen::Vector3d::Zero());

  // A component that is off gets a dummy filter (η = 1) and is never written: it stays exactly 0.
  FirstOrder u(Tu > 0 ? dt / Tu : 1.0);
  SecondOrder v(Tv > 0 ? dt / Tv : 1.0), w(Tw > 0 ? dt / Tw : 1.0);
  core::RandomStream rng(seed);
  // Stationary start: x₀ ~ N(0, P), P = 1 for u and [1/4 1/4; 1/4 1/2] (Cholesky [1/2 0; 1/2 1/2]).
  u.x = rng.normal();
  for (SecondOrder* f : {&v, &w}) {
    const double n1 = rng.normal(), n2 = rng.normal();
    f->x = Eigen::Vector2d(0.5 * n1, 0.5 * (n1 + n2));
  }
  for (std::size_t k = 0;; ++k) {
    Eigen::Vector3d& g = samples_[k];
    if (p.sigma_u > 0) g(0) = p.sigma_u * u.x;
    if (p.sigma_v > 0) g(1) = p.sigma_v * v.output();
    if (p.sigma_w > 0) g(2) = p.sigma_w * w.output();
    if (k + 1 == n) break;
    // Five normals per step always, in a fixed order, so the components do not depend on
    // which of the others are on.
    u.x = u.a * u.x + u.b * rng.normal();
    for (SecondOrder* f : {&v, &w}) {
      const double n1 = rng.normal(), n2 = rng.normal();
      f->x = f->Phi * f->x + f->Lq * Eigen::Vector2d(n1, n2);
    }
  }
}

Eigen::Vector3d GustSeries::at(double t) const noexcept {
  if (samples_.empty()) return Eigen::Vector3d::Zero();
  const double s = t / dt_;
  const std::size_t last = samples_.size() - 1;
  if (!(s > 0)) return samples_.front();  // also a NaN t
  if (s >= static_cast<double>(last)) return samples_.back();
  const auto k = static_cast<std::size_t>(s);  // floor: s > 0, and k < last since s < last
  const double f = s - static_cast<double>(k);
  return (1.0 - f) * samples_[k] + f * samples_[k + 1];
}

}  // namespace verify
