// tests/gains_test.cpp — chain gains from poles, the closed-loop matrix and the Hurwitz test
// (qsf/gains.hpp) against independent truths: polynomial roots found by an eigen-solver, the
// expanded polynomial written out by hand, and the block structure of (6.15)–(6.16).
#include "qsf/gains.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using cd = std::complex<double>;
using qsf::ChainPoles;

std::string sci(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3e", x);
  return buf;
}

/// Eigenvalues of a real matrix.
std::vector<cd> eigenvalues(const Eigen::MatrixXd& A) {
  Eigen::EigenSolver<Eigen::MatrixXd> es(A, false);
  std::vector<cd> ev;
  for (int i = 0; i < es.eigenvalues().size(); ++i) ev.push_back(es.eigenvalues()(i));
  return ev;
}

/// Largest distance between two multisets of complex numbers, matched greedily nearest-first
/// (fine for well-separated roots).
double multiset_distance(std::vector<cd> a, std::vector<cd> b) {
  EXPECT_EQ(a.size(), b.size());
  double worst = 0;
  for (const cd& x : a) {
    auto it = std::min_element(b.begin(), b.end(), [&](const cd& p, const cd& q) { return std::abs(p - x) < std::abs(q - x); });
    if (it == b.end()) return std::numeric_limits<double>::infinity();
    worst = std::max(worst, std::abs(*it - x));
    b.erase(it);
  }
  return worst;
}

/// Characteristic polynomial convention: s^r − Σ K_k s^k; evaluated at s.
cd chain_polynomial(const Eigen::VectorXd& K, cd s) {
  const int r = static_cast<int>(K.size());
  cd p = std::pow(s, r);
  for (int k = 0; k < r; ++k) p -= K(k) * std::pow(s, k);
  return p;
}

TEST(ChainGains, RealPolesByHand) {
  // (s+1)(s+2)(s+3) = s³ + 6s² + 11s + 6  ⇒  K = [−6, −11, −6]
  const Eigen::VectorXd K = qsf::chain_gains({-1.0, -2.0, -3.0});
  ASSERT_EQ(K.size(), 3);
  EXPECT_NEAR(K(0), -6.0, 1e-14);
  EXPECT_NEAR(K(1), -11.0, 1e-14);
  EXPECT_NEAR(K(2), -6.0, 1e-14);
  // First order: s − K0 = s + 2
  const Eigen::VectorXd K1 = qsf::chain_gains({-2.0});
  ASSERT_EQ(K1.size(), 1);
  EXPECT_DOUBLE_EQ(K1(0), -2.0);
}

TEST(ChainGains, ComplexPairByHand) {
  // (s² + 2s + 5)(s + 3) = s³ + 5s² + 11s + 15  (poles −1 ± 2i, −3)
  const Eigen::VectorXd K = qsf::chain_gains({cd(-1, 2), cd(-1, -2), cd(-3, 0)});
  ASSERT_EQ(K.size(), 3);
  EXPECT_NEAR(K(0), -15.0, 1e-13);
  EXPECT_NEAR(K(1), -11.0, 1e-13);
  EXPECT_NEAR(K(2), -5.0, 1e-13);
}

TEST(ChainGains, RepeatedPolesByHand) {
  // (s + 2)^4 = s⁴ + 8s³ + 24s² + 32s + 16
  const Eigen::VectorXd K = qsf::chain_gains({-2.0, -2.0, -2.0, -2.0});
  ASSERT_EQ(K.size(), 4);
  const double want[4] = {-16, -32, -24, -8};
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(K(k), want[k], 1e-13) << k;
}

