// tests/car_model_test.cpp — the kinematic car (models/car.hpp) against the closed form of (5.7).
#include "models/car.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <string>

namespace {

using models::KinematicCar;
using Vec4 = models::Vec<double, 4>;
using Vec2 = models::Vec<double, 2>;

// (5.7): ẏ1 = v cos θ, ẏ2 = v sin θ, θ̇ = v tan φ / l, φ̇ = γ_φ, written out by hand.
Vec4 closed_form(double l, const Vec4& x, const Vec2& u) {
  const double v = u(0), gphi = u(1), th = x(2), phi = x(3);
  return Vec4(v * std::cos(th), v * std::sin(th), v * std::tan(phi) / l, gphi);
}

TEST(CarModel, RhsMatchesClosedForm) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> pos(-10, 10), ang(-3.1, 3.1), steer(-1.4, 1.4), in(-3, 3), wb(0.2, 4);
  double worst = 0;
  for (int k = 0; k < 1000; ++k) {
    const KinematicCar car(wb(rng));
    const Vec4 x(pos(rng), pos(rng), ang(rng), steer(rng));
    const Vec2 u(in(rng), in(rng));
    const Vec4 got = models::rhs(car, x, u);
    const Vec4 want = closed_form(car.l, x, u);
    worst = std::max(worst, (got - want).cwiseAbs().maxCoeff() / (1.0 + want.cwiseAbs().maxCoeff()));
    EXPECT_TRUE(car.f(x).isZero(0.0));  // driftless
    EXPECT_EQ(car.h(x), Vec2(x(0), x(1)));
    EXPECT_FALSE(car.chart_violation(x).has_value());
  }
  RecordProperty("worst_relative_residual", std::to_string(worst));
  EXPECT_LT(worst, 1e-15);
}

TEST(CarModel, ChartViolationAtRightAngleSteering) {
  const KinematicCar car;
  EXPECT_TRUE(car.chart_violation(Vec4(0, 0, 0, std::numbers::pi / 2)).has_value());
}

TEST(CarModel, NonPositiveWheelbaseThrowsNamingL) {
  for (double bad : {0.0, -1.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    try {
      const KinematicCar c(bad);
      (void)c;
      FAIL() << "l = " << bad << " accepted";
    } catch (const models::ParamError& e) {
      EXPECT_NE(std::string(e.what()).find("parameter l "), std::string::npos) << e.what();
    }
    EXPECT_THROW((void)KinematicCar{}.with_param("l", bad), models::ParamError);
  }
}

TEST(CarModel, WithParam) {
  const KinematicCar car;
  EXPECT_EQ(car.l, 1.0);  // Appendix B uses l = 1
  const KinematicCar c2 = car.with_param("l", 2.5);
  EXPECT_EQ(c2.l, 2.5);
  ASSERT_EQ(c2.params().size(), 1u);
  EXPECT_EQ(c2.params()[0].first, "l");
  EXPECT_EQ(c2.params()[0].second, 2.5);
  try {
    (void)car.with_param("wheelbase", 2.0);
    FAIL() << "unknown parameter accepted";
  } catch (const models::ParamError& e) {
    EXPECT_NE(std::string(e.what()).find("wheelbase"), std::string::npos) << e.what();
  }
}

}  // namespace
