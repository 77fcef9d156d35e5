#include "domain/domain.hpp"

#include "domain/output.hpp"
#include "registry/registry.hpp"

#include <cstdio>

namespace domain {

SliceResult slice_model(const ModelOptions& m, const SliceOptions& opt) {
  return registry::visit_model(m.model, [&]<typename M>(std::type_identity<M>) { return slice_for<M>(m, opt); });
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
