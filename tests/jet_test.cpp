// tests/jet_test.cpp — qsf::Jet against independent truths.
//
// Every reference below is computed independently of the jet recurrences: closed-form
// Taylor coefficients (sin/cos/exp/log/binomial), tabulated series (tan, exp∘sin, sin∘exp,
// checked with a CAS), hand-derived mixed partial derivatives for nested jets, and plain
// double Eigen solves for the matrix tests. Identities (sin²+cos²=1, exp∘log = id, the ODE
// each function satisfies, …) are evaluated on a non-linear jet argument to all orders.
#include "qsf/jet.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <thread>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>

namespace {

template <int N>
using J = qsf::Jet<double, N>;
using J8 = J<8>;
constexpr int kN = 8;
constexpr double kPi = std::numbers::pi;
constexpr double kTol = 1e-13;

// ---- tolerance helpers ---------------------------------------------------------------

/// |actual − expected| ≤ rtol · max(|expected|, floor). Prints both values and the difference.
::testing::AssertionResult RelNear(double actual, double expected, double rtol = kTol,
                                   double floor = 1.0) {
  const double diff = std::abs(actual - expected);
  const double scale = std::max(std::abs(expected), floor);
  if (std::isfinite(actual) && diff <= rtol * scale) return ::testing::AssertionSuccess();
  std::ostringstream os;
  os.precision(17);
  os << "actual " << actual << " vs expected " << expected << ": |diff| = " << diff
     << ", relative " << diff / scale << " > rtol " << rtol;
  return ::testing::AssertionFailure() << os.str();
}

/// Coefficient-wise comparison of x[0..upto] with ref[0..upto]; reports every bad index.
template <int N>
::testing::AssertionResult JetNear(const J<N>& x, const std::array<double, N + 1>& ref,
                                   double rtol = kTol, int upto = N, double floor = 1.0) {
  std::ostringstream os;
  os.precision(17);
  bool ok = true;
  for (int k = 0; k <= upto; ++k) {
    auto r = RelNear(x[k], ref[k], rtol, floor);
    if (!r) {
      ok = false;
      os << "\n  coefficient " << k << ": " << r.message();
    }
  }
  if (ok) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "jet " << x << os.str();
}
template <int N>
::testing::AssertionResult JetNear(const J<N>& x, const J<N>& y, double rtol = kTol,
                                   int upto = N) {
  return JetNear<N>(x, y.a, rtol, upto);
}

double Factorial(int k) {
  double f = 1.0;
  for (int i = 2; i <= k; ++i) f *= i;
  return f;
}

/// A non-linear jet argument with every coefficient non-zero.
J8 NonlinearX() {
  J8 x;
  x.a = {0.3, 0.7, -0.2, 0.1, 0.05, -0.03, 0.02, -0.01, 0.004};
  return x;
}
J8 NonlinearY() {
  J8 y;
  y.a = {1.5, -0.4, 0.3, 0.25, -0.1, 0.07, -0.05, 0.03, -0.02};
  return y;
}
J8 T8() { return J8::variable(0.0); }

/// Derivative series compared on orders 0..N−1 (the top one is not known).
template <int N>
::testing::AssertionResult DerivNear(const J<N>& lhs, const J<N>& rhs, double rtol = kTol) {
  return JetNear<N>(lhs, rhs.a, rtol, N - 1);
}

// ---- construction and accessors ----------------------------------------------------

TEST(Jet, ConstructionAndAccessors) {
  const J8 c(2.5);
  EXPECT_EQ(c[0], 2.5);
  for (int k = 1; k <= kN; ++k) EXPECT_EQ(c[k], 0.0) << k;
  const J8 ci(3);  // from int
  EXPECT_EQ(ci[0], 3.0);
  const J8 v = J8::variable(-1.25);
  EXPECT_EQ(v.value(), -1.25);
  EXPECT_EQ(v[1], 1.0);
  for (int k = 2; k <= kN; ++k) EXPECT_EQ(v[k], 0.0) << k;
  const J8 z;
  for (int k = 0; k <= kN; ++k) EXPECT_EQ(z[k], 0.0) << k;

  // derivative(k) = k!·a[k]:  e^t has every derivative 1.
  const J8 e = exp(T8());
  for (int k = 0; k <= kN; ++k) EXPECT_TRUE(RelNear(e.derivative(k), 1.0)) << k;
  // x = 0.3 + 0.7t − 0.2t² + 0.1t³ …: x''' = 6·0.1
  EXPECT_TRUE(RelNear(NonlinearX().derivative(3), 0.6));
  EXPECT_TRUE(RelNear(NonlinearX().derivative(8), 0.004 * 40320.0));
}

TEST(Jet, DerivativeAndIntegralSeries) {
  const J8 x = NonlinearX();
  const J8 d = qsf::derivative_series(x);
  for (int k = 0; k < kN; ++k) EXPECT_TRUE(RelNear(d[k], (k + 1) * x[k + 1])) << k;
  EXPECT_EQ(d[kN], 0.0);
  const J8 i = qsf::integral_series(d, x[0]);
  EXPECT_TRUE(JetNear(i, x));
}

// ---- arithmetic -----------------------------------------------------------------------

TEST(Jet, PolynomialProductAndSum) {
  const J8 t = T8();
  // (1 + 2t)(3 − t + t²) = 3 + 5t − t² + 2t³
  const J8 p = (J8(1.0) + J8(2.0) * t) * (J8(3.0) - t + t * t);
  EXPECT_TRUE(JetNear<kN>(p, {3, 5, -1, 2, 0, 0, 0, 0, 0}));
  // (1 + t)^8 via products = binomial(8, k)
  J8 q(1.0);
  for (int i = 0; i < 8; ++i) q = q * (J8(1.0) + t);
  EXPECT_TRUE(JetNear<kN>(q, {1, 8, 28, 56, 70, 56, 28, 8, 1}));
  const J8 s = NonlinearX() + NonlinearY();
  const J8 m = NonlinearX() - NonlinearY();
  for (int k = 0; k <= kN; ++k) {
    EXPECT_DOUBLE_EQ(s[k], NonlinearX()[k] + NonlinearY()[k]);
    EXPECT_DOUBLE_EQ(m[k], NonlinearX()[k] - NonlinearY()[k]);
  }
  const J8 n = -NonlinearX();
  const J8 pl = +NonlinearX();
  for (int k = 0; k <= kN; ++k) {
    EXPECT_EQ(n[k], -NonlinearX()[k]);
    EXPECT_EQ(pl[k], NonlinearX()[k]);
  }
}

TEST(Jet, GeometricSeriesDivision) {
  const J8 t = T8();
  // 1/(1 − t) = Σ t^k
  EXPECT_TRUE(JetNear<kN>(J8(1.0) / (J8(1.0) - t), {1, 1, 1, 1, 1, 1, 1, 1, 1}));
  // 1/(2 + t) = Σ (−1)^k t^k / 2^{k+1}
  std::array<double, kN + 1> ref{};
  for (int k = 0; k <= kN; ++k) ref[k] = ((k % 2) ? -1.0 : 1.0) / std::pow(2.0, k + 1);
  EXPECT_TRUE(JetNear(1.0 / (2.0 + t), ref));
  // (1 + t)/(1 − t) = 1 + 2t + 2t² + …
  EXPECT_TRUE(JetNear<kN>((1.0 + t) / (1.0 - t), {1, 2, 2, 2, 2, 2, 2, 2, 2}));
}

TEST(Jet, DivisionIdentityOnNonlinearJets) {
  const J8 x = NonlinearX(), y = NonlinearY();
  EXPECT_TRUE(JetNear((x / y) * y, x));
  EXPECT_TRUE(JetNear((x * y) / y, x));
  EXPECT_TRUE(JetNear(y / y, J8(1.0)));
  J8 c = x;
  c /= y;
  c *= y;
  EXPECT_TRUE(JetNear(c, x));
}

TEST(Jet, MixedScalarArithmetic) {
  const J8 x = NonlinearX();
  const J8 a = 2.0 * x, b = x * 2, c = x / 3, d = 1.0 - x, e = x + 1, f = 1 + x, g = x - 0.5,
           h = 3 - x, i = 6.0 / (J8(2.0) + 0.0 * x), j = 2 * x;
  for (int k = 0; k <= kN; ++k) {
    EXPECT_TRUE(RelNear(a[k], 2.0 * x[k])) << k;
    EXPECT_TRUE(RelNear(b[k], 2.0 * x[k])) << k;
    EXPECT_TRUE(RelNear(j[k], 2.0 * x[k])) << k;
    EXPECT_TRUE(RelNear(c[k], x[k] / 3.0)) << k;
    EXPECT_TRUE(RelNear(d[k], (k == 0 ? 1.0 : 0.0) - x[k])) << k;
    EXPECT_TRUE(RelNear(e[k], x[k] + (k == 0 ? 1.0 : 0.0))) << k;
    EXPECT_TRUE(RelNear(f[k], x[k] + (k == 0 ? 1.0 : 0.0))) << k;
    EXPECT_TRUE(RelNear(g[k], x[k] - (k == 0 ? 0.5 : 0.0))) << k;
    EXPECT_TRUE(RelNear(h[k], (k == 0 ? 3.0 : 0.0) - x[k])) << k;
    EXPECT_TRUE(RelNear(i[k], k == 0 ? 3.0 : 0.0)) << k;
  }
  // 1.5 / (1 − t) = 1.5 Σ t^k  (scalar / jet)
  EXPECT_TRUE(JetNear<kN>(1.5 / (1.0 - T8()), {1.5, 1.5, 1.5, 1.5, 1.5, 1.5, 1.5, 1.5, 1.5}));
  // compound operators with scalars
  J8 m = x;
  m += 1.0;
  m -= 0.25;
  m *= 4.0;
  m /= 2.0;
  for (int k = 0; k <= kN; ++k)
    EXPECT_TRUE(RelNear(m[k], 2.0 * (x[k] + (k == 0 ? 0.75 : 0.0)))) << k;
  J8 n = x;
  n += NonlinearY();
  n -= 2.0 * NonlinearY();
  EXPECT_TRUE(JetNear(n, x - NonlinearY()));
}

// ---- sin, cos, tan --------------------------------------------------------------------

TEST(Jet, SinCosSeriesAllOrders) {
  const double a0 = 0.7;
  const J8 x = J8::variable(a0);
  std::array<double, kN + 1> rs{}, rc{};
  for (int k = 0; k <= kN; ++k) {
    // sin^(k)(a) = sin(a + kπ/2), cos^(k)(a) = cos(a + kπ/2)
    const double sk[4] = {std::sin(a0), std::cos(a0), -std::sin(a0), -std::cos(a0)};
    const double ck[4] = {std::cos(a0), -std::sin(a0), -std::cos(a0), std::sin(a0)};
    rs[k] = sk[k % 4] / Factorial(k);
    rc[k] = ck[k % 4] / Factorial(k);
  }
  EXPECT_TRUE(JetNear(sin(x), rs));
  EXPECT_TRUE(JetNear(cos(x), rc));
  J8 s, c;
  sincos(x, &s, &c);
  EXPECT_TRUE(JetNear(s, rs));
  EXPECT_TRUE(JetNear(c, rc));
  // sin(2t) = Σ (−1)^n (2t)^{2n+1}/(2n+1)!
  const J8 s2 = sin(2.0 * T8());
  for (int k = 0; k <= kN; ++k) {
    const double ref = (k % 2) ? (((k / 2) % 2) ? -1.0 : 1.0) * std::pow(2.0, k) / Factorial(k) : 0.0;
    EXPECT_TRUE(RelNear(s2[k], ref)) << k;
  }
  double ds, dc;
  qsf::sincos(0.4, &ds, &dc);
  EXPECT_EQ(ds, std::sin(0.4));
  EXPECT_EQ(dc, std::cos(0.4));
}

TEST(Jet, SinCosIdentitiesOnNonlinearJet) {
  const J8 x = NonlinearX();
  const J8 s = sin(x), c = cos(x);
  EXPECT_TRUE(JetNear(s * s + c * c, J8(1.0)));
  // sin(2x) = 2 sin x cos x, cos(2x) = cos² − sin²
  EXPECT_TRUE(JetNear(sin(2.0 * x), 2.0 * s * c));
  EXPECT_TRUE(JetNear(cos(2.0 * x), c * c - s * s));
  // ODEs: (sin x)' = cos x · x',  (cos x)' = −sin x · x'
  const J8 dx = qsf::derivative_series(x);
  EXPECT_TRUE(DerivNear(qsf::derivative_series(s), c * dx));
  EXPECT_TRUE(DerivNear(qsf::derivative_series(c), -(s * dx)));
  // addition theorem with a second jet
  const J8 y = NonlinearY();
  EXPECT_TRUE(JetNear(sin(x + y), s * cos(y) + c * sin(y)));
}

TEST(Jet, TanSeriesAndIdentities) {
  // tan t = t + t³/3 + 2t⁵/15 + 17t⁷/315 + 62t⁹/2835 + …
  EXPECT_TRUE(JetNear<kN>(tan(T8()), {0, 1, 0, 1.0 / 3, 0, 2.0 / 15, 0, 17.0 / 315, 0}));
  EXPECT_TRUE(JetNear<9>(tan(J<9>::variable(0.0)),
                         {0, 1, 0, 1.0 / 3, 0, 2.0 / 15, 0, 17.0 / 315, 0, 62.0 / 2835}));
  const J8 x = NonlinearX();
  EXPECT_TRUE(JetNear(tan(x), sin(x) / cos(x)));
  // tan' = (1 + tan²) x'
  const J8 tx = tan(x);
  EXPECT_TRUE(DerivNear(qsf::derivative_series(tx), (1.0 + tx * tx) * qsf::derivative_series(x)));
  // tan(π/4 + t): value 1, slope sec² = 2, second coefficient sec²·tan = 2
  const J8 tq = tan(J8::variable(kPi / 4));
  EXPECT_TRUE(RelNear(tq[0], 1.0));
  EXPECT_TRUE(RelNear(tq[1], 2.0));
  EXPECT_TRUE(RelNear(tq[2], 2.0));
}

// ---- sqrt, exp, log, pow ---------------------------------------------------------------

TEST(Jet, SqrtBinomialSeries) {
  const std::array<double, kN + 1> binom = {1.0,          0.5,           -1.0 / 8,
                                            1.0 / 16,     -5.0 / 128,    7.0 / 256,
                                            -21.0 / 1024, 33.0 / 2048,   -429.0 / 32768};
  EXPECT_TRUE(JetNear(sqrt(J8::variable(1.0)), binom));
  // √(4 + t) = 2 √(1 + t/4)
  std::array<double, kN + 1> ref{};
  for (int k = 0; k <= kN; ++k) ref[k] = 2.0 * binom[k] / std::pow(4.0, k);
  EXPECT_TRUE(JetNear(sqrt(J8::variable(4.0)), ref));
  const J8 y = NonlinearY();
  const J8 r = sqrt(y);
  EXPECT_TRUE(JetNear(r * r, y));
  EXPECT_TRUE(DerivNear(qsf::derivative_series(r), qsf::derivative_series(y) / (2.0 * r)));
  // order 0: sqrt(0) is fine
  EXPECT_EQ(sqrt(J<0>(0.0))[0], 0.0);
}

TEST(Jet, ExpSeriesAllOrders) {
  const double a0 = -0.4;
  std::array<double, kN + 1> ref{};
  for (int k = 0; k <= kN; ++k) ref[k] = std::exp(a0) / Factorial(k);
  EXPECT_TRUE(JetNear(exp(J8::variable(a0)), ref));
  // exp(3t) = 3^k / k!
  for (int k = 0; k <= kN; ++k) ref[k] = std::pow(3.0, k) / Factorial(k);
  EXPECT_TRUE(JetNear(exp(3.0 * T8()), ref));
}

TEST(Jet, LogSeriesAllOrders) {
  std::array<double, kN + 1> ref{};
  ref[0] = 0.0;
  for (int k = 1; k <= kN; ++k) ref[k] = ((k % 2) ? 1.0 : -1.0) / k;
  EXPECT_TRUE(JetNear(log(J8::variable(1.0)), ref));
  // log(a + t) = log a + Σ (−1)^{k+1} / (k a^k) t^k
  const double a0 = 2.5;
  ref[0] = std::log(a0);
  for (int k = 1; k <= kN; ++k) ref[k] = ((k % 2) ? 1.0 : -1.0) / (k * std::pow(a0, k));
  EXPECT_TRUE(JetNear(log(J8::variable(a0)), ref));
}

TEST(Jet, ExpLogIdentitiesOnNonlinearJet) {
  const J8 x = NonlinearX();
  const J8 y = NonlinearY();  // positive value part
  EXPECT_TRUE(JetNear(exp(log(y)), y));
  EXPECT_TRUE(JetNear(log(exp(x)), x));
  EXPECT_TRUE(JetNear(exp(x + y), exp(x) * exp(y)));
  EXPECT_TRUE(JetNear(log(y * y), 2.0 * log(y)));
  // (log y)' = y'/y
  EXPECT_TRUE(DerivNear(qsf::derivative_series(log(y)), qsf::derivative_series(y) / y));
  // √y = exp(log(y)/2)
  EXPECT_TRUE(JetNear(sqrt(y), exp(0.5 * log(y))));
}

TEST(Jet, IntegerPowers) {
  const J8 t = T8();
  EXPECT_TRUE(JetNear<kN>(pow(1.0 + t, 3), {1, 3, 3, 1, 0, 0, 0, 0, 0}));
  // (1 + t)^−2 = Σ (−1)^k (k+1) t^k
  std::array<double, kN + 1> ref{};
  for (int k = 0; k <= kN; ++k) ref[k] = ((k % 2) ? -1.0 : 1.0) * (k + 1);
  EXPECT_TRUE(JetNear(pow(1.0 + t, -2), ref));
  const J8 x = NonlinearX();
  EXPECT_TRUE(JetNear(pow(x, 0), J8(1.0)));
  EXPECT_TRUE(JetNear(pow(x, 1), x));
  EXPECT_TRUE(JetNear(pow(x, 7), x * x * x * x * x * x * x));
  EXPECT_TRUE(JetNear(pow(x, 6), x * x * x * x * x * x));
  // x^−3 = 1/x³ (x[0] = 0.3: the coefficients grow like (0.7/0.3)^k, so compare with 1/x³
  // directly; the product check uses the better-conditioned y, y[0] = 1.5)
  EXPECT_TRUE(JetNear(pow(x, -3), 1.0 / (x * x * x)));
  const J8 y = NonlinearY();
  EXPECT_TRUE(JetNear(pow(y, -3) * pow(y, 3), J8(1.0)));
  EXPECT_TRUE(JetNear(pow(y, -4) * pow(y, 4), J8(1.0)));
  EXPECT_TRUE(JetNear(qsf::square(x), x * x));
}

// ---- atan2 ----------------------------------------------------------------------------

TEST(Jet, Atan2SeriesAtOrigin) {
  // atan2(t, 1) = atan t = t − t³/3 + t⁵/5 − t⁷/7
  EXPECT_TRUE(JetNear<kN>(atan2(T8(), J8(1.0)),
                          {0, 1, 0, -1.0 / 3, 0, 1.0 / 5, 0, -1.0 / 7, 0}));
  // atan2(2t, 2) is the same series (scale invariance)
  EXPECT_TRUE(JetNear<kN>(atan2(2.0 * T8(), J8(2.0)),
                          {0, 1, 0, -1.0 / 3, 0, 1.0 / 5, 0, -1.0 / 7, 0}));
}

TEST(Jet, Atan2QuadrantsValueAndSeries) {
  struct Case {
    double y, x, angle;
  };
  const Case cases[] = {{1, 1, kPi / 4},        {1, -1, 3 * kPi / 4}, {-1, -1, -3 * kPi / 4},
                        {-1, 1, -kPi / 4},      {0, -1, kPi},         {1, 0, kPi / 2},
                        {-2, 0, -kPi / 2},      {0, 3, 0.0}};
  for (const auto& c : cases) {
    const J8 th = atan2(J8(c.y), J8(c.x));
    EXPECT_TRUE(RelNear(th[0], c.angle)) << c.y << "," << c.x;
    for (int k = 1; k <= kN; ++k) EXPECT_EQ(th[k], 0.0);
    // d/dt atan2(y0 + t, x0) = x0 / r²;  d/dt atan2(y0, x0 + t) = −y0 / r²
    const double r2 = c.x * c.x + c.y * c.y;
    EXPECT_TRUE(RelNear(atan2(J8::variable(c.y), J8(c.x))[1], c.x / r2));
    EXPECT_TRUE(RelNear(atan2(J8(c.y), J8::variable(c.x))[1], -c.y / r2));
  }
  // atan2(r sin(θ0 + t), r cos(θ0 + t)) = θ0 + t, with a varying radius, in every quadrant
  const J8 rad = 2.0 + 0.3 * T8() - 0.1 * T8() * T8();
  for (double th0 : {0.4, 2.0, 3.0, -0.5, -2.5, -3.0}) {
    const J8 th = J8::variable(th0);
    std::array<double, kN + 1> ref{};
    ref[0] = th0;
    ref[1] = 1.0;
    EXPECT_TRUE(JetNear(atan2(rad * sin(th), rad * cos(th)), ref)) << th0;
  }
}

TEST(Jet, Atan2IdentityOnNonlinearJet) {
  const J8 x = NonlinearX();
  EXPECT_TRUE(JetNear(atan2(sin(x), cos(x)), x));
  // θ' = (x y' − y x') / (x² + y²) checked via tan: tan(atan2(y, x)) = y/x for x > 0
  const J8 y = NonlinearY();
  EXPECT_TRUE(JetNear(tan(atan2(x, y)), x / y));
}

// ---- abs, comparisons, isfinite, printing --------------------------------------------------

TEST(Jet, AbsByValueSign) {
  const J8 x = NonlinearX();
  const J8 neg = abs(-x);
  const J8 pos = abs(x);
  EXPECT_TRUE(JetNear(neg, x));
  EXPECT_TRUE(JetNear(pos, x));
  const J8 m = abs(J8::variable(-0.5));
  EXPECT_EQ(m[0], 0.5);
  EXPECT_EQ(m[1], -1.0);
}

TEST(Jet, ComparisonsUseValueOnly) {
  const J8 a = J8::variable(1.0);  // 1 + t
  const J8 b(1.0);                 // 1
  const J8 c = J8::variable(2.0);
  EXPECT_TRUE(a == b);
  EXPECT_FALSE(a != b);
  EXPECT_TRUE(a < c);
  EXPECT_TRUE(a <= b);
  EXPECT_TRUE(c > a);
  EXPECT_TRUE(c >= a);
  EXPECT_FALSE(c < a);
  EXPECT_TRUE(a == 1);
  EXPECT_TRUE(a < 1.5);
  EXPECT_TRUE(0.5 < a);
  EXPECT_TRUE(2 > a);
  EXPECT_FALSE(a > 1.0);
  EXPECT_TRUE(a >= 1.0);
  EXPECT_TRUE(a != 2);
}

TEST(Jet, IsFiniteAndStream) {
  EXPECT_TRUE(isfinite(NonlinearX()));
  J8 x = NonlinearX();
  x[5] = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(isfinite(x));
  std::ostringstream os;
  os << J<2>::variable(3.0);
  EXPECT_EQ(os.str(), "[3, 1, 0]");
}

// ---- composition ------------------------------------------------------------------------

TEST(Jet, ExpOfSinComposition) {
  // exp(sin t) = 1 + t + t²/2 − t⁴/8 − t⁵/15 − t⁶/240 + t⁷/90 + 31 t⁸/5760 + …
  EXPECT_TRUE(JetNear<kN>(exp(sin(T8())), {1, 1, 0.5, 0, -1.0 / 8, -1.0 / 15, -1.0 / 240,
                                           1.0 / 90, 31.0 / 5760}));
}

TEST(Jet, SinOfExpComposition) {
  // sin(e^t) = sin1 + cos1 t + (cos1 − sin1)/2 t² − sin1/2 t³ − (sin1/4 + 5 cos1/24) t⁴
  const double s1 = std::sin(1.0), c1 = std::cos(1.0);
  const J<4> y = sin(exp(J<4>::variable(0.0)));
  EXPECT_TRUE(JetNear<4>(y, {s1, c1, (c1 - s1) / 2, -s1 / 2, -s1 / 4 - 5 * c1 / 24}));
  EXPECT_TRUE(RelNear(y.derivative(3), -3.0 * s1));
}

TEST(Jet, ChainRuleOnNonlinearJet) {
  // y = exp(sin x):  y' = cos(x) · exp(sin x) · x'
  const J8 x = NonlinearX();
  const J8 y = exp(sin(x));
  EXPECT_TRUE(DerivNear(qsf::derivative_series(y), cos(x) * y * qsf::derivative_series(x)));
  // y = log(1 + x²): y' = 2 x x' / (1 + x²)
  const J8 z = log(1.0 + x * x);
  EXPECT_TRUE(DerivNear(qsf::derivative_series(z), 2.0 * x * qsf::derivative_series(x) / (1.0 + x * x)));
}

// ---- nested jets -------------------------------------------------------------------------

using Inner = J<2>;
using Nested = qsf::Jet<Inner, 3>;

/// Mixed partials of f(s, t) = sin(s t) + exp(s): entry [k][m] = ∂_s^k ∂_t^m f (hand-derived).
std::array<std::array<double, 3>, 4> MixedPartials(double s, double t) {
  const double u = s * t, su = std::sin(u), cu = std::cos(u), es = std::exp(s);
  std::array<std::array<double, 3>, 4> d{};
  d[0] = {su + es, s * cu, -s * s * su};
  d[1] = {t * cu + es, cu - s * t * su, -2 * s * su - s * s * t * cu};
  d[2] = {-t * t * su + es, -2 * t * su - t * t * s * cu,
          -2 * su - 4 * s * t * cu + s * s * t * t * su};
  d[3] = {-t * t * t * cu + es, -3 * t * t * cu + t * t * t * s * su,
          -6 * t * cu + 6 * s * t * t * su + s * s * t * t * t * cu};
  return d;
}

TEST(JetNested, MixedPartialDerivatives) {
  const double s0 = 0.6, t0 = -0.8;
  const Nested s = Nested::variable(Inner(s0));  // outer variable, order 3
  const Nested t(Inner::variable(t0));           // inner variable, order 2
  const Nested f = sin(s * t) + exp(s);
  const auto d = MixedPartials(s0, t0);
  // spot values from a CAS at (0.6, −0.8)
  EXPECT_TRUE(RelNear(d[0][0], 1.3603396248490260857));
  EXPECT_TRUE(RelNear(d[2][1], -1.0794527312136177533));
  EXPECT_TRUE(RelNear(d[3][2], 3.0301455047263098938));
  for (int k = 0; k <= 3; ++k)
    for (int m = 0; m <= 2; ++m)
      EXPECT_TRUE(RelNear(f[k][m], d[k][m] / (Factorial(k) * Factorial(m))))
          << "d^" << k << "_s d^" << m << "_t";
  // derivative() on both levels
  EXPECT_TRUE(RelNear(f.derivative(3).derivative(2), d[3][2]));
  EXPECT_TRUE(RelNear(f.derivative(2).derivative(1), d[2][1]));
  EXPECT_DOUBLE_EQ(qsf::scalar_value(f), d[0][0]);
}

TEST(JetNested, OtherFunctionsMixedPartials) {
  // exp, division, sqrt·log, atan2 and pow on nested jets vs hand-derived partials
  const double s0 = 1.3, t0 = 2.1;
  const Nested s = Nested::variable(Inner(s0));
  const Nested t(Inner::variable(t0));
  // h = exp(s·t); entry [k][m] = ∂_s^k ∂_t^m h / (k! m!)
  const Nested h = exp(s * t);
  const double e = std::exp(s0 * t0);
  EXPECT_TRUE(RelNear(h[0][0], e));
  EXPECT_TRUE(RelNear(h[1][0], t0 * e));                           // ∂_s
  EXPECT_TRUE(RelNear(h[0][1], s0 * e));                           // ∂_t
  EXPECT_TRUE(RelNear(h[1][1], (1 + s0 * t0) * e));                // ∂_s∂_t
  EXPECT_TRUE(RelNear(h[2][0], t0 * t0 * e / 2));                  // ∂_s²/2
  EXPECT_TRUE(RelNear(h[2][1], (2 * t0 + s0 * t0 * t0) * e / 2));  // ∂_s²∂_t/2
  EXPECT_TRUE(RelNear(h[1][2], (2 * s0 + s0 * s0 * t0) * e / 2));  // ∂_s∂_t²/2
  // q = s / t: ∂_s∂_t = −1/t², ∂_s∂_t² = 2/t³, ∂_s² = 0
  const Nested q = s / t;
  EXPECT_TRUE(RelNear(q[0][0], s0 / t0));
  EXPECT_TRUE(RelNear(q[1][1], -1 / (t0 * t0)));
  EXPECT_TRUE(RelNear(q[1][2], 1 / (t0 * t0 * t0)));
  EXPECT_TRUE(RelNear(q[2][1], 0.0));
  EXPECT_TRUE(RelNear(q[0][2], s0 / (t0 * t0 * t0)));
  // r = sqrt(s·t)·log(t): value and ∂_s = ½ √(t/s) log t
  const Nested r = sqrt(s * t) * log(t);
  EXPECT_TRUE(RelNear(r[0][0], std::sqrt(s0 * t0) * std::log(t0)));
  EXPECT_TRUE(RelNear(r[1][0], 0.5 * std::sqrt(t0 / s0) * std::log(t0)));
  // atan2(t, s): ∂_s = −t/(s²+t²), ∂_t = s/(s²+t²)
  const Nested a = atan2(t, s);
  const double r2 = s0 * s0 + t0 * t0;
  EXPECT_TRUE(RelNear(a[0][0], std::atan2(t0, s0)));
  EXPECT_TRUE(RelNear(a[1][0], -t0 / r2));
  EXPECT_TRUE(RelNear(a[0][1], s0 / r2));
  EXPECT_TRUE(RelNear(a[1][1], (t0 * t0 - s0 * s0) / (r2 * r2)));
  // pow(s, -2) · t: ∂_s = −2 t / s³
  const Nested p = pow(s, -2) * t;
  EXPECT_TRUE(RelNear(p[1][0], -2 * t0 / (s0 * s0 * s0)));
  EXPECT_TRUE(RelNear(p[1][1], -2 / (s0 * s0 * s0)));
}

TEST(JetNested, MixedScalarArithmetic) {
  const Nested s = Nested::variable(Inner(0.6));
  const Nested t(Inner::variable(-0.8));
  const Nested x = s * t + s;  // x[0] = (s0 t) , x[1] = t + 1
  const Nested a = x + 1, b = 1.0 - x, c = 2.0 * x, d = x / 3, e = x * 2, f = 3 - x, g = x - 1.5,
               h = 1 + x;
  for (int k = 0; k <= 3; ++k)
    for (int m = 0; m <= 2; ++m) {
      const double one = (k == 0 && m == 0) ? 1.0 : 0.0;
      const double xv = x[k][m];
      EXPECT_TRUE(RelNear(a[k][m], xv + one)) << k << m;
      EXPECT_TRUE(RelNear(h[k][m], xv + one)) << k << m;
      EXPECT_TRUE(RelNear(b[k][m], one - xv)) << k << m;
      EXPECT_TRUE(RelNear(c[k][m], 2 * xv)) << k << m;
      EXPECT_TRUE(RelNear(e[k][m], 2 * xv)) << k << m;
      EXPECT_TRUE(RelNear(d[k][m], xv / 3)) << k << m;
      EXPECT_TRUE(RelNear(f[k][m], 3 * one - xv)) << k << m;
      EXPECT_TRUE(RelNear(g[k][m], xv - 1.5 * one)) << k << m;
    }
  // x = s t + s at (0.6, −0.8): x = −0.48 + 0.6 = 0.12, ∂_s = t + 1 = 0.2, ∂_t = s = 0.6, ∂_s∂_t = 1
  EXPECT_TRUE(RelNear(x[0][0], 0.12));
  EXPECT_TRUE(RelNear(x[1][0], 0.2));
  EXPECT_TRUE(RelNear(x[0][1], 0.6));
  EXPECT_TRUE(RelNear(x[1][1], 1.0));
  EXPECT_TRUE(RelNear(x[2][0], 0.0));
  // inner-jet scalar with outer jet
  const Nested y = Inner::variable(2.0) * s;
  EXPECT_TRUE(RelNear(y[1][1], 1.0));
  EXPECT_TRUE(RelNear(y[1][0], 2.0));
  EXPECT_TRUE(RelNear(y[0][0], 1.2));
}

// ---- domain errors ------------------------------------------------------------------------

TEST(Jet, DomainErrorsThrowNeverNaN) {
  const J8 t = T8();
  EXPECT_THROW(J8(1.0) / t, std::domain_error);
  EXPECT_THROW(1.0 / t, std::domain_error);
  EXPECT_THROW(NonlinearX() / (t * t), std::domain_error);
  EXPECT_THROW(NonlinearX() / 0.0, std::domain_error);
  EXPECT_THROW(log(t), std::domain_error);
  EXPECT_THROW(log(J8(0.0)), std::domain_error);
  EXPECT_THROW(log(J8(-1.0) + t), std::domain_error);
  EXPECT_THROW(sqrt(J8(-1.0)), std::domain_error);
  EXPECT_THROW(sqrt(J8(-1.0) + t), std::domain_error);
  EXPECT_THROW(sqrt(t), std::domain_error);
  EXPECT_THROW(sqrt(J8(0.0)), std::domain_error);
  EXPECT_THROW(pow(t, -1), std::domain_error);
  EXPECT_THROW(atan2(J8(0.0), J8(0.0)), std::domain_error);
  EXPECT_THROW(atan2(t, t), std::domain_error);
  J8 c(1.0);
  EXPECT_THROW(c /= t, std::domain_error);
  EXPECT_THROW(c /= 0.0, std::domain_error);
  // the same computations away from the singularity are finite
  EXPECT_TRUE(isfinite(J8(1.0) / (t + 0.5)));
  EXPECT_TRUE(isfinite(log(t + 1e-3)));
  EXPECT_TRUE(isfinite(sqrt(t + 1e-3)));
}

TEST(JetNested, DomainErrorsThrow) {
  const Nested s = Nested::variable(Inner(0.0));
  const Nested t(Inner::variable(0.0));
  EXPECT_THROW(Nested(1.0) / s, std::domain_error);  // outer constant zero
  EXPECT_THROW(Nested(1.0) / t, std::domain_error);  // inner constant zero
  EXPECT_THROW(1.0 / (s + t), std::domain_error);
  EXPECT_THROW(log(t), std::domain_error);
  EXPECT_THROW(sqrt(s), std::domain_error);
  EXPECT_THROW(sqrt(t - 1.0), std::domain_error);
  EXPECT_THROW(s / 0.0, std::domain_error);
  EXPECT_NO_THROW(Nested(1.0) / (t + 1));
}

// ---- Eigen interoperability ----------------------------------------------------------------

using J4 = J<4>;
using Mat3J = Eigen::Matrix<J4, 3, 3>;
using Vec3J = Eigen::Matrix<J4, 3, 1>;

Eigen::Matrix3d A0() {
  Eigen::Matrix3d a;
  a << 0.1, 2.0, -1.0,  //
      3.0, -0.5, 0.7,   //
      -1.2, 0.4, 2.5;
  return a;
}
Eigen::Matrix3d A1() {
  Eigen::Matrix3d a;
  a << 0.3, -0.2, 0.1,  //
      0.05, 0.4, -0.6,  //
      0.2, 0.1, -0.3;
  return a;
}
/// A(t) = A0 + A1 t
Mat3J AJ() {
  Mat3J m;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      J4 e(A0()(i, j));
      e[1] = A1()(i, j);
      m(i, j) = e;
    }
  return m;
}
/// b(t) = b0 + b1 t + b2 t²
Vec3J BJ(Eigen::Vector3d* b0 = nullptr, Eigen::Vector3d* b1 = nullptr,
         Eigen::Vector3d* b2 = nullptr) {
  const Eigen::Vector3d c0(1.0, -2.0, 0.5), c1(0.3, 0.2, -0.4), c2(-0.1, 0.0, 0.25);
  if (b0) *b0 = c0;
  if (b1) *b1 = c1;
  if (b2) *b2 = c2;
  Vec3J b;
  for (int i = 0; i < 3; ++i) {
    J4 e(c0(i));
    e[1] = c1(i);
    e[2] = c2(i);
    b(i) = e;
  }
  return b;
}

