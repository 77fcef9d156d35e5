// tests/turbulence_test.cpp — Dryden turbulence (verify/robust/turbulence.hpp) against closed forms.
//
// Closed forms (MIL-F-8785C §3.7; T = L / V, one-sided spectra in ω = V Ω,
// R(τ) = ∫₀^∞ Φ(ω) cos ωτ dω, with ∫₀^∞ cos ωτ / (1 + T²ω²) dω = (π / 2T) e^{−τ/T} and
// ∫₀^∞ cos ωτ / (1 + T²ω²)² dω = (π / 4T) (1 + τ/T) e^{−τ/T}):
//   u: Φ = σ² (2T/π) / (1 + T²ω²)                → R_u(τ) = σ² e^{−τ/T}
//   v, w: Φ = σ² (T/π) (1 + 3T²ω²)/(1 + T²ω²)², and (1 + 3x²)/(1 + x²)² = 3/(1 + x²) − 2/(1 + x²)²,
//                                                → R(τ) = σ² [3/2 − (1 + τ/T)/2] e^{−τ/T}
//                                                       = σ² (1 − τ/(2T)) e^{−τ/T}
// (the same R follows from the implementation's state space: c e^{Aτ} P cᵀ, see turbulence.cpp).
//
// Tolerances. Every statistic is a lag covariance γ̂(m) = Σ_k x_k x_{k+m} / (N − m) of a
// zero-mean Gaussian series; Bartlett's formula gives its standard deviation
//   sd(γ̂(m)) ≈ √( Σ_j [γ(j)² + γ(j+m) γ(j−m)] / N )      (sum over all integers j),
// evaluated below from the closed form itself (so the bound knows the series' correlation),
// and a check passes within kZ = 5 of these standard deviations (a correct generator with an
// arbitrary seed fails a given check with probability 6e−7). The checks are deterministic for
// the fixed seed; each prints its measured value on a "[ measured ]" line.
//   1. Stationary variances (dt = 0.5 s, T_u = 2 s, T_v = 3 s, T_w = 1 s; 2e6 samples) = σ².
//   2. Autocorrelations at 0.5 … 6 s match the closed forms, including the zero crossing of v
//      and w at τ = 2T; planted: the first-order form σ² e^{−τ/T} for v FAILS at τ = T.
//      u, v, w are uncorrelated (independent noise).
//   3. Exactness: at dt = T (η = 1) the variances and lag-1, lag-2 covariances still match;
//      planted: the Euler step of the u filter at the same dt has variance 2σ² (x_{k+1} =
//      σ √2 n_k: the Euler factor 1 − η vanishes) and FAILS the same tolerance.
//   4. dryden_low_altitude at h = 10 m, W20 = 7.7 m/s against a hand computation; clamping.
//   5. Determinism, σ = 0, sizes, interpolation and clamping of at(), and at() allocates nothing.
//   6. Every invalid input throws std::invalid_argument.
// The replaced global operator new/delete below pair malloc with free on purpose.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

#include "verify/robust/turbulence.hpp"

#include "core/random.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <limits>
#include <new>
#include <stdexcept>
#include <utility>
#include <vector>

// Allocation counter for "at() allocates nothing" (each test file is its own executable).
namespace {
std::atomic<long> g_allocations{0};
std::atomic<std::size_t> g_largest_allocation{0};
void note_allocation(std::size_t n) {
  ++g_allocations;
  std::size_t prev = g_largest_allocation.load();
  while (n > prev && !g_largest_allocation.compare_exchange_weak(prev, n)) {
  }
}
}  // namespace

