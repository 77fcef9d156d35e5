// tests/reference_signal_test.cpp — ReferenceSignal::derivatives (closed forms) against a second
// formulation, the Taylor jet of the same signal (eval on qsf::Jet), for sinusoids, polynomials
// and their sums, up to order 12 (the SLS QSF's 2N); and against hand-derived values.
#include "verify/config/scenario.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace {

using verify::ReferenceSignal;

template <int D>
void expect_matches_jet(const ReferenceSignal& r, double t) {
  double d[D + 1];
  r.derivatives<D>(t, d);
  const auto jet = r.eval(qsf::Jet<double, D>::variable(t));
  for (int k = 0; k <= D; ++k) {
    const double want = jet.derivative(k);
    EXPECT_NEAR(d[k], want, 1e-12 * std::max(1.0, std::abs(want))) << "order " << k << " at t = " << t;
  }
}

TEST(ReferenceSignal, DerivativesMatchTheJet) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-2, 2);
  for (int trial = 0; trial < 50; ++trial) {
    ReferenceSignal r;
    for (int s = 0; s < trial % 3; ++s) r.sinusoids.push_back({u(rng), 1.5 * u(rng), u(rng)});
    for (int c = 0; c < trial % 5; ++c) r.polynomial.push_back(u(rng));
    const double t = 5 * u(rng);
    expect_matches_jet<12>(r, t);
    expect_matches_jet<1>(r, t);
    expect_matches_jet<0>(r, t);
  }
}

TEST(ReferenceSignal, HandDerivedValues) {
  ReferenceSignal r;
  r.sinusoids.push_back({2.0, 3.0, 0.5});        // 2 sin(3t + 0.5)
  r.polynomial = {1.0, -1.0, 0.25, 0.5};         // 1 − t + t²/4 + t³/2
  const double t = 0.7, th = 3 * t + 0.5;
  double d[6];
  r.derivatives<5>(t, d);
  EXPECT_DOUBLE_EQ(d[0], 2 * std::sin(th) + 1 - t + 0.25 * t * t + 0.5 * t * t * t);
  EXPECT_DOUBLE_EQ(d[1], 6 * std::cos(th) - 1 + 0.5 * t + 1.5 * t * t);
  EXPECT_DOUBLE_EQ(d[2], -18 * std::sin(th) + 0.5 + 3 * t);
  EXPECT_DOUBLE_EQ(d[3], -54 * std::cos(th) + 3);
  EXPECT_DOUBLE_EQ(d[4], 162 * std::sin(th));
  EXPECT_DOUBLE_EQ(d[5], 486 * std::cos(th));
}

}  // namespace