TEST(JetEigen, FixedSizeMatrixProduct) {
  const Mat3J a = AJ();
  Mat3J b;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) b(i, j) = sin(J4::variable(0.1 * (i + 1) - 0.2 * j));
  const Mat3J c = a * b;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      J4 ref(0.0);
      for (int k = 0; k < 3; ++k) ref += a(i, k) * b(k, j);
      EXPECT_TRUE(JetNear(c(i, j), ref)) << i << "," << j;
    }
  // against double matrices: (A0 + A1 t)(A1 + A0 t) = A0A1 + (A0² + A1²) t + A1A0 t²
  Mat3J d;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      J4 e(A1()(i, j));
      e[1] = A0()(i, j);
      d(i, j) = e;
    }
  const Mat3J p = a * d;
  const Eigen::Matrix3d p0 = A0() * A1(), p1 = A0() * A0() + A1() * A1(), p2 = A1() * A0();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      EXPECT_TRUE(JetNear<4>(p(i, j), {p0(i, j), p1(i, j), p2(i, j), 0.0, 0.0}))
          << i << "," << j;
  // scalar × matrix and matrix × vector with double scalars
  const Mat3J s = 2.0 * a;
  EXPECT_TRUE(JetNear(s(1, 2), 2.0 * a(1, 2)));
  const Vec3J v = a * BJ();
  J4 v0 = a(0, 0) * BJ()(0) + a(0, 1) * BJ()(1) + a(0, 2) * BJ()(2);
  EXPECT_TRUE(JetNear(v(0), v0));
}

