// registry/compiled.hpp — the compiled QSF programs of the shipped models.
//
// For every model in registry/models.cmake the build runs qsfv_codegen_<name>, which records the
// QSF flow stages of the model with its default parameters and default output
// (qsf/codegen.hpp) and writes generated/registry/compiled_<name>.cpp. attach_compiled() hands
// that program to an evaluator when it matches (model, parameter values, output, structure);
// otherwise, or with QSFV_QSF=reference in the environment, the generic Taylor-mode evaluator
// runs. Both give the same numbers (tests/registry_compiled_qsf_test.cpp: ≤ 1e−13 relative).
#pragma once

#include "qsf/compiled.hpp"
#include "qsf/evaluator.hpp"
#include "registry/trait.hpp"

#include <cstdlib>
#include <string>
#include <string_view>

namespace registry {

/// The generated program of a shipped model (nullptr for an unknown name).
const qsf::CompiledStages* find_compiled(std::string_view model);

/// True unless QSFV_QSF=reference asks for the generic evaluator everywhere (benchmarks, A/B).
inline bool compiled_qsf_enabled() {
  const char* v = std::getenv("QSFV_QSF");
  return !(v && std::string_view(v) == "reference");
}

/// Hands the model's compiled program to `ev` when it was generated for ev's model, parameter
/// values, output and structure; returns whether it is used.
template <typename Model, int N>
bool attach_compiled(qsf::QsfEvaluator<Model, N>& ev) {
  if constexpr (requires { ModelTrait<Model>::output_name(ev.model()); }) {  // shipped models only
    if (!compiled_qsf_enabled()) return false;
    const qsf::CompiledStages* p = find_compiled(Model::name);
    if (!p || std::string_view(p->output) != ModelTrait<Model>::output_name(ev.model())) return false;
    return ev.use_compiled(p);
  } else {
    return false;
  }
}

/// "compiled" or "reference": which QSF engine an evaluator runs (solver statistics, files).
template <typename Model, int N>
const char* qsf_engine(const qsf::QsfEvaluator<Model, N>& ev) {
  return ev.compiled() ? "compiled" : "reference";
}

}  // namespace registry
