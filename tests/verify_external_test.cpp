// External controllers (verify --controller, qsfv/external_controller.h) against the exact QSF:
//   CarClosedForm           the thesis's closed form (5.17)–(5.18) in C agrees with qsfv's QSF to
//                           rounding along the exact loop and at 1000 states around it
//   CarSignError            the same with one sign flipped in (5.18): agreement fails on γ_φ, the
//                           loop is no longer linear in z̃
//   SlsStaleGains           qsfv's QSF behind the ABI with gains from older poles: agreement and
//                           degradation fail
//   LoadErrors              missing file, not a library, missing symbols, another model: exit-2
//                           errors naming the reason
//   StatusAndNaN            a call returning status 7 or NaN from t = 2 s stops the run there,
//                           naming the status / the input, the time and the state
//   Isolated*               --isolate: the same library in a child process gives bit-identical
//                           numbers; a null-pointer write and a hang from t = 2 s stop the run at
//                           t = 2 with the reason instead of killing (or freezing) verify
#include "test_util.hpp"
#include "verify/external/external.hpp"
#include "verify/run/run.hpp"
#include "verify/config/scenario.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>

namespace {

using qsfv_test::check;

std::string example(const std::string& name) {
  const char* dir = std::getenv("QSFV_BUILD_DIR");
  return std::string(dir ? dir : "build") + "/examples/lib" + name + ".so";
}

verify::RunData with_controller(const std::string& lib, const std::string& model, const std::string& scenario,
                                verify::ExternalIsolation iso = {}) {
  verify::RunOptions opt;
  opt.external = std::make_shared<const verify::ExternalLibrary>(example(lib), iso);
  return verify::run_scenario(verify::builtin_scenario(model, scenario), opt);
}

TEST(External, CarClosedForm) {
  const verify::RunData r = with_controller("car_closed_form_example", "car", "thesis-circle");
  const auto& a = check(r, "agreement");
  std::printf("car closed form: agreement %.3g (%s)\n", a.value, a.detail.c_str());
  EXPECT_TRUE(a.pass);
  EXPECT_LT(a.value, 1e-10);
  EXPECT_GT(a.extra["along_run"]["samples"].get<long>(), 1000);
  EXPECT_EQ(a.extra["around_run"]["samples"].get<long>(), 1000);
  EXPECT_LT(check(r, "degradation").value, 1e-6);
  EXPECT_NE(r.controller.find("car (5.17)-(5.18) by hand"), std::string::npos);
}

TEST(External, CarSignError) {
  const verify::RunData r = with_controller("car_sign_error_faulty_example", "car", "thesis-circle");
  const auto& a = check(r, "agreement");
  std::printf("car with a sign error: agreement %.3g (%s)\n", a.value, a.detail.c_str());
  EXPECT_FALSE(a.pass);
  EXPECT_GT(a.value, 1e-3);
  EXPECT_EQ(a.extra["worst_input"].get<int>(), 1);  // γ_φ
  EXPECT_NE(a.detail.find("x = ["), std::string::npos);
  EXPECT_FALSE(check(r, "linearity").pass);
}

TEST(External, SlsStaleGains) {
  const verify::RunData r = with_controller("sls_stale_gains_faulty_example", "sls", "stabilize");
  const auto& a = check(r, "agreement");
  std::printf("sls with stale gains: agreement %.3g, degradation %.3g\n", a.value, check(r, "degradation").value);
  EXPECT_FALSE(a.pass);
  EXPECT_GT(a.value, 1e-3);
  EXPECT_GT(check(r, "degradation").value, 1e-3);
  EXPECT_FALSE(r.pass);
}

TEST(External, LoadErrors) {
  EXPECT_CONTAINS(qsfv_test::input_error([] { verify::ExternalLibrary("/nonexistent/libx.so"); }), "No such file");
  const std::string txt = (std::filesystem::temp_directory_path() / "qsfv-not-a-library.so").string();
  std::ofstream(txt) << "not ELF";
  EXPECT_CONTAINS(qsfv_test::input_error([&] { verify::ExternalLibrary{txt}; }), "cannot load it as a shared library");
  EXPECT_CONTAINS(qsfv_test::input_error([] { verify::ExternalLibrary("/lib/x86_64-linux-gnu/libm.so.6"); }),
                  "missing symbol qsfv_controller_info");
  EXPECT_CONTAINS(qsfv_test::input_error([] { with_controller("car_closed_form_example", "sls", "stabilize"); }),
                  "a controller for model 'car', not 'sls'");
}

/// A run stopped by the planted fault at t = 2 s: stopped near t = 2 with `what` in the reason,
/// and the agreement check failed with the same reason.
void expect_stopped_at_2s(const verify::RunData& r, const std::string& what) {
  std::printf("stop: %s\n", r.stop_reason.c_str());
  EXPECT_FALSE(r.completed);
  EXPECT_CONTAINS(r.stop_reason, what);
  EXPECT_CONTAINS(r.stop_reason, "at t = 2");
  EXPECT_CONTAINS(r.stop_reason, "x = [");
  EXPECT_NEAR(r.t.back(), 2.0, 0.1 + 1e-9);  // the last recorded sample (10 Hz) before the fault
  const auto& a = check(r, "agreement");
  EXPECT_FALSE(a.pass);
  EXPECT_CONTAINS(a.detail, what);
  EXPECT_FALSE(r.pass);
}

TEST(External, StatusAndNaN) {
  expect_stopped_at_2s(with_controller("car_status_faulty_example", "car", "thesis-circle"), "returned status 7");
  expect_stopped_at_2s(with_controller("car_nan_faulty_example", "car", "thesis-circle"), "returned u[0] = nan");
}

TEST(External, IsolatedAgreesBitForBit) {
  const verify::RunData in = with_controller("car_closed_form_example", "car", "thesis-circle");
  const verify::RunData iso = with_controller("car_closed_form_example", "car", "thesis-circle", {true, 10.0});
  EXPECT_EQ(check(iso, "agreement").value, check(in, "agreement").value);
  EXPECT_TRUE(check(iso, "agreement").pass);
  ASSERT_EQ(iso.u.rows(), in.u.rows());
  EXPECT_EQ((iso.u - in.u).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_CONTAINS(iso.controller, ", isolated");
}

TEST(External, IsolatedCrashIsReported) {
  // In-process this library would kill the test binary at t = 2 s; isolated, the child dies.
  const verify::RunData r = with_controller("car_crash_faulty_example", "car", "thesis-circle", {true, 10.0});
  expect_stopped_at_2s(r, "external controller (isolated) ");
  // A SIGSEGV, or under AddressSanitizer its report and exit 1: either way named.
  EXPECT_TRUE(r.stop_reason.find("crashed: signal 11") != std::string::npos ||
              r.stop_reason.find("ended unexpectedly (exit 1)") != std::string::npos)
      << r.stop_reason;
  // Before t = 2 s the child served the same numbers as the closed form.
  const verify::RunData ok = with_controller("car_closed_form_example", "car", "thesis-circle");
  const Eigen::Index k = r.u.rows() - 2;
  EXPECT_EQ((r.u.topRows(k) - ok.u.topRows(k)).cwiseAbs().maxCoeff(), 0.0);
}

TEST(External, IsolatedHangIsKilled) {
  const verify::RunData r = with_controller("car_hang_faulty_example", "car", "thesis-circle", {true, 0.25});
  expect_stopped_at_2s(r, "did not return within 0.25 s (killed)");
}

TEST(External, IsolatedLoadErrors) {
  EXPECT_CONTAINS(qsfv_test::input_error([] { verify::ExternalLibrary("/lib/x86_64-linux-gnu/libm.so.6", {true, 5.0}); }),
                  "missing symbol qsfv_controller_info");
  EXPECT_CONTAINS(qsfv_test::input_error([] { with_controller("car_closed_form_example", "sls", "stabilize", {true, 5.0}); }),
                  "a controller for model 'car', not 'sls'");
}

}  // namespace
