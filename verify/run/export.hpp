// verify/run/export.hpp — `verify --export DIR`: the QSF a run would use, as standalone C99.
//
// The model, output, parameters and gains are resolved exactly as for the run (scenario, --param,
// --output, --gains), then qsf::export_c writes DIR/qsf_<model>.h and DIR/qsf_<model>.c
// (qsf/export.hpp; README "Export"). Loading the compiled file with `verify --controller` on the
// same scenario checks it against the exact QSF (`agreement`).
#pragma once

#include "verify/config/scenario.hpp"
#include "verify/run/run.hpp"

#include <string>
#include <vector>

namespace verify {

struct ExportRequest {
  std::string dir;           ///< --export DIR (created if missing)
  bool single = false;       ///< --export-float
  std::string command_line;  ///< recorded in the files
};

struct ExportResult {
  std::string stem;                  ///< qsf_<model>
  std::string header_path, source_path;
  int operations = 0, transcendental = 0, nyd = 0, nz = 0;
};

/// Writes the two files (both or neither). @throws InputError for a configuration that cannot be
/// exported (integral action) and for an unwritable DIR.
ExportResult export_scenario(const Scenario& sc, const RunOptions& opt, const ExportRequest& req);

/// The same for one registered model type (instantiated per model in generated/export/model_<name>.cpp).
template <typename Model>
ExportResult export_model(const Scenario& sc, const RunOptions& opt, const ExportRequest& req);

}  // namespace verify
