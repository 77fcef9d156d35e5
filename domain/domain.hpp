// domain/domain.hpp — the `domain` job for the shipped models (car, SLS), as functions the CLI and
// the tests call. The templates (probe, slice, check) are instantiated once per model in
// domain/run_car.cpp and domain/run_sls.cpp.
#pragma once

#include "domain/check.hpp"
#include "domain/slice.hpp"
#include "domain/trajectory.hpp"

#include <string>
#include <utility>
#include <vector>

namespace domain {

/// Which model: "car" | "sls", the SLS output ("centre" (default) | "load"), parameter overrides.
struct ModelOptions {
  std::string model = "sls";
  std::string output;
  std::vector<std::pair<std::string, double>> params;
};

/// Slice / check of a shipped model. Throw InputError for bad input (unknown model, parameter,
/// output, coordinate, range, …).
SliceResult slice_model(const ModelOptions& m, const SliceOptions& opt);
CheckResult check_model(const ModelOptions& m, const CheckOptions& opt);

/// Per model (used by the two functions above).
SliceResult slice_car(const ModelOptions& m, const SliceOptions& opt);
SliceResult slice_sls(const ModelOptions& m, const SliceOptions& opt);
CheckResult check_car(const ModelOptions& m, const CheckOptions& opt);
CheckResult check_sls(const ModelOptions& m, const CheckOptions& opt);

}  // namespace domain

namespace domain {
/// Coordinates (with aliases), known conditions and the QSFA structure of a shipped model (JSON).
nlohmann::json describe_model(const ModelOptions& m);
nlohmann::json describe_car(const ModelOptions& m);
nlohmann::json describe_sls(const ModelOptions& m);
}  // namespace domain
