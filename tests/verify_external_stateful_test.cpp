// External controllers with state (qsfv/external_controller.h, ABI version 2: init, reset, step,
// destroy with a context):
//   IntegralCarAgreesInProcessAndIsolated  the car's integral-action QSF by hand in C, its ξ in the
//                                          library's context, agrees with qsfv's sampled integral
//                                          action at every control sample, over a sweep of rates
//                                          and both car scenarios; --isolate gives the same numbers
//   ResetBetweenRuns                       a context serves the next run after reset: the second run
//                                          repeats the first bit for bit; the planted stale reset
//                                          (ξ kept) passes its first run and fails the second
//   Refusals                               the continuous loop and ABI-1 libraries with integral
//                                          action are exit-2 errors saying why
//   FailingReset                           a reset that returns a status (in-process) or crashes
//                                          (--isolate) stops the run at t = 0 with the reason and
//                                          fails agreement — not an internal error
#include "test_util.hpp"
#include "verify/external/external.hpp"
#include "verify/run/run.hpp"
#include "verify/config/scenario.hpp"

#include <gtest/gtest.h>

#include <cstdlib>

namespace {

using qsfv_test::check;
using qsfv_test::input_error;

std::string example(const std::string& name) {
  const char* dir = std::getenv("QSFV_BUILD_DIR");
  return std::string(dir ? dir : "build") + "/examples/lib" + name + ".so";
}

verify::RunOptions sampled(std::shared_ptr<const verify::ExternalLibrary> lib, double rate) {
  verify::RunOptions opt;
  opt.external = std::move(lib);
  opt.integral = true;
  opt.control_rate = rate;
  return opt;
}

TEST(ExternalStateful, IntegralCarAgreesInProcessAndIsolated) {
  const auto lib = std::make_shared<const verify::ExternalLibrary>(example("car_integral_example"));
  EXPECT_TRUE(lib->stateful());
  EXPECT_NE(lib->describe().find("stateful (ABI 2)"), std::string::npos);
  for (const char* scenario : {"circle-on-track", "thesis-circle"})
    for (double rate : {10.0, 50.0, 200.0}) {
      const verify::RunData r = verify::run_scenario(verify::builtin_scenario("car", scenario), sampled(lib, rate));
      const auto& a = check(r, "agreement");
      std::printf("car/%s, integral action at %g Hz: agreement %.3g over %ld samples, degradation %.3g\n", scenario, rate, a.value,
                  a.extra["along_run"]["samples"].get<long>(), check(r, "degradation").value);
      EXPECT_TRUE(a.pass) << a.detail;
      EXPECT_LT(a.value, 1e-8);
      EXPECT_EQ(a.extra["along_run"]["samples"].get<long>(), r.control_samples);
      EXPECT_LT(check(r, "degradation").value, 1e-9);
    }
  verify::ExternalIsolation iso;
  iso.isolate = true;
  const auto child = std::make_shared<const verify::ExternalLibrary>(example("car_integral_example"), iso);
  const auto sc = verify::builtin_scenario("car", "circle-on-track");
  const verify::RunData a = verify::run_scenario(sc, sampled(lib, 50)), b = verify::run_scenario(sc, sampled(child, 50));
  ASSERT_EQ(a.u.rows(), b.u.rows());
  EXPECT_EQ((a.u - b.u).cwiseAbs().maxCoeff(), 0.0);  // the same library in a child: the same numbers
  EXPECT_TRUE(check(b, "agreement").pass);
}

TEST(ExternalStateful, ResetBetweenRuns) {
  const auto sc = verify::builtin_scenario("car", "circle-on-track");
  const auto good = std::make_shared<const verify::ExternalLibrary>(example("car_integral_example"));
  const verify::RunData g1 = verify::run_scenario(sc, sampled(good, 50)), g2 = verify::run_scenario(sc, sampled(good, 50));
  EXPECT_EQ((g1.u - g2.u).cwiseAbs().maxCoeff(), 0.0);  // the reused context was reset
  const auto stale = std::make_shared<const verify::ExternalLibrary>(example("car_stale_reset_faulty_example"));
  const verify::RunData s1 = verify::run_scenario(sc, sampled(stale, 50)), s2 = verify::run_scenario(sc, sampled(stale, 50));
  const auto &a1 = check(s1, "agreement"), &a2 = check(s2, "agreement");
  std::printf("stale reset: first run agreement %.3g, second run %.3g (%s)\n", a1.value, a2.value, a2.detail.c_str());
  EXPECT_TRUE(a1.pass);  // a fresh context: nothing to forget yet
  EXPECT_FALSE(a2.pass);
  EXPECT_GT(a2.value, 1e-3);
  // Wrong from the first sample on (the first run's ξ), where the fresh context was right.
  const auto first_rel = [](const verify::RunData& r) { return std::abs(r.compared.ue[1] - r.compared.uq[1]) / std::abs(r.compared.uq[1]); };
  std::printf("first sample, gamma_phi: relative difference %.3g (fresh context) and %.3g (stale)\n", first_rel(s1), first_rel(s2));
  EXPECT_LT(first_rel(s1), 1e-12);
  EXPECT_GT(first_rel(s2), 1e-6);
}

TEST(ExternalStateful, Refusals) {
  const auto lib = std::make_shared<const verify::ExternalLibrary>(example("car_integral_example"));
  verify::RunOptions continuous;
  continuous.external = lib;
  continuous.integral = true;
  EXPECT_CONTAINS(input_error([&] { verify::run_scenario(verify::builtin_scenario("car", "circle-on-track"), continuous); }),
                  "a stateful controller (ABI version 2) runs in the sampled loop, one step per control sample: give --control-rate HZ");
  const auto v1 = std::make_shared<const verify::ExternalLibrary>(example("car_closed_form_example"));
  EXPECT_FALSE(v1->stateful());
  EXPECT_CONTAINS(input_error([&] { verify::run_scenario(verify::builtin_scenario("car", "circle-on-track"), sampled(v1, 50)); }),
                  "this library is static (ABI version 1: no controller state), so integral action");
  // init refuses gains of the wrong size (no integral action: 4, not the augmented 6): exit 2.
  verify::RunOptions plain = sampled(lib, 50);
  plain.integral = false;
  EXPECT_CONTAINS(input_error([&] { verify::run_scenario(verify::builtin_scenario("car", "circle-on-track"), plain); }),
                  "qsfv_controller_init returned status 2 (given np = 1 parameters, ng = 4 gains, no integral action)");
}

TEST(ExternalStateful, FailingReset) {
  const char* dir = std::getenv("QSFV_BUILD_DIR");
  const std::string tests = std::string(dir ? dir : "build") + "/tests/lib";
  const auto sc = verify::builtin_scenario("car", "circle-on-track");
  const auto fail = std::make_shared<const verify::ExternalLibrary>(tests + "hostile_reset_fail.so");
  const verify::RunData r = verify::run_scenario(sc, sampled(fail, 50));
  EXPECT_FALSE(r.completed);
  EXPECT_CONTAINS(r.stop_reason, "qsfv_controller_reset failed: external controller: qsfv_controller_reset returned status 5");
  EXPECT_FALSE(check(r, "agreement").pass);
  verify::ExternalIsolation iso;
  iso.isolate = true;
  iso.call_timeout = 5;
  const auto crash = std::make_shared<const verify::ExternalLibrary>(tests + "hostile_reset_crash.so", iso);
  const verify::RunData c = verify::run_scenario(sc, sampled(crash, 50));
  EXPECT_FALSE(c.completed);
  // SIGSEGV, or exit 1 where a sanitizer in the child reports the crash and exits.
  EXPECT_CONTAINS(c.stop_reason, "qsfv_controller_reset failed: external controller (isolated) ");
  EXPECT_TRUE(c.stop_reason.find("crashed: signal 11") != std::string::npos ||
              c.stop_reason.find("ended unexpectedly (exit 1)") != std::string::npos)
      << c.stop_reason;
  EXPECT_FALSE(check(c, "agreement").pass);
}

}  // namespace
