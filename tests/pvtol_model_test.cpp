// PVTOL with coupling (models/pvtol.hpp) against independent truths: the equations of motion as
// printed (Hauser–Sastry–Meyer 1992), the closed form of the flat output's second derivative
// ÿ = (u1 − ε θ̇²)(−sin θ, cos θ) − g e_z (Martin–Devasia–Paden 1996), and the energy balance
// dE/dt = power. Each closed form is also checked to fail when the model is planted with a sign
// error in the coupling, so that the comparison can see a wrong model.
#include "models/pvtol.hpp"
#include "qsf/flow.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace {

using models::Pvtol;
using X = models::Vec<double, 6>;
using U = models::Vec<double, 2>;

X random_state(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> pos(-5, 5), ang(-3.1, 3.1), vel(-2, 2);
  X x;
  x << pos(rng), pos(rng), ang(rng), vel(rng), vel(rng), vel(rng);
  return x;
}

/// ÿ of the flat output along ẋ = f + G u with u constant (two Taylor steps of the flow).
template <typename Model>
models::Vec<double, 2> output_acceleration(const Model& p, const X& x, const U& u) {
  typename qsf::FlowTypes<Model, 2>::XJ XJ;
  qsf::constant_input_flow<Model, 2>(p, x, u, 2, XJ);
  const auto y = p.h(XJ);
  return {y(0).derivative(2), y(1).derivative(2)};
}

models::Vec<double, 2> centre_acceleration_closed_form(const Pvtol& p, const X& x, const U& u) {
  const double a = u(0) - p.eps * x(5) * x(5);
  return {-a * std::sin(x(2)), a * std::cos(x(2)) - p.g};
}

/// The model with the coupling's sign flipped in ẍ (a planted defect).
struct PlantedPvtol : Pvtol {
  template <typename T>
  models::Mat<T, 6, 2> G(const models::Vec<T, 6>& x) const {
    auto g = Pvtol::G(x);
    g(3, 1) = -g(3, 1);
    return g;
  }
};

TEST(PvtolModel, RhsMatchesPrintedEquations) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> in(-20, 20), e(0, 0.5);
  double worst = 0;
  for (int k = 0; k < 1000; ++k) {
    const Pvtol p = Pvtol{}.with_param("eps", e(rng));
    const X x = random_state(rng);
    const U u(in(rng), in(rng));
    const double s = std::sin(x(2)), c = std::cos(x(2));
    X want;
    want << x(3), x(4), x(5), -u(0) * s + p.eps * u(1) * c, u(0) * c + p.eps * u(1) * s - p.g, u(1);
    worst = std::max(worst, (models::rhs(p, x, u) - want).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 1e-13);
}

TEST(PvtolModel, CentreOfOscillationAccelerationIsCollinearWithThrust) {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> in(-20, 20);
  double worst = 0, planted_min = 1e300;
  const Pvtol p{};
  const PlantedPvtol planted{};
  for (int k = 0; k < 1000; ++k) {
    const X x = random_state(rng);
    const U u(in(rng), in(rng));
    const auto want = centre_acceleration_closed_form(p, x, u);
    worst = std::max(worst, (output_acceleration(p, x, u) - want).cwiseAbs().maxCoeff());
    // The planted coupling error puts 2 ε u2 cos θ into ÿ1: visible unless u2 cos θ ≈ 0.
    const double dev = (output_acceleration(planted, x, u) - want).cwiseAbs().maxCoeff();
    if (std::abs(u(1) * std::cos(x(2))) > 1.0) planted_min = std::min(planted_min, dev);
  }
  RecordProperty("worst_abs_residual", std::to_string(worst));
  EXPECT_LT(worst, 1e-12);
  EXPECT_GT(planted_min, 0.19);  // ≥ 2 ε |u2 cos θ| = 0.2 with ε = 0.1
}

TEST(PvtolModel, EnergyBalance) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> in(-20, 20);
  double worst = 0;
  const Pvtol p{};
  for (int k = 0; k < 500; ++k) {
    const X x = random_state(rng);
    const U u(in(rng), in(rng));
    typename qsf::FlowTypes<Pvtol, 1>::XJ XJ;
    qsf::constant_input_flow<Pvtol, 1>(p, x, u, 1, XJ);
    const double dE = p.energy(XJ).derivative(1);
    const double s = std::sin(x(2)), c = std::cos(x(2));
    const double power = u(0) * (x(4) * c - x(3) * s) + u(1) * (x(5) + p.eps * (x(3) * c + x(4) * s));
    worst = std::max(worst, std::abs(dE - power) / (1 + std::abs(power)));
  }
  EXPECT_LT(worst, 1e-13);
}

TEST(PvtolModel, HoverEquilibriumAndValidation) {
  const Pvtol p{};
  const X x = X::Zero();
  EXPECT_LT(models::rhs(p, x, U(p.g, 0.0)).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_NEAR(p.h(x)(1), p.eps, 0.0);  // the centre of oscillation is ε above the centre of mass
  EXPECT_THROW((void)p.with_param("eps", -0.1), models::ParamError);
  EXPECT_THROW((void)p.with_param("g", 0.0), models::ParamError);
  EXPECT_THROW((void)p.with_param("mass", 1.0), models::ParamError);
  EXPECT_NO_THROW((void)p.with_param("eps", 0.0));
}

}  // namespace
