// models/model_base.hpp — what every plant model offers (README "Adding a model").
//
// A model is an immutable struct with its parameters and templated members over the scalar
// type T (double, core::Jet<double,N>, nested jets):
//   static constexpr int n, m;             state and input (= output) dimensions
//   f(x) -> Vec<T,n>,  G(x) -> Mat<T,n,m>,  h(x) -> Vec<T,m>      ẋ = f(x) + G(x)u, y = h(x)
//   chart_values(x) -> std::array<T,K>, chart_bounds (K entries): the chart holds while |value_k| ≥ min_k
//   chart_violation(x) -> optional message when x is outside the model's coordinate chart
//                         (chart_violation_of: the first bound that fails, from the two above)
//   params() / with_param(name, value)     named parameters, validated on construction
// Nothing here knows about a particular model; the QSF engine is written against this.
#pragma once

#include "core/errors.hpp"

#include <Eigen/Core>

#include <array>
#include <cmath>
#include <cstdio>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace models {

template <typename T, int R>
using Vec = Eigen::Matrix<T, R, 1>;
template <typename T, int R, int C>
using Mat = Eigen::Matrix<T, R, C>;

/// A named parameter value, in the order a model documents them.
using ParamList = std::vector<std::pair<std::string, double>>;

/// Thrown for an invalid or unknown parameter; the message names the parameter. Bad input: a job
/// maps it to exit 2 like every core::InputError.
struct ParamError : core::InputError {
  using core::InputError::InputError;
};

/// Checks lo < v <= hi (lo <= v if `lo_closed`), finite; the message names the model, the
/// parameter, its meaning, the range and the value (%g, never hundreds of digits). The upper
/// bounds are physical sanity limits: beyond them the structure analysis loses its precision.
inline void check_param_range(const char* model, const char* name, const char* what, double v, double lo, double hi,
                              bool lo_closed = false) {
  if (std::isfinite(v) && (lo_closed ? v >= lo : v > lo) && v <= hi) return;
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s parameter %s (%s) must be finite and in %s%g, %g], got %g", model, name, what,
                lo_closed ? "[" : "(", lo, hi, v);
  throw ParamError(buf);
}

/// A parameter as a model documents it (`verify --list-params`) and the range it accepts:
/// lo < v ≤ hi (lo ≤ v if `lo_closed`). One table per model serves validation and listing.
struct ParamSpec {
  const char* name;
  const char* meaning;
  const char* unit;
  double lo, hi;
  bool lo_closed = false;
};

/// Checks each value of `values` (the model's params(), in the order of `specs`) against its spec.
template <std::size_t N>
void check_params(const char* model, const std::array<ParamSpec, N>& specs, const ParamList& values) {
  for (std::size_t i = 0; i < N; ++i) {
    const std::string what = std::string(specs[i].meaning) + " [" + specs[i].unit + "]";
    check_param_range(model, specs[i].name, what.c_str(), values[i].second, specs[i].lo, specs[i].hi, specs[i].lo_closed);
  }
}

/// One bound of a model's coordinate chart: the chart holds while |chart_values(x)[k]| ≥ min.
/// Templated values, so that the QSF's chart test and the exported C (verify --export) are one formula.
struct ChartBound {
  double min;
  const char* why;  ///< the message when it fails
};

/// The model's chart_violation from its chart_values and chart_bounds: the first bound that fails.
template <typename Model, typename V>
std::optional<std::string> chart_violation_of(const Model& model, const V& x) {
  const auto c = model.chart_values(x);
  for (std::size_t k = 0; k < Model::chart_bounds.size(); ++k)
    if (std::abs(c[k]) < Model::chart_bounds[k].min) return std::string(Model::chart_bounds[k].why);
  return std::nullopt;
}

/// ẋ = f(x) + G(x) u for any model. A model may provide a fused `rhs(x, u)` member that shares
/// intermediate terms between f and G (same formulas, assembled once); it is used when present.
template <typename Model, typename T>
Vec<T, Model::n> rhs(const Model& model, const Vec<T, Model::n>& x, const Vec<T, Model::m>& u) {
  if constexpr (requires { model.rhs(x, u); })
    return model.rhs(x, u);
  else
    return model.f(x) + model.G(x) * u;
}

}  // namespace models
