// Compiled at -O0 (bench/CMakeLists.txt): it only records and writes the export once.
#include "bench/exported_qsf.hpp"

#include "core/files.hpp"
#include "qsf/export.hpp"
#include "registry/registry.hpp"

#include <dlfcn.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <stdexcept>

namespace bench {
namespace {

template <typename Model, int N>
ExportedQsf load(const qsf::QsfEvaluator<Model, N>& ev, bool single, const std::string& opt) {
  namespace fs = std::filesystem;
  qsf::ExportOptions o;
  o.output_name = registry::ModelTrait<Model>::output_name(ev.model());
  o.single = single;
  o.version = "qsf_bench";
  const qsf::ExportedQsf ex = qsf::export_c(ev, o);
  const fs::path dir = fs::temp_directory_path() /
                       ("qsfv-bench-" + std::to_string(::getpid()) + "-" + ex.stem + (single ? "-float" : "-double") + opt);
  fs::create_directories(dir);
  core::write_file_atomic(dir / (ex.stem + ".h"), ex.header);
  core::write_file_atomic(dir / (ex.stem + ".c"), ex.source);
  const std::string d = dir.string();
  const std::string cmd = "cd '" + d + "' && cc -std=c99 -Wall -Wextra -pedantic -Werror " + opt + " -fPIC -fstack-usage -c " + ex.stem +
                          ".c -o " + ex.stem + ".o && cc -shared " + ex.stem + ".o -o lib.so -lm";
  if (std::system(cmd.c_str()) != 0) throw std::runtime_error("qsf_bench: compiling the export failed: " + cmd);
  void* h = ::dlopen((d + "/lib.so").c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!h) throw std::runtime_error(std::string("qsf_bench: ") + ::dlerror());
  ExportedQsf r;
  r.eval = reinterpret_cast<decltype(r.eval)>(::dlsym(h, (ex.stem + "_eval").c_str()));
  if (!r.eval) throw std::runtime_error("qsf_bench: no " + ex.stem + "_eval");
  r.nyd = ex.nyd;
  r.dir = d;
  return r;
}

}  // namespace

ExportedQsf load_export(const qsf::QsfEvaluator<models::KinematicCar, 3>& ev, bool single, const char* opt) { return load(ev, single, opt); }
ExportedQsf load_export(const qsf::QsfEvaluator<models::SlungLoad, 6>& ev, bool single, const char* opt) { return load(ev, single, opt); }
ExportedQsf load_export(const qsf::QsfEvaluator<models::SlungLoadPointMass, 4>& ev, bool single, const char* opt) { return load(ev, single, opt); }

}  // namespace bench
