#include "domain/domain.hpp"

#include "domain/output.hpp"
#include "registry/registry.hpp"

#include <cstdio>
#include <string>

namespace domain {

namespace {

/// The unit of a slice coordinate (canonical name) from the registry: a state's; a pivot input's
/// (u<i>); for v1_A_K, d^K/dt^K of v1 of independent output A, the output's unit over
/// s^(r⟨0⟩ + K) (v1 is that output's r⟨0⟩-th derivative). "" when unknown.
template <typename M>
std::string coordinate_unit(const ModelOptions& m, const Header& h, const std::string& name) {
  using T = registry::ModelTrait<M>;
  for (const auto& c : T::states())
    if (c.name == name) return c.unit;
  const auto number = [](const std::string& s) { return !s.empty() && s.find_first_not_of("0123456789") == std::string::npos; };
  if (name.size() > 1 && name[0] == 'u' && number(name.substr(1))) {
    const auto inputs = T::inputs();
    const std::size_t i = std::stoul(name.substr(1));
    return i < inputs.size() ? inputs[i].unit : "";
  }
  const std::size_t sep = name.find('_', 3);
  if (name.rfind("v1_", 0) != 0 || sep == std::string::npos || !number(name.substr(3, sep - 3)) || !number(name.substr(sep + 1)))
    return {};
  const std::size_t a = std::stoul(name.substr(3, sep - 3)), k = std::stoul(name.substr(sep + 1));
  if (a >= h.independent.size()) return {};
  const auto row = static_cast<std::size_t>(h.independent[a]);
  const auto outputs = T::output_coordinates(m.output.empty() ? M{} : T::with_output(M{}, m.output));
  if (row >= outputs.size() || row >= h.r0.size() || outputs[row].unit.empty() || outputs[row].unit == "-") return {};
  const std::size_t d = static_cast<std::size_t>(h.r0[row]) + k;
  if (d == 0) return outputs[row].unit;
  return outputs[row].unit + "/s" + (d > 1 ? "^" + std::to_string(d) : "");
}

}  // namespace

SliceResult slice_model(const ModelOptions& m, const SliceOptions& opt) {
  return registry::visit_model(m.model, [&]<typename M>(std::type_identity<M>) {
    SliceResult r = slice_for<M>(m, opt);
    r.x_unit = coordinate_unit<M>(m, r.header, r.x_canonical);
    r.y_unit = coordinate_unit<M>(m, r.header, r.y_canonical);
    return r;
  });
}

CheckResult check_model(const ModelOptions& m, const CheckOptions& opt) {
  return registry::visit_model(m.model, [&]<typename M>(std::type_identity<M>) { return check_for<M>(m, opt); });
}

nlohmann::json describe_model(const ModelOptions& m) {
  return registry::visit_model(m.model, [&]<typename M>(std::type_identity<M>) { return describe_for<M>(m); });
}

std::string model_stem(const ModelOptions& m) {
  std::string s = m.model;
  // The output's canonical name (an alias such as "center" names the default), when not the default.
  s += registry::visit_model(m.model, [&]<typename M>(std::type_identity<M>) -> std::string {
    using Trait = registry::ModelTrait<M>;
    if (m.output.empty()) return "";
    std::string name;
    try {
      name = Trait::output_name(Trait::with_output(M{}, m.output));
    } catch (const models::ParamError& e) {
      throw InputError("--output " + m.output + ": " + e.what());
    }
    return name == Trait::output_name(M{}) ? "" : "-" + name;
  });
  for (const auto& [k, v] : m.params) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%g", v);
    s += "-" + k + file_token(buf);
  }
  return s;
}

}  // namespace domain
