// verify --export: the exact QSF as standalone C99, verified by qsfv itself.
//   EveryModelAgreesOnEveryScenario  every registered model's export of every built-in scenario
//                                    compiles warning-free (cc -std=c99 -Wall -Wextra -pedantic
//                                    -Werror, -O2 and -O0), loads as --controller and agrees with
//                                    the exact QSF to ≤ 1e−12 along the loop and around it
//   PlantedOneCharacterChangeFails   one '+' turned into '-' in an exported file fails agreement
//   FloatExport                      --export-float: single precision throughout, in the sampled loop
//                                    at 50 Hz: its agreement (never ≤ 1e−9: it is float) and degradation
//                                    per scenario (printed; docs/export.md has the table)
//   StatusInsteadOfNaN               at states outside the chart or where D̃_p or B is singular the
//                                    exported function returns the status the evaluator's
//                                    exception names, and never NaN
//   StagesTestTheirOutputsForFinite  the recorded stages' finiteness flag (in registers) sees inf and
//                                    NaN in any output; leaving one output out of it is caught
//   GlueWritesEveryInputTheStageReads  a recorded stage reading an input the glue does not write
//                                    (outside P's, LU's S0 × S0 blocks, v₁'s S0 rows) is refused
//   BakedDesignIsChecked             other parameters (status 21) or other gains (22) through the ABI
//   IntegralActionThroughAbi2        with integral action the file takes ξ, adds _integrate and the
//                                    ABI-2 entry points (ξ in a context): agreement at 50 Hz
//   Refusals                         an unusable DIR: an exit-2 error
//   SelfContained                    only <math.h> and its own header; no heap, no mutable globals
#include "test_util.hpp"
#include "qsf/export.hpp"
#include "registry/registry.hpp"
#include "verify/config/scenario.hpp"
#include "verify/external/external.hpp"
#include "verify/run/export.hpp"
#include "verify/run/run.hpp"

#include <gtest/gtest.h>
#include <dlfcn.h>

#include <cmath>
#include <complex>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace {

namespace fs = std::filesystem;
using qsfv_test::check;

fs::path work_dir() {
  static const fs::path d = [] {
    fs::path p = fs::temp_directory_path() / ("qsfv-export-test-" + std::to_string(::getpid()));
    fs::create_directories(p);
    return p;
  }();
  return d;
}

