// tests/gain_opt_poles_test.cpp — the pole parameterization of gain_opt (gain_opt/poles.hpp):
// every point of the unit box gives Hurwitz, conjugate-closed chains that qsf::chain_gains
// accepts; bounds map to the box corners; projection inverts the map.
#include "gain_opt/poles.hpp"
#include "qsf/gains.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>

namespace {

using gain_opt::ChainMode;
using gain_opt::ChainSpec;
using gain_opt::PoleParameterization;

ChainSpec spec(ChainMode m, double lo, double hi) {
  ChainSpec c;
  c.mode = m;
  c.lambda_min = lo;
  c.lambda_max = hi;
  return c;
}

TEST(GainOptPoles, DimensionsFollowModesAndOrders) {
  const PoleParameterization p({6, 6, 2, 2}, {spec(ChainMode::repeated, 0.2, 4), spec(ChainMode::spread, 0.2, 4),
                                              spec(ChainMode::complex, 0.2, 6), spec(ChainMode::repeated, 0.2, 6)});
  EXPECT_EQ(p.dimension(), 1 + 2 + 2 + 1);
  EXPECT_EQ(p.params()[0].name, "chain0.lambda");
  EXPECT_EQ(p.params()[2].name, "chain1.ratio");
  EXPECT_EQ(p.params()[3].name, "chain2.omega");
  EXPECT_EQ(p.params()[4].name, "chain2.zeta");
  // Order-1 chains have a single parameter in every mode.
  const PoleParameterization q({1, 3}, {spec(ChainMode::complex, 1e-4, 0.02), spec(ChainMode::spread, 1e-3, 0.2)});
  EXPECT_EQ(q.dimension(), 1 + 2);
}

TEST(GainOptPoles, EveryPointIsHurwitzAndConjugateClosed) {
  const PoleParameterization p({6, 3, 2, 1}, {spec(ChainMode::complex, 0.2, 4), spec(ChainMode::complex, 0.1, 3),
                                              spec(ChainMode::spread, 0.2, 6), spec(ChainMode::repeated, 0.01, 1)});
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<double> u(p.dimension());
    for (auto& v : u) v = trial < 2 ? trial : U(rng);  // the corners 0 and 1, then random points
    const auto poles = p.poles(u);
    ASSERT_EQ(poles.size(), 4u);
    std::vector<Eigen::VectorXd> gains;
    for (std::size_t i = 0; i < poles.size(); ++i) {
      ASSERT_EQ(static_cast<int>(poles[i].size()), p.orders()[i]);
      for (const auto& z : poles[i]) EXPECT_LT(z.real(), 0.0);
      ASSERT_NO_THROW(gains.push_back(qsf::chain_gains(poles[i])));  // throws unless conjugate-closed
    }
    EXPECT_TRUE(qsf::is_hurwitz(qsf::closed_loop_matrix(gains)));
  }
}

TEST(GainOptPoles, BoxCornersAreTheBoundsAndLogScaleIsGeometric) {
  const PoleParameterization p({2}, {spec(ChainMode::complex, 0.5, 8)});
  auto v0 = p.values({0.0, 0.0}), v1 = p.values({1.0, 1.0}), vm = p.values({0.5, 0.5});
  EXPECT_DOUBLE_EQ(v0[0], 0.5);
  EXPECT_NEAR(v1[0], 8.0, 1e-12);
  EXPECT_NEAR(vm[0], 2.0, 1e-12);  // sqrt(0.5 · 8)
  EXPECT_DOUBLE_EQ(v0[1], 0.3);    // default zeta_min
  EXPECT_DOUBLE_EQ(v1[1], 1.0);
  EXPECT_NEAR(vm[1], 0.65, 1e-12);  // ζ is linear
  // ζ = 1: the pair becomes a double real pole at −ω.
  const auto P = p.poles({1.0, 1.0});
  EXPECT_NEAR(P[0][0].real(), -8.0, 1e-12);
  EXPECT_NEAR(P[0][0].imag(), 0.0, 1e-12);
  // Natural frequency and damping of the pair.
  const auto Q = p.poles({0.5, 0.5});
  EXPECT_NEAR(std::abs(Q[0][0]), 2.0, 1e-12);
  EXPECT_NEAR(-Q[0][0].real() / std::abs(Q[0][0]), 0.65, 1e-12);
  EXPECT_EQ(Q[0][1], std::conj(Q[0][0]));
}

