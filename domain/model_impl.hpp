// domain/model_impl.hpp — the domain job for one model type: build the model from the options
// (parameters, output through its registry trait), its probe, then slice / check / describe.
// Instantiated per registered model in generated/domain/model_<name>.cpp.
#pragma once

#include "domain/domain.hpp"
#include "registry/registry.hpp"
#include "registry/structure_cache.hpp"

namespace domain {

template <typename Model>
Model make_model(const ModelOptions& mo) {
  Model model;
  try {
    for (const auto& [k, v] : mo.params) model = model.with_param(k, v);
    if (!mo.output.empty()) model = registry::ModelTrait<Model>::with_output(model, mo.output);
  } catch (const models::ParamError& e) {
    throw InputError((mo.output.empty() ? std::string() : "--output " + mo.output + ": ") + e.what());
  }
  return model;
}

template <typename Model>
using ModelProbe = Probe<Model, registry::ModelTrait<Model>::jet_order>;

template <typename Model>
SliceResult slice_for(const ModelOptions& mo, const SliceOptions& opt) {
  const Model model = make_model<Model>(mo);
  const ModelProbe<Model> P(model, registry::cached_structure(model));
  return run_slice(P, opt);
}

template <typename Model>
CheckResult check_for(const ModelOptions& mo, const CheckOptions& opt) {
  const Model model = make_model<Model>(mo);
  const ModelProbe<Model> P(model, registry::cached_structure(model));
  return run_check(P, opt);
}

template <typename Model>
nlohmann::json describe_for(const ModelOptions& mo) {
  const Model model = make_model<Model>(mo);
  const ModelProbe<Model> P(model, registry::cached_structure(model));
  nlohmann::json j = describe(P);
  j["structure"] = structure_json(make_header(P, "describe"));
  return j;
}

}  // namespace domain
