// Replaying logs (verify --replay LOG) against the exact QSF:
//   ExampleLogIsWhatQsfvWrites   examples/car-sign-error-log.csv is the car closed loop driven
//                                by the faulty example controller (one sign flipped in (5.18)),
//                                every 10th sample: regenerated here and compared number for number
//                                (QSFV_WRITE_EXAMPLE_LOG=PATH writes it)
//   ExampleLogFails              its replay fails `agreement` on γ_φ
//   ExactRunReplaysClean         a log of qsfv's own exact loop agrees to rounding (CSV and HDF5)
//   BadLogs                      header, numbers, time order, size: exit-2 errors naming line and column
#include "test_util.hpp"
#include "verify/external/external.hpp"
#include "verify/replay/replay.hpp"
#include "verify/config/scenario.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>

namespace {

namespace fs = std::filesystem;
using qsfv_test::input_error;

const std::string kExampleLog = QSFV_SOURCE_DIR "/examples/car-sign-error-log.csv";

std::string csv_of(const verify::RunData& r, int every) {
  std::string s = "t,y1,y2,theta,phi,v,gamma_phi\n";
  char buf[64];
  for (Eigen::Index k = 0; k < r.x.rows(); k += every) {
    std::snprintf(buf, sizeof buf, "%.17g", r.t[static_cast<std::size_t>(k)]);
    s += buf;
    for (Eigen::Index j = 0; j < r.x.cols(); ++j) std::snprintf(buf, sizeof buf, ",%.17g", r.x(k, j)), s += buf;
    for (Eigen::Index j = 0; j < r.u.cols(); ++j) std::snprintf(buf, sizeof buf, ",%.17g", r.u(k, j)), s += buf;
    s += "\n";
  }
  return s;
}

verify::RunData faulty_car_run() {
  verify::RunOptions opt;
  const char* dir = std::getenv("QSFV_BUILD_DIR");
  opt.external = std::make_shared<const verify::ExternalLibrary>(std::string(dir ? dir : "build") +
                                                                 "/examples/libcar_sign_error_faulty_example.so");
  return verify::run_scenario(verify::builtin_scenario("car", "thesis-circle"), opt);
}

fs::path temp(const std::string& name) { return fs::temp_directory_path() / ("qsfv-replay-" + std::to_string(::getpid()) + "-" + name); }

TEST(Replay, ExampleLogIsWhatQsfvWrites) {
  const std::string csv = csv_of(faulty_car_run(), 10);
  if (const char* out = std::getenv("QSFV_WRITE_EXAMPLE_LOG")) std::ofstream(out) << csv;
  // Number for number (to 1e−9: another libm may round sin/cos differently in the last bit).
  const fs::path now = temp("now.csv");
  std::ofstream(now) << csv;
  const std::vector<std::string> xs{"y1", "y2", "theta", "phi"}, us{"v", "gamma_phi"};
  const verify::FlightLog a = verify::load_flight_log(kExampleLog, xs, us), b = verify::load_flight_log(now.string(), xs, us);
  fs::remove(now);
  ASSERT_EQ(a.t.size(), 401u);
  ASSERT_EQ(a.t.size(), b.t.size());
  const double dx = (a.x - b.x).cwiseAbs().maxCoeff() / (1.0 + b.x.cwiseAbs().maxCoeff());
  const double du = (a.u - b.u).cwiseAbs().maxCoeff() / (1.0 + b.u.cwiseAbs().maxCoeff());
  EXPECT_LT(dx, 1e-9);
  EXPECT_LT(du, 1e-9);
}

TEST(Replay, ExampleLogFails) {
  const auto r = verify::replay_log(verify::builtin_scenario("car", "thesis-circle"), kExampleLog, {});
  EXPECT_EQ(r.samples, 401);
  const auto& a = r.checks.at(0);
  std::printf("example log: %s = %.3g (%s)\n", a.name.c_str(), a.value, a.detail.c_str());
  EXPECT_EQ(a.name, "agreement");
  EXPECT_FALSE(a.pass);
  EXPECT_GT(a.value, 1e-3);
  EXPECT_EQ(a.extra["worst_input"].get<int>(), 1);  // γ_φ
  EXPECT_LT(a.extra["max_rel"][0].get<double>(), 1e-12);  // v is right: (5.17) has no typo
  EXPECT_FALSE(r.pass);
}

TEST(Replay, ExactRunReplaysClean) {
  const auto sc = verify::builtin_scenario("car", "thesis-circle");
  const verify::RunData exact = verify::run_scenario(sc, {});
  const fs::path csv = temp("exact.csv");
  std::ofstream(csv) << csv_of(exact, 1);
  const auto r = verify::replay_log(sc, csv.string(), {});
  std::printf("exact loop replayed: agreement %.3g over %ld samples\n", r.checks[0].value, r.samples);
  EXPECT_TRUE(r.checks[0].pass);
  EXPECT_LT(r.checks[0].value, 1e-12);
  EXPECT_EQ(r.samples, static_cast<long>(exact.t.size()));
  fs::remove(csv);
  // The same from an HDF5 file (verify's own qsfv-run/1 of the SLS).
  const auto sls = verify::builtin_scenario("sls", "stabilize");
  const fs::path h5 = temp("sls.h5");
  verify::write_run_h5(verify::run_scenario(sls, {}), h5.string());
  const auto rh = verify::replay_log(sls, h5.string(), {});
  EXPECT_LT(rh.checks[0].value, 1e-12);
  EXPECT_TRUE(rh.pass) << rh.checks[1].detail;
  fs::remove(h5);
}

// Planted defect: one sample of an exact log moved to φ = π/2, where the car's QSF is singular
// (tan φ). That sample has no margin: `margins` fails with 0 there, while the clean log passes it.
TEST(Replay, ASampleOutsideTheDomainFailsMargins) {
  const auto sc = verify::builtin_scenario("car", "thesis-circle");
  verify::RunData exact = verify::run_scenario(sc, {});
  const auto margins_of = [&](const verify::RunData& run, const std::string& name) {
    const fs::path csv = temp(name);
    std::ofstream(csv) << csv_of(run, 10);
    const auto r = verify::replay_log(sc, csv.string(), {});
    fs::remove(csv);
    return std::make_pair(r.not_evaluable, r.checks.at(2));
  };
  const auto [clean_ne, clean] = margins_of(exact, "clean.csv");
  EXPECT_EQ(clean_ne, 0);
  EXPECT_EQ(clean.name, "margins");
  EXPECT_TRUE(clean.pass) << clean.detail;
  EXPECT_GT(clean.value, 1.0);
  exact.x(200, 3) = M_PI / 2;  // phi
  const auto [bad_ne, bad] = margins_of(exact, "bad.csv");
  EXPECT_EQ(bad_ne, 1);
  EXPECT_FALSE(bad.pass) << bad.detail;
  EXPECT_EQ(bad.value, 0.0);
}

TEST(Replay, BadLogs) {
  const auto sc = verify::builtin_scenario("car", "thesis-circle");
  auto bad = [&](const std::string& text) {
    const fs::path p = temp("bad.csv");
    std::ofstream(p) << text;
    return input_error([&] { verify::replay_log(sc, p.string(), {}); });
  };
  EXPECT_CONTAINS(bad("t,y1,y2,heading,phi,v,gamma_phi\n0,0,0,0,0,1,0\n"),
                  "line 1: no column 'theta' for state theta; the header has: 't', 'y1', 'y2', 'heading', 'phi', 'v', 'gamma_phi' "
                  "(map one: --columns NAME=COLUMN)");
  EXPECT_CONTAINS(bad("t,y1,y2,theta,phi,v\n"), "line 1: no column 'gamma_phi' for input gamma_phi");
  EXPECT_CONTAINS(bad("t,x1,x2,x3,x4,u1,u2\n0,0,0,0,0,1,zero\n"), "line 2, column 7 ('u2'): not a finite number: 'zero'");
  EXPECT_CONTAINS(bad("t,x1,x2,x3,x4,u1,u2\n1,0,0,0,0,1,0\n1,0,0,0,0,1,0\n"), "line 3: t = 1 does not increase");
  EXPECT_CONTAINS(bad("t,x1,x2,x3,x4,u1,u2\n0,0,0,0,0,1\n"), "line 2: expected 7 numbers, got 6");
  EXPECT_CONTAINS(bad("t,x1,x2,x3,x4,u1,u2\n"), "no samples after the header");
  EXPECT_CONTAINS(bad("t,x1,x2,x3,x4,u1,u2\n0,0,0,0,0,1,inf\n"), "not a finite number: 'inf'");
  EXPECT_CONTAINS(input_error([&] { verify::replay_log(sc, "/nonexistent.csv", {}); }), "cannot open file: No such file or directory");
  const fs::path txt = temp("log.txt");
  std::ofstream(txt) << "t\n";
  EXPECT_CONTAINS(input_error([&] { verify::replay_log(sc, txt.string(), {}); }), "a log is .csv, .h5/.hdf5 or a directory of per-topic CSVs");
}

}  // namespace