TEST(GainOptPoles, SpreadGoesFromSlowestToFastest) {
  ChainSpec c = spec(ChainMode::spread, 0.1, 10);
  c.ratio_max = 9;
  const PoleParameterization p({3}, {c});
  const auto P = p.poles({0.5, 1.0});  // λ = 1, ρ = 9
  EXPECT_NEAR(P[0][0].real(), -1.0, 1e-12);
  EXPECT_NEAR(P[0][1].real(), -3.0, 1e-12);
  EXPECT_NEAR(P[0][2].real(), -9.0, 1e-12);
}

TEST(GainOptPoles, ProjectionInvertsTheMap) {
  const PoleParameterization p({6, 3, 2}, {spec(ChainMode::repeated, 0.2, 4), spec(ChainMode::spread, 0.01, 1),
                                           spec(ChainMode::complex, 0.2, 6)});
  const std::vector<double> u = {0.3, 0.7, 0.2, 0.6, 0.45};
  const auto back = p.project(p.poles(u));
  ASSERT_EQ(back.size(), u.size());
  for (std::size_t j = 0; j < u.size(); ++j) EXPECT_NEAR(back[j], u[j], 1e-9) << p.params()[j].name;
  // Out-of-box poles are clipped into the box.
  const auto clipped = p.project({{{-100, 0}, {-100, 0}, {-100, 0}, {-100, 0}, {-100, 0}, {-100, 0}},
                                  {{-1e-4, 0}, {-1e-4, 0}, {-1e-4, 0}},
                                  {{-1, 0}, {-1, 0}}});
  EXPECT_DOUBLE_EQ(clipped[0], 1.0);
  EXPECT_DOUBLE_EQ(clipped[1], 0.0);
  EXPECT_DOUBLE_EQ(clipped[4], 1.0);  // double real pole: ζ = 1
}

TEST(GainOptPoles, FixedChainsKeepTheirPoles) {
  ChainSpec f;
  f.mode = ChainMode::fixed;
  const PoleParameterization p({1, 2}, {spec(ChainMode::repeated, 0.1, 1), f}, {{}, {{-2, 1}, {-2, -1}}});
  EXPECT_EQ(p.dimension(), 1);
  const auto P = p.poles({0.0});
  EXPECT_EQ(P[1][0], std::complex<double>(-2, 1));
  EXPECT_EQ(P[1][1], std::complex<double>(-2, -1));
}

TEST(GainOptPoles, BadSpecsAreRejectedWithTheChainNamed) {
  try {
    PoleParameterization({2, 2}, {spec(ChainMode::repeated, 0.1, 1), spec(ChainMode::repeated, -1, 1)});
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("chain1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(PoleParameterization({2}, {spec(ChainMode::repeated, 2, 1)}), std::invalid_argument);
  EXPECT_THROW(PoleParameterization({2, 2}, {spec(ChainMode::repeated, 0.1, 1)}), std::invalid_argument);
  ChainSpec z = spec(ChainMode::complex, 0.1, 1);
  z.zeta_min = 0.0;
  EXPECT_THROW(PoleParameterization({2}, {z}), std::invalid_argument);
  ChainSpec f;
  f.mode = ChainMode::fixed;
  EXPECT_THROW(PoleParameterization({2}, {f}), std::invalid_argument);  // no poles given
  EXPECT_THROW(gain_opt::chain_mode_from_string("butterworth"), std::invalid_argument);
}

}  // namespace