/// Taylor coefficients of x(t) = A(t)^{-1} b(t) by the double recurrence
///   A0 x_k = b_k − A1 x_{k−1}.
std::array<Eigen::Vector3d, 5> SolveSeriesReference() {
  Eigen::Vector3d b[5];
  BJ(&b[0], &b[1], &b[2]);
  b[3].setZero();
  b[4].setZero();
  std::array<Eigen::Vector3d, 5> x;
  const auto lu = A0().partialPivLu();
  x[0] = lu.solve(b[0]);
  for (int k = 1; k < 5; ++k) x[k] = lu.solve(b[k] - A1() * x[k - 1]);
  return x;
}

void CheckSolve(const Vec3J& x, const char* what) {
  const Mat3J a = AJ();
  const Vec3J b = BJ();
  const Vec3J r = a * x;
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(JetNear(r(i), b(i), 1e-12)) << what << " row " << i;
  Eigen::Vector3d b0;
  BJ(&b0);
  const Eigen::Vector3d xd = A0().partialPivLu().solve(b0);
  const auto ref = SolveSeriesReference();
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(RelNear(x(i).value(), xd(i), 1e-13)) << what << " value " << i;
    for (int k = 0; k <= 4; ++k)
      EXPECT_TRUE(RelNear(x(i)[k], ref[k](i), 1e-12)) << what << " x(" << i << ")[" << k << "]";
  }
}

