// domain/domain.hpp — the `domain` job for the registered models, as functions the CLI and the
// tests call. The templates (probe, slice, check) are instantiated once per model in
// generated/domain/model_<name>.cpp (CMake writes one per line of registry/models.cmake).
#pragma once

#include "domain/check.hpp"
#include "domain/slice.hpp"
#include "domain/trajectory.hpp"

#include <string>
#include <utility>
#include <vector>

namespace domain {

/// Which model (a registered name), its output (empty: the model's default), parameter overrides.
struct ModelOptions {
  std::string model;
  std::string output;
  std::vector<std::pair<std::string, double>> params;
};

/// Slice / check of a shipped model. Throw InputError for bad input (unknown model, parameter,
/// output, coordinate, range, …).
SliceResult slice_model(const ModelOptions& m, const SliceOptions& opt);
CheckResult check_model(const ModelOptions& m, const CheckOptions& opt);

/// Per model type (used by the functions above; domain/model_impl.hpp).
template <typename Model>
SliceResult slice_for(const ModelOptions& m, const SliceOptions& opt);
template <typename Model>
CheckResult check_for(const ModelOptions& m, const CheckOptions& opt);
template <typename Model>
nlohmann::json describe_for(const ModelOptions& m);

}  // namespace domain

namespace domain {
/// Coordinates (with aliases), known conditions and the QSFA structure of a shipped model (JSON).
nlohmann::json describe_model(const ModelOptions& m);
/// The file-name stem of a model choice: the model, "-<output>" unless it is the default output,
/// "-<param><value>" per override.
std::string model_stem(const ModelOptions& m);
}  // namespace domain