TEST(ChainGains, CompanionEigenvaluesArePoles) {
  const std::vector<ChainPoles> cases = {
      {-1.0},
      {-0.5, -4.0},
      {cd(-1, 2), cd(-1, -2)},
      {cd(-1, 2), cd(-3, 0), cd(-1, -2)},
      {-1.0, -1.5, -2.0, -2.5, -3.0, -3.5},
      {cd(-2, 1), cd(-2, -1), cd(-0.7, 3), cd(-0.7, -3), -1.3, -5.0},
      {cd(0.5, 1), cd(0.5, -1), 2.0},  // unstable poles are realized just as well
  };
  double worst = 0;
  for (const auto& poles : cases) {
    const Eigen::VectorXd K = qsf::chain_gains(poles);
    ASSERT_EQ(K.size(), static_cast<long>(poles.size()));
    // The polynomial vanishes at every pole …
    double scale = 1;
    for (const auto& p : poles) scale = std::max(scale, std::pow(std::abs(p), static_cast<double>(poles.size())));
    for (const auto& p : poles) EXPECT_LT(std::abs(chain_polynomial(K, p)), 1e-12 * scale);
    // … and the companion A_cl has exactly these eigenvalues.
    const Eigen::MatrixXd A = qsf::closed_loop_matrix({K});
    const double d = multiset_distance(eigenvalues(A), std::vector<cd>(poles.begin(), poles.end()));
    worst = std::max(worst, d);
    EXPECT_LT(d, 1e-9) << "chain of order " << poles.size();
  }
  RecordProperty("worst_pole_error", sci(worst));
}

TEST(ChainGains, RandomConjugateSets) {
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> re(-4.0, -0.2), im(0.1, 3.0);
  double worst = 0;
  for (int trial = 0; trial < 200; ++trial) {
    // Poles at least 0.25 apart: eigenvalues of a companion matrix are ill-conditioned for
    // clustered roots, which would test the eigen-solver rather than the gains.
    ChainPoles poles;
    auto separated = [&](const cd& z) {
      for (const cd& p : poles)
        if (std::abs(p - z) < 0.25) return false;
      return true;
    };
    const int pairs = trial % 3, reals = 1 + trial % 4;
    for (int p = 0; p < pairs;) {
      const cd z(re(rng), im(rng));
      if (!separated(z) || !separated(std::conj(z))) continue;
      poles.push_back(z);
      poles.push_back(std::conj(z));
      ++p;
    }
    for (int q = 0; q < reals;) {
      const cd z(re(rng), 0.0);
      if (!separated(z)) continue;
      poles.push_back(z);
      ++q;
    }
    const Eigen::VectorXd K = qsf::chain_gains(poles);
    const Eigen::MatrixXd A = qsf::closed_loop_matrix({K});
    const double d = multiset_distance(eigenvalues(A), std::vector<cd>(poles.begin(), poles.end()));
    worst = std::max(worst, d);
    EXPECT_LT(d, 1e-6) << "trial " << trial;  // companions of order ≤ 8: eigenvalues lose digits (measured ≤ 3e-8)
    EXPECT_TRUE(qsf::is_hurwitz(A));
  }
  RecordProperty("worst_pole_error", sci(worst));
}

TEST(ChainGains, RejectsBadPoles) {
  EXPECT_THROW(qsf::chain_gains({}), std::invalid_argument);
  EXPECT_THROW(qsf::chain_gains({cd(-1, 2)}), std::invalid_argument);                 // no conjugate
  EXPECT_THROW(qsf::chain_gains({cd(-1, 2), cd(-1, 2)}), std::invalid_argument);      // same sign twice
  EXPECT_THROW(qsf::chain_gains({cd(-1, 2), cd(-2, -2)}), std::invalid_argument);     // not conjugates
  EXPECT_THROW(qsf::chain_gains({std::numeric_limits<double>::quiet_NaN()}), std::invalid_argument);
  EXPECT_THROW(qsf::chain_gains({-1.0, std::numeric_limits<double>::infinity()}), std::invalid_argument);
}

