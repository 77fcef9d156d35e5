#include "domain/domain.hpp"

#include "domain/output.hpp"
#include "registry/registry.hpp"

#include <cstdio>
#include <string>

namespace domain {

namespace {

/// The registry's unit of a slice coordinate (canonical name): a state's, or a pivot input's
/// (u<i>); "" for the v1 entries, whose units the registry does not list.
template <typename M>
std::string coordinate_unit(const std::string& name) {
  using T = registry::ModelTrait<M>;
  for (const auto& c : T::states())
    if (c.name == name) return c.unit;
  if (name.size() > 1 && name[0] == 'u' && name.find_first_not_of("0123456789", 1) == std::string::npos) {
    const auto inputs = T::inputs();
    const std::size_t i = std::stoul(name.substr(1));
    if (i < inputs.size()) return inputs[i].unit;
  }
  return {};
}

}  // namespace

SliceResult slice_model(const ModelOptions& m, const SliceOptions& opt) {
  return registry::visit_model(m.model, [&]<typename M>(std::type_identity<M>) {
    SliceResult r = slice_for<M>(m, opt);
    r.x_unit = coordinate_unit<M>(r.x_canonical);
    r.y_unit = coordinate_unit<M>(r.y_canonical);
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