TEST(JetEigen, PartialPivLuSolve) {
  const Vec3J x = AJ().partialPivLu().solve(BJ());
  CheckSolve(x, "partialPivLu");
}

TEST(JetEigen, FullPivLuSolve) {
  const Vec3J x = AJ().fullPivLu().solve(BJ());
  CheckSolve(x, "fullPivLu");
}

TEST(JetEigen, ColPivHouseholderQrSolve) {
  const Vec3J x = AJ().colPivHouseholderQr().solve(BJ());
  CheckSolve(x, "colPivHouseholderQr");
}

}  // namespace

// core::sincos(double) remembers recent arguments per thread (core/jet.hpp): it must return
// std::sin's and std::cos's values bit for bit — for repeats, for arguments that share a memo
// slot, for ±0, ±inf and NaN — and threads must not see each other's entries.
namespace {
bool same_bits(double a, double b) { return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b); }
int sincos_mismatches(int salt) {
  int bad = 0;
  auto check = [&](double x) {
    double s = 0, c = 0;
    core::sincos(x, &s, &c);
    const bool nan = std::isnan(x);
    if (nan ? !(std::isnan(s) && std::isnan(c)) : !(same_bits(s, std::sin(x)) && same_bits(c, std::cos(x)))) ++bad;
  };
  for (int rep = 0; rep < 3; ++rep)
    for (int k = 0; k < 2000; ++k) check(0.001 * (k * 7 % 2000) + 1e-4 * salt - 1.0);  // repeats and collisions
  for (double x : {0.0, -0.0, 1e-300, -1e-300, std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
                   std::numeric_limits<double>::quiet_NaN(), 1e22, -0.0, 0.0})
    check(x);
  return bad;
}
}  // namespace

TEST(Jet, DoubleSincosIsStdBitForBitAcrossThreads) {
  EXPECT_EQ(sincos_mismatches(0), 0);
  int other = -1;
  std::thread t([&] { other = sincos_mismatches(1); });
  const int here = sincos_mismatches(2);
  t.join();
  EXPECT_EQ(other, 0);
  EXPECT_EQ(here, 0);
}