void* operator new(std::size_t n) {
  note_allocation(n);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  note_allocation(n);
  return std::malloc(n ? n : 1);
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept { return operator new(n, t); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }

namespace {

using verify::DrydenParams;
using verify::GustSeries;

constexpr double kZ = 5.0;                 // tolerance in Bartlett standard deviations
constexpr std::size_t kN = 2'000'000;      // samples of the long series
const std::uint64_t kSeed = core::stream_seed(42, 0, 1);  // stream 1: gusts

using Corr = std::function<double(double)>;  // τ [s] → R(τ)

Corr first_order(double sigma, double T) {
  return [=](double tau) { return sigma * sigma * std::exp(-std::abs(tau) / T); };
}
Corr second_order(double sigma, double T) {
  return [=](double tau) {
    const double a = std::abs(tau) / T;
    return sigma * sigma * (1.0 - 0.5 * a) * std::exp(-a);
  };
}

/// γ̂(m) of component c: Σ_k x_k x_{k+m} / (N − m) (the mean is known to be 0).
double lag_cov(const std::vector<Eigen::Vector3d>& s, int c, std::size_t m) {
  double sum = 0;
  for (std::size_t k = 0; k + m < s.size(); ++k) sum += s[k](c) * s[k + m](c);
  return sum / static_cast<double>(s.size() - m);
}

/// Bartlett: sd(γ̂(m)) ≈ √(Σ_j [γ(j)² + γ(j+m)γ(j−m)] / N), j over ±(m + 60 T/dt) (the terms
/// beyond are < e^{−120}).
double bartlett_sd(const Corr& R, double T, double dt, long m, std::size_t n) {
  const long J = m + static_cast<long>(60.0 * T / dt) + 1;
  double s = 0;
  for (long j = -J; j <= J; ++j)
    s += R(j * dt) * R(j * dt) + R((j + m) * dt) * R((j - m) * dt);
  return std::sqrt(s / static_cast<double>(n));
}

/// sd of the cross covariance Σ x_k y_k / N of two independent series: √(Σ_j γ_x(j) γ_y(j) / N).
double cross_sd(const Corr& Rx, const Corr& Ry, double T, double dt, std::size_t n) {
  const long J = static_cast<long>(60.0 * T / dt) + 1;
  double s = 0;
  for (long j = -J; j <= J; ++j) s += Rx(j * dt) * Ry(j * dt);
  return std::sqrt(s / static_cast<double>(n));
}

double cross_cov(const std::vector<Eigen::Vector3d>& s, int a, int b) {
  double sum = 0;
  for (const auto& g : s) sum += g(a) * g(b);
  return sum / static_cast<double>(s.size());
}

// The long series of tests 1 and 2: V = 10 m/s, T_u = 2 s, T_v = 3 s, T_w = 1 s, dt = 0.5 s.
constexpr double kV = 10, kDt = 0.5;
DrydenParams fine_params() {
  DrydenParams p;
  p.sigma_u = 1.5, p.sigma_v = 1.2, p.sigma_w = 0.8;
  p.L_u = 20, p.L_v = 30, p.L_w = 10;
  p.airspeed = kV;
  return p;
}
const GustSeries& fine_series() {
  static const GustSeries g(fine_params(), kDt, kDt * static_cast<double>(kN - 1), kSeed);
  return g;
}

struct Component {
  int c;
  double sigma, T;
  Corr R;
};
std::vector<Component> components(const DrydenParams& p) {
  const double Tu = p.L_u / p.airspeed, Tv = p.L_v / p.airspeed, Tw = p.L_w / p.airspeed;
  return {{0, p.sigma_u, Tu, first_order(p.sigma_u, Tu)},
          {1, p.sigma_v, Tv, second_order(p.sigma_v, Tv)},
          {2, p.sigma_w, Tw, second_order(p.sigma_w, Tw)}};
}

// ---------------------------------------------------------------------------------------------
// 1. Stationary variance σ².

TEST(Turbulence, StationaryVarianceIsSigmaSquared) {
  const auto& g = fine_series();
  ASSERT_EQ(g.size(), kN);
  for (const auto& k : components(fine_params())) {
    const double var = lag_cov(g.samples(), k.c, 0);
    const double tol = kZ * bartlett_sd(k.R, k.T, kDt, 0, kN);
    EXPECT_NEAR(var, k.sigma * k.sigma, tol) << "component " << k.c;
    std::printf("[ measured ] component %d: var %.6f (σ² %.6f, tol %.2e)\n", k.c, var, k.sigma * k.sigma, tol);
  }
}

TEST(Turbulence, StartIsStationary) {
  // Ensemble mean over 4000 seeds of x(0)²: σ² (a start at x₀ = 0 gives 0; a start from the
  // identity covariance instead of P gives 3.54 σ² for v, w). x(0) is N(0, σ²), so the sd of the
  // mean of 4000 independent x(0)² is σ² √(2/4000).
  const DrydenParams p = fine_params();
  constexpr int kRuns = 4000;
  double s0[3] = {0, 0, 0};
  for (int r = 0; r < kRuns; ++r) {
    const GustSeries g(p, kDt, 0.0, core::stream_seed(7, static_cast<std::uint64_t>(r), 1));
    for (int c = 0; c < 3; ++c) s0[c] += g.samples()[0](c) * g.samples()[0](c) / kRuns;
  }
  for (const auto& k : components(p)) {
    const double tol = kZ * k.sigma * k.sigma * std::sqrt(2.0 / kRuns);
    EXPECT_NEAR(s0[k.c], k.sigma * k.sigma, tol) << "component " << k.c;
    std::printf("[ measured ] E[x(0)^2] component %d: %.5f (σ² %.5f, tol %.2e)\n", k.c, s0[k.c],
                k.sigma * k.sigma, tol);
  }
}

// ---------------------------------------------------------------------------------------------
// 2. Autocorrelations against the Dryden closed forms.

TEST(Turbulence, AutocorrelationsMatchDrydenClosedForms) {
  const auto& g = fine_series();
  for (const auto& k : components(fine_params())) {
    for (long m : {1L, 2L, 4L, 6L, 12L}) {  // τ = 0.5, 1, 2, 3, 6 s (2T for w at 2 s, for v at 6 s)
      const double tau = static_cast<double>(m) * kDt;
      const double est = lag_cov(g.samples(), k.c, static_cast<std::size_t>(m));
      const double tol = kZ * bartlett_sd(k.R, k.T, kDt, m, kN);
      EXPECT_NEAR(est, k.R(tau), tol) << "component " << k.c << " tau " << tau;
      std::printf("[ measured ] component %d tau %.1f s: R %+.6f (closed form %+.6f, tol %.2e)\n", k.c,
                  tau, est, k.R(tau), tol);
    }
  }
}

TEST(Turbulence, PlantedFirstOrderFormFailsForLateral) {
  // The check above can tell the Dryden second-order shape from an exponential: at τ = T_v = 3 s
  // R_v = σ² e^{−1}/2 = 0.2649, the first-order σ² e^{−1} = 0.5297 — far outside the tolerance.
  const auto& g = fine_series();
  const Component v = components(fine_params())[1];
  const long m = 6;
  const double est = lag_cov(g.samples(), 1, m);
  const double tol = kZ * bartlett_sd(v.R, v.T, kDt, m, kN);
  const double wrong = first_order(v.sigma, v.T)(3.0);
  EXPECT_NEAR(est, 0.5 * std::exp(-1.0) * 1.44, tol);
  EXPECT_GT(std::abs(est - wrong), tol) << "the first-order form must FAIL";
  std::printf("[ measured ] R_v(T) %.6f, first-order form %.6f, tol %.2e\n", est, wrong, tol);
}

TEST(Turbulence, ComponentsAreUncorrelated) {
  const auto& g = fine_series();
  const auto k = components(fine_params());
  for (auto [a, b] : {std::pair{0, 1}, std::pair{0, 2}, std::pair{1, 2}}) {
    const double tol = kZ * cross_sd(k[a].R, k[b].R, std::max(k[a].T, k[b].T), kDt, kN);
    const double cc = cross_cov(g.samples(), a, b);
    EXPECT_NEAR(cc, 0.0, tol) << a << "," << b;
    std::printf("[ measured ] cross cov %d,%d: %+.2e (tol %.2e)\n", a, b, cc, tol);
  }
}

// ---------------------------------------------------------------------------------------------
// 3. Exactness of the discretization at a coarse dt = L / V, and the planted Euler defect.

TEST(Turbulence, ExactAtCoarseStepAndEulerFails) {
  DrydenParams p;
  p.sigma_u = 1.5, p.sigma_v = 1.2, p.sigma_w = 0.8;
  p.L_u = p.L_v = p.L_w = 10;
  p.airspeed = kV;
  const double dt = p.L_u / p.airspeed;  // 1 s = T: η = 1
  const GustSeries g(p, dt, dt * static_cast<double>(kN - 1), kSeed);
  ASSERT_EQ(g.size(), kN);
  for (const auto& k : components(p)) {
    for (long m : {0L, 1L, 2L}) {  // R_v(2T) = 0
      const double est = lag_cov(g.samples(), k.c, static_cast<std::size_t>(m));
      const double tol = kZ * bartlett_sd(k.R, k.T, dt, m, kN);
      EXPECT_NEAR(est, k.R(static_cast<double>(m) * dt), tol) << "component " << k.c << " lag " << m;
      std::printf("[ measured ] coarse component %d lag %ld: R %+.6f (closed form %+.6f, tol %.2e)\n",
                  k.c, m, est, k.R(static_cast<double>(m) * dt), tol);
    }
  }
  // Planted defect: Euler x_{k+1} = x_k (1 − V dt/L) + σ √(2 V dt/L) n_k, stationary variance
  // σ² · 2η / (1 − (1 − η)²) = σ² · 2 / (2 − η) = 2σ² at η = 1.
  const double sigma = p.sigma_u, eta = p.airspeed * dt / p.L_u;
  core::RandomStream rng(kSeed);
  double x = sigma * rng.normal(), sum = 0;
  for (std::size_t k = 0; k < kN; ++k) {
    sum += x * x;
    x = x * (1.0 - eta) + sigma * std::sqrt(2.0 * eta) * rng.normal();
  }
  const double var_euler = sum / static_cast<double>(kN);
  const double tol = kZ * bartlett_sd(first_order(sigma, 1.0), 1.0, dt, 0, kN);
  EXPECT_NEAR(var_euler, 2.0 * sigma * sigma, kZ * 2.0 * sigma * sigma * std::sqrt(2.0 / kN));
  EXPECT_GT(std::abs(var_euler - sigma * sigma), tol) << "Euler must FAIL the exact tolerance";
  std::printf("[ measured ] Euler u variance at dt = L/V: %.5f (σ² %.5f, tol %.2e)\n", var_euler,
              sigma * sigma, tol);
}

// ---------------------------------------------------------------------------------------------
// 4. Low-altitude parameters.

TEST(Turbulence, LowAltitudeParametersByHand) {
  // h = 10 m = 10 / 0.3048 ft = 32.808399 ft; d = 0.177 + 0.000823 · 32.808399 = 0.2040013;
  // ln d = −1.5896289, d^1.2 = e^{−1.9075546} = 0.1484429, d^0.4 = e^{−0.6358515} = 0.5294844.
  // L_w = h = 10 m; L_u = L_v = 32.808399 / 0.1484429 ft = 221.01690 ft = 67.365951 m;
  // σ_w = 0.1 · 7.7 = 0.77 m/s; σ_u = σ_v = 0.77 / 0.5294844 = 1.4542449 m/s.
  const DrydenParams p = verify::dryden_low_altitude(10.0, 7.7, 12.0);
  EXPECT_NEAR(p.L_w, 10.0, 1e-12);
  EXPECT_NEAR(p.L_u, 67.365951, 1e-6);
  EXPECT_NEAR(p.L_v, 67.365951, 1e-6);
  EXPECT_NEAR(p.sigma_w, 0.77, 1e-12);
  EXPECT_NEAR(p.sigma_u, 1.4542449, 1e-7);
  EXPECT_NEAR(p.sigma_v, 1.4542449, 1e-7);
  EXPECT_EQ(p.airspeed, 12.0);
}

TEST(Turbulence, LowAltitudeClampsToTenAndThousandFeet) {
  // 10 ft = 3.048 m: d = 0.177 + 0.00823 = 0.18523, L_u = 10 / 0.18523^1.2 ft = 75.639 ft =
  // 23.054801 m, σ_u = 0.77 / 0.18523^0.4 = 1.5114932. Below 10 ft the values are those at 10 ft.
  for (double h : {0.0, 1.0, 3.0, 3.048}) {
    const DrydenParams p = verify::dryden_low_altitude(h, 7.7, 12.0);
    EXPECT_NEAR(p.L_w, 3.048, 1e-12) << h;
    EXPECT_NEAR(p.L_u, 23.054801, 1e-6) << h;
    EXPECT_NEAR(p.sigma_u, 1.5114932, 1e-7) << h;
  }
  // 1000 ft = 304.8 m: d = 0.177 + 0.823 = 1, so L_u = L_v = L_w = 304.8 m and σ_u = σ_w.
  for (double h : {304.8, 400.0, 5000.0}) {
    const DrydenParams p = verify::dryden_low_altitude(h, 7.7, 12.0);
    EXPECT_NEAR(p.L_w, 304.8, 1e-9) << h;
    EXPECT_NEAR(p.L_u, 304.8, 1e-9) << h;
    EXPECT_NEAR(p.sigma_u, 0.77, 1e-12) << h;
  }
  // Just above 10 ft the clamp is inactive (the values move).
  EXPECT_GT(verify::dryden_low_altitude(3.2, 7.7, 12.0).L_u, 23.06);
}

// ---------------------------------------------------------------------------------------------
// 5. Determinism, σ = 0, sizes, at().

bool bit_identical(const GustSeries& a, const GustSeries& b) {
  return a.size() == b.size() &&
         std::memcmp(a.samples().data(), b.samples().data(), a.size() * sizeof(Eigen::Vector3d)) == 0;
}

TEST(Turbulence, SameSeedSameSeriesOtherSeedDifferent) {
  const DrydenParams p = fine_params();
  const GustSeries a(p, 0.01, 20.0, 1234), b(p, 0.01, 20.0, 1234), c(p, 0.01, 20.0, 1235);
  EXPECT_TRUE(bit_identical(a, b));
  ASSERT_EQ(a.size(), c.size());
  std::size_t differ = 0;
  for (std::size_t k = 0; k < a.size(); ++k)
    differ += a.samples()[k](0) != c.samples()[k](0) && a.samples()[k](1) != c.samples()[k](1) &&
              a.samples()[k](2) != c.samples()[k](2);
  EXPECT_EQ(differ, a.size());
}

TEST(Turbulence, ZeroSigmaIsExactlyZeroAndLeavesTheOthers) {
  DrydenParams p = fine_params();
  const GustSeries full(p, 0.05, 30.0, 99);
  p.sigma_v = 0, p.L_v = 0;  // a length scale is not needed for a component that is off
  const GustSeries no_v(p, 0.05, 30.0, 99);
  ASSERT_EQ(no_v.size(), full.size());
  for (std::size_t k = 0; k < full.size(); ++k) {
    const auto& s = no_v.samples()[k];
    EXPECT_EQ(std::bit_cast<std::uint64_t>(s(1)), 0u) << k;  // +0.0, not −0.0
    EXPECT_EQ(std::bit_cast<std::uint64_t>(s(0)), std::bit_cast<std::uint64_t>(full.samples()[k](0)));
    EXPECT_EQ(std::bit_cast<std::uint64_t>(s(2)), std::bit_cast<std::uint64_t>(full.samples()[k](2)));
  }
  const GustSeries none(DrydenParams{}, 0.1, 1.0, 5);  // all off, airspeed 0 allowed then
  ASSERT_EQ(none.size(), 11u);
  for (const auto& s : none.samples()) EXPECT_TRUE((s.array() == 0.0).all());
}

TEST(Turbulence, SizeIsCeilDurationOverDtPlusOne) {
  const DrydenParams p = fine_params();
  EXPECT_EQ(GustSeries(p, 0.5, 10.0, 1).size(), 21u);
  EXPECT_EQ(GustSeries(p, 0.5, 10.1, 1).size(), 22u);
  EXPECT_EQ(GustSeries(p, 0.5, 0.0, 1).size(), 1u);
  EXPECT_EQ(GustSeries(p, 0.25, 10.0, 1).dt(), 0.25);
  const GustSeries empty;
  EXPECT_EQ(empty.size(), 0u);
  EXPECT_TRUE(empty.at(1.0).isZero(0.0));
}

TEST(Turbulence, AtInterpolatesLinearlyAndClamps) {
  const GustSeries g(fine_params(), 0.5, 10.0, 3);  // samples at 0, 0.5, …, 10
  const auto& s = g.samples();
  for (std::size_t k = 0; k + 1 < s.size(); ++k) {
    const double t = 0.5 * static_cast<double>(k);
    EXPECT_TRUE(g.at(t).isApprox(s[k], 1e-14)) << k;
    const Eigen::Vector3d mid = 0.75 * s[k] + 0.25 * s[k + 1];
    EXPECT_LT((g.at(t + 0.125) - mid).norm(), 1e-14 * (1 + mid.norm())) << k;
  }
  EXPECT_EQ(g.at(-1.0), s.front());
  EXPECT_EQ(g.at(-std::numeric_limits<double>::infinity()), s.front());
  EXPECT_EQ(g.at(std::numeric_limits<double>::quiet_NaN()), s.front());
  EXPECT_EQ(g.at(10.0), s.back());
  EXPECT_EQ(g.at(1e9), s.back());
  EXPECT_EQ(g.at(std::numeric_limits<double>::infinity()), s.back());
}

TEST(Turbulence, AtAllocatesNothing) {
  const GustSeries g(fine_params(), 0.01, 100.0, 8);
  double acc = 0;
  const long before = g_allocations.load();
  for (int i = 0; i < 100000; ++i) acc += g.at(-1.0 + 1.03e-3 * i).sum();
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_TRUE(std::isfinite(acc));
  // The counter works: a vector allocates.
  const long mid = g_allocations.load();
  auto* v = new std::vector<double>(10);
  EXPECT_GE(g_allocations.load() - mid, 2);
  delete v;
}

// ---------------------------------------------------------------------------------------------
// 6. Invalid inputs.

TEST(Turbulence, LowAltitudeRejectsBadInputs) {
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  using verify::dryden_low_altitude;
  EXPECT_THROW(dryden_low_altitude(nan, 7.7, 10), std::invalid_argument);
  EXPECT_THROW(dryden_low_altitude(inf, 7.7, 10), std::invalid_argument);
  EXPECT_THROW(dryden_low_altitude(-1, 7.7, 10), std::invalid_argument);
  EXPECT_THROW(dryden_low_altitude(10, nan, 10), std::invalid_argument);
  EXPECT_THROW(dryden_low_altitude(10, inf, 10), std::invalid_argument);
  EXPECT_THROW(dryden_low_altitude(10, -0.1, 10), std::invalid_argument);
  EXPECT_THROW(dryden_low_altitude(10, 7.7, 0), std::invalid_argument);
  EXPECT_THROW(dryden_low_altitude(10, 7.7, -5), std::invalid_argument);
  EXPECT_THROW(dryden_low_altitude(10, 7.7, nan), std::invalid_argument);
  EXPECT_THROW(dryden_low_altitude(10, 7.7, inf), std::invalid_argument);
  EXPECT_NO_THROW(dryden_low_altitude(0, 0, 1e-3));  // the smallest valid inputs
}

TEST(Turbulence, GustSeriesRejectsBadInputs) {
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  const DrydenParams ok = fine_params();
  auto make = [](const DrydenParams& p, double dt, double dur) { GustSeries g(p, dt, dur, 1); };
  EXPECT_NO_THROW(make(ok, 0.1, 1.0));
  EXPECT_THROW(make(ok, 0.0, 1.0), std::invalid_argument);
  EXPECT_THROW(make(ok, -0.1, 1.0), std::invalid_argument);
  EXPECT_THROW(make(ok, nan, 1.0), std::invalid_argument);
  EXPECT_THROW(make(ok, inf, 1.0), std::invalid_argument);
  EXPECT_THROW(make(ok, 0.1, -1.0), std::invalid_argument);
  EXPECT_THROW(make(ok, 0.1, nan), std::invalid_argument);
  EXPECT_THROW(make(ok, 0.1, inf), std::invalid_argument);
  auto with = [&](auto edit) {
    DrydenParams p = ok;
    edit(p);
    return p;
  };
  EXPECT_THROW(make(with([](DrydenParams& p) { p.L_u = 0; }), 0.1, 1), std::invalid_argument);
  EXPECT_THROW(make(with([](DrydenParams& p) { p.L_v = 0; }), 0.1, 1), std::invalid_argument);
  EXPECT_THROW(make(with([](DrydenParams& p) { p.L_w = -1; }), 0.1, 1), std::invalid_argument);
  EXPECT_THROW(make(with([&](DrydenParams& p) { p.L_w = inf; }), 0.1, 1), std::invalid_argument);
  EXPECT_THROW(make(with([&](DrydenParams& p) { p.L_u = nan; }), 0.1, 1), std::invalid_argument);
  EXPECT_THROW(make(with([&](DrydenParams& p) { p.sigma_u = nan; }), 0.1, 1), std::invalid_argument);
  EXPECT_THROW(make(with([&](DrydenParams& p) { p.sigma_w = inf; }), 0.1, 1), std::invalid_argument);
  EXPECT_THROW(make(with([](DrydenParams& p) { p.sigma_v = -1; }), 0.1, 1), std::invalid_argument);
  EXPECT_THROW(make(with([](DrydenParams& p) { p.airspeed = 0; }), 0.1, 1), std::invalid_argument);
  EXPECT_THROW(make(with([](DrydenParams& p) { p.airspeed = -3; }), 0.1, 1), std::invalid_argument);
  EXPECT_THROW(make(with([&](DrydenParams& p) { p.airspeed = nan; }), 0.1, 1), std::invalid_argument);
  // More than 10'000'000 samples: refused before the 240 MB are allocated.
  g_largest_allocation = 0;
  EXPECT_THROW(make(ok, 1e-3, 10'000.0), std::invalid_argument);  // 10'000'001 samples
  EXPECT_THROW(make(ok, 1e-300, 1.0), std::invalid_argument);
  EXPECT_LT(g_largest_allocation.load(), std::size_t{1} << 20);
}

}  // namespace