TEST(IsHurwitz, TrueAndFalseCases) {
  EXPECT_TRUE(qsf::is_hurwitz(qsf::closed_loop_matrix({qsf::chain_gains({-1.0, -2.0})})));
  EXPECT_TRUE(qsf::is_hurwitz(qsf::closed_loop_matrix({qsf::chain_gains({cd(-0.1, 5), cd(-0.1, -5)})})));
  EXPECT_TRUE(qsf::is_hurwitz(
      qsf::closed_loop_matrix({qsf::chain_gains({-1.0, -2.0}), qsf::chain_gains({-3.0}), qsf::chain_gains({-1.0, -1.0, -1.0})})));
  // One unstable pole, a pole at the origin, a pure imaginary pair, one unstable chain among stable ones.
  EXPECT_FALSE(qsf::is_hurwitz(qsf::closed_loop_matrix({qsf::chain_gains({-1.0, 0.5})})));
  EXPECT_FALSE(qsf::is_hurwitz(qsf::closed_loop_matrix({qsf::chain_gains({-1.0, 0.0})})));
  EXPECT_FALSE(qsf::is_hurwitz(qsf::closed_loop_matrix({qsf::chain_gains({cd(0, 1), cd(0, -1)})})));
  EXPECT_FALSE(qsf::is_hurwitz(qsf::closed_loop_matrix({qsf::chain_gains({-1.0, -2.0}), qsf::chain_gains({0.1})})));
  // Direct matrices.
  Eigen::MatrixXd A(2, 2);
  A << -1, 100, 0, -2;  // non-normal but stable
  EXPECT_TRUE(qsf::is_hurwitz(A));
  A << 0, 1, -1, 0;  // rotation: marginal
  EXPECT_FALSE(qsf::is_hurwitz(A));
  EXPECT_TRUE(qsf::is_hurwitz(Eigen::MatrixXd()));  // empty: vacuously
}

TEST(ClosedLoopMatrix, ShapesAndBlockStructure) {
  // The SLS chains [6, 6, 2, 2] and the car chains [1, 3].
  const std::vector<std::vector<int>> layouts = {{6, 6, 2, 2}, {1, 3}, {1}, {4, 4, 2, 2}};
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> U(-5, 5);
  for (const auto& layout : layouts) {
    std::vector<Eigen::VectorXd> gains;
    int nz = 0;
    for (int r : layout) {
      Eigen::VectorXd K(r);
      for (int k = 0; k < r; ++k) K(k) = U(rng);
      gains.push_back(K);
      nz += r;
    }
    const Eigen::MatrixXd A = qsf::closed_loop_matrix(gains);
    ASSERT_EQ(A.rows(), nz);
    ASSERT_EQ(A.cols(), nz);
    // Expected matrix written entry by entry: chain of integrators, last row = gains, no coupling.
    Eigen::MatrixXd want = Eigen::MatrixXd::Zero(nz, nz);
    int off = 0;
    for (const auto& K : gains) {
      const int r = static_cast<int>(K.size());
      for (int i = 0; i < r; ++i)
        for (int j = 0; j < r; ++j) want(off + i, off + j) = (i < r - 1) ? (j == i + 1 ? 1.0 : 0.0) : K(j);
      off += r;
    }
    EXPECT_EQ(A, want);
    // Action on a vector: ż̃ = A z̃ shifts each chain and puts K·z̃ last.
    Eigen::VectorXd z(nz);
    for (int i = 0; i < nz; ++i) z(i) = U(rng);
    const Eigen::VectorXd dz = A * z;
    off = 0;
    for (const auto& K : gains) {
      const int r = static_cast<int>(K.size());
      for (int i = 0; i + 1 < r; ++i) EXPECT_EQ(dz(off + i), z(off + i + 1));
      EXPECT_NEAR(dz(off + r - 1), K.dot(z.segment(off, r)), 1e-14 * (1 + K.cwiseAbs().sum() * z.cwiseAbs().maxCoeff()));
      off += r;
    }
  }
  EXPECT_EQ(qsf::closed_loop_matrix({}).size(), 0);
}

TEST(DesignedDecay, SlowestRateAndMultiplicity) {
  const auto d = qsf::designed_decay({{-2.0, -2.0, -3.0}, {cd(-1.5, 1), cd(-1.5, -1)}, {-4.0}});
  EXPECT_DOUBLE_EQ(d.rate, 1.5);
  EXPECT_EQ(d.max_multiplicity, 2);  // the conjugate pair shares the real part 1.5
  const auto e = qsf::designed_decay({{-1.0, -1.0, -1.0, -2.0}, {-1.0}});
  EXPECT_DOUBLE_EQ(e.rate, 1.0);
  EXPECT_EQ(e.max_multiplicity, 3);
}

}  // namespace
