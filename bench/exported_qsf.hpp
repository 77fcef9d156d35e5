// bench/exported_qsf.hpp — the exported QSF (verify --export, qsf/export.hpp) of a benchmark's
// evaluator, compiled as a user would (cc -std=c99 -O2 or -O3, generic x86-64) and loaded with dlopen,
// so that qsf_bench times it back to back with the compiled engine on the same states and gains.
#pragma once

#include "models/car.hpp"
#include "models/sls.hpp"
#include "models/sls_pm.hpp"
#include "qsf/evaluator.hpp"

#include <string>

namespace bench {

struct ExportedQsf {
  int (*eval)(const void* x, const void* yd, const void* xi, void* u, void* z) = nullptr;  ///< double* or float*
  int nyd = 0;
  std::string dir;  ///< where the files, the object and its -fstack-usage report are
};

/// Exports ev (double, or float with `single`), compiles it at `opt` ("-O2", "-O3") and loads it;
/// throws std::runtime_error.
ExportedQsf load_export(const qsf::QsfEvaluator<models::KinematicCar, 3>& ev, bool single, const char* opt);
ExportedQsf load_export(const qsf::QsfEvaluator<models::SlungLoad, 6>& ev, bool single, const char* opt);
ExportedQsf load_export(const qsf::QsfEvaluator<models::SlungLoadPointMass, 4>& ev, bool single, const char* opt);

}  // namespace bench
