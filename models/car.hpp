// models/car.hpp — the kinematic car of thesis ch. 5, eq. (5.7).
//
//   x = [y1, y2, θ, φ]  (rear-axle position, heading, steering angle)
//   u = [v, γ_φ]        (speed, steering rate)
//   ẏ1 = v cos θ,  ẏ2 = v sin θ,  θ̇ = v tan φ / l,  φ̇ = γ_φ          (5.7)
//   y = [y1, y2]        flat output
// Parameter: wheelbase l > 0 (default 1, as in the Maple listing of Appendix B).
#pragma once

#include "models/model_base.hpp"
#include "core/jet.hpp"

#include <cmath>
#include <string_view>

namespace models {

struct KinematicCar {
  static constexpr int n = 4;
  static constexpr int m = 2;
  static constexpr const char* name = "car";

  double l = 1.0;  ///< wheelbase [m]

  KinematicCar() = default;
  explicit KinematicCar(double wheelbase) : l(wheelbase) { validate(); }

  static constexpr std::array<ParamSpec, 1> param_specs{{{"l", "wheelbase", "m", 0.0, 1e3}}};
  void validate() const { check_params("car", param_specs, params()); }
  ParamList params() const { return {{"l", l}}; }
  KinematicCar with_param(std::string_view pname, double value) const {
    KinematicCar c = *this;
    if (pname == "l")
      c.l = value;
    else
      throw ParamError("unknown car parameter '" + std::string(pname) + "' (known: l)");
    c.validate();
    return c;
  }

  template <typename T>
  Vec<T, n> f(const Vec<T, n>&) const {
    return Vec<T, n>::Constant(T(0.0));  // driftless
  }

  template <typename T>
  Mat<T, n, m> G(const Vec<T, n>& x) const {
    using core::sincos;
    using std::tan;
    T s, c;
    sincos(x(2), &s, &c);
    Mat<T, n, m> g = Mat<T, n, m>::Constant(T(0.0));
    g(0, 0) = c;                  // (5.7) ẏ1 = v cos θ
    g(1, 0) = s;                  //       ẏ2 = v sin θ
    g(2, 0) = tan(x(3)) / l;      //       θ̇ = v tan φ / l
    g(3, 1) = T(1.0);             //       φ̇ = γ_φ
    return g;
  }

  template <typename T>
  Vec<T, m> h(const Vec<T, n>& x) const {
    return Vec<T, m>(x(0), x(1));
  }

  /// Where the QSFA picks its elimination: at rest, heading along y1.
  Vec<double, n> nominal_state() const { return Vec<double, n>::Zero(); }

  /// tan φ has poles at cos φ = 0; the chart itself is global otherwise.
  static constexpr std::array<ChartBound, 1> chart_bounds{{{1e-12, "cos φ = 0 (steering angle ±90°): tan φ undefined"}}};
  template <typename T>
  std::array<T, 1> chart_values(const Vec<T, n>& x) const {
    using std::cos;
    return {cos(x(3))};
  }
  std::optional<std::string> chart_violation(const Vec<double, n>& x) const { return chart_violation_of(*this, x); }
};

}  // namespace models