std::string read(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

/// cc with the flags; "" on success, else the compiler's output.
std::string compile(const fs::path& source, const fs::path& lib, const char* opt) {
  const fs::path log = lib.string() + ".log";
  const std::string cmd = std::string("cc -std=c99 -Wall -Wextra -pedantic -Werror ") + opt + " -shared -fPIC '" +
                          source.string() + "' -o '" + lib.string() + "' -lm > '" + log.string() + "' 2>&1";
  const int rc = std::system(cmd.c_str());
  const std::string out = read(log);
  return rc == 0 && out.empty() ? "" : "exit " + std::to_string(rc) + ": " + out;
}

verify::ExportResult export_to(const verify::Scenario& sc, const fs::path& dir, bool single = false,
                               const verify::RunOptions& opt = {}) {
  return verify::export_scenario(sc, opt, {dir.string(), single, "verify_export_test"});
}

verify::RunData run_with(const verify::Scenario& sc, const fs::path& lib, verify::RunOptions opt = {}) {
  opt.external = std::make_shared<const verify::ExternalLibrary>(lib.string());
  return verify::run_scenario(sc, opt);
}

TEST(Export, EveryModelAgreesOnEveryScenario) {
  for (const auto& model : registry::model_names()) {
    bool first = true;
    for (const auto& name : verify::builtin_scenario_names(model)) {
      const verify::Scenario sc = verify::builtin_scenario(model, name);
      const fs::path dir = work_dir() / (model + "-" + name);
      const verify::ExportResult ex = export_to(sc, dir);
      const fs::path lib = dir / ("lib" + ex.stem + ".so");
      ASSERT_EQ(compile(ex.source_path, lib, "-O2"), "") << model << "/" << name;
      if (first) {  // -O0 (a debug build): warning-free, and the same numbers
        ASSERT_EQ(compile(ex.source_path, dir / "libO0.so", "-O0"), "") << model << "/" << name;
        const verify::RunData r0 = run_with(sc, dir / "libO0.so");
        EXPECT_LE(check(r0, "agreement").value, 1e-12) << model << "/" << name << " at -O0";
        first = false;
      }
      const verify::RunData r = run_with(sc, lib);
      const auto& a = check(r, "agreement");
      std::printf("%s/%s: export (double) agreement %.3g, degradation %.3g, %d operations\n", model.c_str(), name.c_str(),
                  a.value, check(r, "degradation").value, ex.operations);
      EXPECT_TRUE(r.completed) << model << "/" << name << ": " << r.stop_reason;
      EXPECT_TRUE(a.pass) << model << "/" << name << ": " << a.detail;
      EXPECT_LE(a.value, 1e-12) << model << "/" << name;
      EXPECT_TRUE(check(r, "degradation").pass) << model << "/" << name;
    }
  }
}

/// The last " + " of the recorded constrained stage's arithmetic (before its output stores and its
/// finiteness test) becomes " - " (the last: the first one, since the latency-first order, makes D°
/// singular at t = 0 — the check fails, but with no value to show).
void plant_sign_change(const fs::path& source) {
  std::string s = read(source);
  const std::size_t fn = s.find("_constrained(const double* in");
  ASSERT_NE(fn, std::string::npos);
  const std::size_t end = s.find("\n  out[0] = ", fn);
  ASSERT_NE(end, std::string::npos);
  const std::size_t at = s.rfind(" + ", end);
  ASSERT_TRUE(at != std::string::npos && at > fn);
  s[at + 1] = '-';
  std::ofstream(source) << s;
}

TEST(Export, PlantedOneCharacterChangeFails) {
  for (const char* model : {"car", "sls_pm"}) {
    const verify::Scenario sc = verify::builtin_scenario(model, verify::builtin_scenario_names(model).front());
    const fs::path dir = work_dir() / (std::string("planted-") + model);
    const verify::ExportResult ex = export_to(sc, dir);
    plant_sign_change(ex.source_path);
    ASSERT_EQ(compile(ex.source_path, dir / "libplanted.so", "-O2"), "");
    const verify::RunData r = run_with(sc, dir / "libplanted.so");
    const auto& a = check(r, "agreement");
    std::printf("%s: one '+' -> '-' in the constrained stage: agreement %.3g (%s; %s; %s)\n", model, a.value, a.pass ? "pass" : "fail",
                a.detail.c_str(), r.stop_reason.c_str());
    EXPECT_FALSE(a.pass) << model;
    EXPECT_GT(a.value, 1e-6) << model;
  }
}

TEST(Export, FloatExport) {
  for (const auto& model : registry::model_names())
    for (const auto& name : verify::builtin_scenario_names(model)) {
      const verify::Scenario sc = verify::builtin_scenario(model, name);
      const fs::path dir = work_dir() / (model + "-" + name + "-float");
      const verify::ExportResult ex = export_to(sc, dir, true);
      const std::string src = read(ex.source_path);
      EXPECT_EQ(src.find("const double t"), std::string::npos) << "every recorded temporary is float";
      ASSERT_EQ(compile(ex.source_path, dir / "libf.so", "-O2"), "") << model << "/" << name;
      // At the flown 50 Hz (ZOH): in the continuous loop float's rounding noise in u makes CVODE crawl.
      verify::RunOptions at50;
      at50.control_rate = 50.0;
      const verify::RunData r = run_with(sc, dir / "libf.so", at50);
      const auto& a = check(r, "agreement");
      std::printf("%s/%s: export (float) at 50 Hz: agreement %.3g (%s), degradation %.3g, completed %d\n", model.c_str(), name.c_str(),
                  a.value, a.pass ? "pass" : "fail", check(r, "degradation").value, r.completed);
      EXPECT_TRUE(std::isfinite(a.value));
      EXPECT_GT(a.value, 1e-9) << "a float QSF cannot agree to double precision: is it float?";
      EXPECT_TRUE(r.completed) << model << "/" << name << ": " << r.stop_reason;
      EXPECT_LT(check(r, "degradation").value, 1e-4) << "the finding: float flies the loop as double does (≤ 4e-6 m measured)";
    }
}

/// The exported entry point of a compiled export, opened with dlopen.
struct Loaded {
  void* handle = nullptr;
  int (*eval)(const double*, const double*, const double*, double*, double*) = nullptr;
  explicit Loaded(const fs::path& lib, const std::string& stem) {
    handle = ::dlopen(lib.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (handle) eval = reinterpret_cast<decltype(eval)>(::dlsym(handle, (stem + "_eval").c_str()));
  }
  ~Loaded() {
    if (handle) ::dlclose(handle);
  }
};

TEST(Export, StatusInsteadOfNaN) {
  const verify::Scenario sc = verify::builtin_scenario("car", "thesis-circle");
  const fs::path dir = work_dir() / "status";
  const verify::ExportResult ex = export_to(sc, dir);
  ASSERT_EQ(compile(ex.source_path, dir / "libs.so", "-O2"), "");
  const Loaded lib(dir / "libs.so", ex.stem);
  ASSERT_TRUE(lib.eval) << ::dlerror();
  ASSERT_EQ(ex.nyd, 4);
  // yd[i * 4 + k]: y1 moving at ẏ1,d = 1, everything else 0.1.
  double yd[8] = {0.1, 1.0, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1}, z[4];
  double u[2] = {7, 7};
  // car x = [y1, y2, θ, φ]: a regular state; φ = 90° (tan φ: outside the chart); θ = 90° (ẏ1 = v cos θ:
  // the pivot column of D° vanishes); the car at rest along the reference (ẏ1,d = 0, the thesis's
  // v = 0 singularity); a NaN coordinate.
  const double regular[4] = {0.1, 0.2, 0.3, 0.1};
  EXPECT_EQ(lib.eval(regular, yd, nullptr, u, z), 0);
  EXPECT_TRUE(std::isfinite(u[0]) && std::isfinite(u[1]));
  const double chart[4] = {0.1, 0.2, 0.3, M_PI / 2};
  EXPECT_EQ(lib.eval(chart, yd, nullptr, u, z), 1);
  const double across[4] = {0.1, 0.2, M_PI / 2, 0.1};
  EXPECT_EQ(lib.eval(across, yd, nullptr, u, z), 3);
  double yd_rest[8] = {0.1, 0.0, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0};
  const double on_ref[4] = {0.1, 0.2, 0.0, 0.0};
  EXPECT_EQ(lib.eval(on_ref, yd_rest, nullptr, u, z), 3) << "v = 0";
  const double nan_state[4] = {0.1, NAN, 0.3, 0.1};
  EXPECT_EQ(lib.eval(nan_state, yd, nullptr, u, z), 4);
  const double inf_state[4] = {0.1, INFINITY, 0.3, 0.1};  // the finiteness test is v − v = 0: inf − inf is NaN
  EXPECT_EQ(lib.eval(inf_state, yd, nullptr, u, z), 4);
}

// The recorded stages return whether their outputs are finite, tested in registers (Σ (t − t) == 0).
// A program out = {a·b, a + 1, a·b, 2}: ±inf and NaN in a·b or a + 1 give 0. Planted: the term of
// a·b left out of the sum — then a·b = inf·0 = NaN passes as finite.
TEST(Export, StagesTestTheirOutputsForFinite) {
  qsf::trace::Tape tape;
  std::vector<qsf::trace::Sym> out;
  {
    qsf::trace::Recording rec(tape);
    const qsf::trace::Sym a = qsf::trace::Sym::input(0, 0.5), b = qsf::trace::Sym::input(1, 3.0);
    out = {a * b, a + 1.0, a * b, qsf::trace::Sym(2.0)};
  }
  const qsf::trace::Emitted e = qsf::trace::emit_c_function(tape, out, "f", qsf::trace::CReal::f64, 0, qsf::trace::Returns::finite);
  ASSERT_EQ(e.code.rfind("static int f(", 0), 0u) << e.code;
  const std::string entry = "int g(const double* in, double* out);\nint g(const double* in, double* out) { return f(in, out); }\n";
  const std::size_t term = e.code.find("(t", e.code.find("const double f0"));
  ASSERT_NE(term, std::string::npos) << e.code;
  std::string planted = e.code;
  planted.replace(term, e.code.find(')', term) + 1 - term, "0.0");
  for (const auto& [name, code] : {std::pair<std::string, std::string>{"finite", e.code}, {"planted", planted}}) {
    const fs::path dir = work_dir() / ("finite-" + name);
    fs::create_directories(dir);
    std::ofstream(dir / "f.c") << code << entry;
    ASSERT_EQ(compile(dir / "f.c", dir / "libf.so", "-O2"), "") << code;
    void* h = ::dlopen((dir / "libf.so").c_str(), RTLD_NOW | RTLD_LOCAL);
    ASSERT_TRUE(h) << ::dlerror();
    const auto g = reinterpret_cast<int (*)(const double*, double*)>(::dlsym(h, "g"));
    ASSERT_TRUE(g);
    double y[4];
    const double regular[2] = {0.5, 3.0}, big[2] = {1e308, 0.5}, overflow[2] = {1e308, 10.0}, nan_times[2] = {INFINITY, 0.0},
                 nan_in[2] = {NAN, 1.0};
    EXPECT_EQ(g(regular, y), 1);
    EXPECT_EQ(y[0], 1.5);
    EXPECT_EQ(y[3], 2.0);
    EXPECT_EQ(g(big, y), 1);  // 5e307: large but finite
    EXPECT_EQ(g(nan_in, y), 0) << name;  // NaN in a + 1 as well
    if (name == "finite") {
      EXPECT_EQ(g(overflow, y), 0);   // a·b = inf
      EXPECT_EQ(g(nan_times, y), 0);  // a·b = NaN, a + 1 = inf
    } else {
      EXPECT_EQ(g(nan_times, y), 0);  // a + 1 = inf still counts
      EXPECT_EQ(g(overflow, y), 1) << "the planted sum misses a·b = inf";
    }
    ::dlclose(h);
  }
}

// The glue writes of the constrained stage's P, LU and v₁ inputs only the blocks the elimination
// uses (zeroing them all cost 14 ns of sls_pm's export); the exporter refuses a recorded stage that
// reads anything else. sls_pm's layout: n = 10, m = 3, one independent row (output 2, r = 2): x at
// 0–9, G at 10–39, P at 40–48, LU at 49–57, v₁ at 58–72 (column-major).
TEST(Export, GlueWritesEveryInputTheStageReads) {
  qsf::Structure S;
  S.orders = {4, 4, 2};
  S.dependent = {0, 1};
  qsf::Elimination<3> E;
  E.s0 = 1, E.rows[0] = 2, E.r[0] = 2, E.pivots[0] = 2, E.rmax = 2;
  qsf::trace::Emitted stage;
  stage.inputs_read = {0, 9, 35, 49, 58, 61, 64};  // what sls_pm's recorded stage reads
  const qsf::export_detail::ExportSizes z = qsf::export_detail::export_sizes<10, 3>(S, E, stage);
  EXPECT_EQ(z.nv1, 3);  // v₁ up to k = 2 (index 64 = 58 + 2·3)
  EXPECT_EQ(z.nyd, 5);  // the dependent rows read y_d^(0…4)
  EXPECT_EQ(z.nz, 10);
  // P(1,0), LU(0,1), LU(1,1), v₁ of row 1: outside the S0 × S0 blocks and S0 rows of v₁.
  for (int planted : {41, 52, 53, 59}) {
    qsf::trace::Emitted bad = stage;
    bad.inputs_read.push_back(planted);
    EXPECT_THROW((qsf::export_detail::export_sizes<10, 3>(S, E, bad)), std::logic_error) << planted;
  }
}

TEST(Export, BakedDesignIsChecked) {
  const verify::Scenario sc = verify::builtin_scenario("car", "thesis-circle");
  const fs::path dir = work_dir() / "baked";
  const verify::ExportResult ex = export_to(sc, dir);
  ASSERT_EQ(compile(ex.source_path, dir / "libb.so", "-O2"), "");
  verify::RunOptions other;
  other.params["l"] = 2.6;
  const verify::RunData r = run_with(sc, dir / "libb.so", other);
  EXPECT_FALSE(r.completed);
  EXPECT_NE(r.stop_reason.find("status 21"), std::string::npos) << r.stop_reason;
  verify::RunOptions faster;  // other poles: other gains than the baked ones
  faster.poles = std::vector<std::vector<std::complex<double>>>{{{-0.05, 0}}, {{-0.05, 0}, {-0.05, 0}, {-0.05, 0}}};
  const verify::RunData g = run_with(sc, dir / "libb.so", faster);
  EXPECT_FALSE(g.completed);
  EXPECT_NE(g.stop_reason.find("status 22"), std::string::npos) << g.stop_reason;
}

TEST(Export, IntegralActionThroughAbi2) {
  for (const auto& [model, name] : {std::pair<std::string, std::string>{"car", "circle-on-track"}, {"sls_pm", "setpoint"}, {"sls", "stabilize"}}) {
    const verify::Scenario sc = verify::builtin_scenario(model, name);
    verify::RunOptions opt;
    opt.integral = true;
    opt.control_rate = 50.0;
    const fs::path dir = work_dir() / (model + "-integral");
    const verify::ExportResult ex = export_to(sc, dir, false, opt);
    ASSERT_EQ(compile(ex.source_path, dir / "libi.so", "-O2"), "") << model;
    EXPECT_NE(read(ex.header_path).find(ex.stem + "_integrate"), std::string::npos);
    const auto lib = std::make_shared<const verify::ExternalLibrary>((dir / "libi.so").string());
    EXPECT_TRUE(lib->stateful()) << "integral action: ABI version 2";
    opt.external = lib;
    const verify::RunData r = verify::run_scenario(sc, opt);
    const auto& a = check(r, "agreement");
    std::printf("%s/%s with integral action at 50 Hz (ABI 2): agreement %.3g over %ld samples, degradation %.3g\n",
                model.c_str(), name.c_str(), a.value, a.extra["along_run"]["samples"].get<long>(), check(r, "degradation").value);
    EXPECT_TRUE(r.completed) << r.stop_reason;
    EXPECT_TRUE(a.pass) << a.detail;
    EXPECT_LE(check(r, "degradation").value, 1e-12) << model;
    // What is left of agreement is ξ's update: the library gets dt = t_k − t_{k−1} (rounded), qsfv
    // steps ξ by T = 1/rate. With T in the library the two are the same program, bit for bit.
    if (model == "car") {
      std::string src = read(ex.source_path);
      const std::string from = "_integrate(c->xi, c->z_prev, (double)dt);";
      const std::size_t at = src.find(from);
      ASSERT_NE(at, std::string::npos);
      src.replace(at, from.size(), "_integrate(c->xi, c->z_prev, 1.0 / 50.0);");
      std::ofstream(dir / "nominal.c") << src;
      ASSERT_EQ(compile(dir / "nominal.c", dir / "libn.so", "-O2"), "");
      opt.external = std::make_shared<const verify::ExternalLibrary>((dir / "libn.so").string());
      EXPECT_EQ(check(verify::run_scenario(sc, opt), "agreement").value, 0.0);
    }
  }
}

TEST(Export, Refusals) {
  const verify::Scenario sc = verify::builtin_scenario("car", "thesis-circle");
  {
    std::ofstream f(work_dir() / "a-file");
    f << "x";
  }
  ASSERT_TRUE(fs::is_regular_file(work_dir() / "a-file"));
  EXPECT_THROW(export_to(sc, work_dir() / "a-file"), core::InputError) << "--export onto a file";
  EXPECT_THROW(export_to(sc, work_dir() / "a-file" / "sub"), core::InputError) << "--export below a file";
}

TEST(Export, SelfContained) {
  const verify::Scenario sc = verify::builtin_scenario("sls", "stabilize");
  const verify::ExportResult ex = export_to(sc, work_dir() / "self");
  const std::string src = read(ex.source_path), hdr = read(ex.header_path);
  std::istringstream lines(src + hdr);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("#include", 0) == 0) {
      EXPECT_TRUE(line == "#include <math.h>" || line == "#include \"" + ex.stem + ".h\"") << line;
    }
    if (line.rfind("static ", 0) == 0) {
      EXPECT_TRUE(line.rfind("static const ", 0) == 0 || line.find('(') != std::string::npos) << "a mutable global: " << line;
    }
    EXPECT_EQ(line.find("malloc"), std::string::npos) << line;
  }
  EXPECT_NE(src.find("model 'sls', output 'centre'"), std::string::npos);
  EXPECT_NE(src.find("gains (e_i^(rho_i)"), std::string::npos);
  EXPECT_NE(src.find("scenario: "), std::string::npos);
}

}  // namespace
