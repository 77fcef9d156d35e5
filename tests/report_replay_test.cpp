// The report of a replayed log (verify --replay LOG writes the log as a qsfv-run/2 file with
// /u_qsf): figures `replay_inputs` (u_log and u_QSF per input) and `replay_difference`
// (u_log − u_QSF), whose data are the file's numbers; a verify run has neither.
#include "reports/report.hpp"
#include "test_util.hpp"
#include "verify/replay/replay.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

namespace {

namespace fs = std::filesystem;

/// Column `c` of a figure's .dat table ('#' header line skipped).
std::vector<double> dat_column(const fs::path& p, std::size_t c) {
  std::ifstream in(p);
  std::string line;
  std::vector<double> v;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream row(line);
    double x = 0;
    for (std::size_t i = 0; i <= c && row >> x; ++i) {
    }
    v.push_back(x);
  }
  return v;
}

TEST(ReportReplay, FiguresOfTheLoggedAgainstTheExactInput) {
  const qsfv_test::TempDir dir;
  const auto sc = verify::builtin_scenario("car", "thesis-circle");
  const verify::ReplayResult r = verify::replay_log(sc, QSFV_SOURCE_DIR "/examples/car-sign-error-log.csv", {});
  const std::string h5 = dir / "car-replay.h5";
  verify::write_run_h5(r.run, h5);
  reports::Options o;
  o.inputs = {h5};
  o.out_dir = dir / "report";
  std::ostringstream out, err;
  ASSERT_EQ(reports::run(o, out, err), 0) << err.str();
  const fs::path figs = fs::path(o.out_dir) / "car-thesis-circle";
  for (const char* f : {"replay_inputs.png", "replay_inputs.gp", "replay_difference.png", "replay_difference.gp"})
    EXPECT_TRUE(fs::exists(figs / f)) << f;
  // Column 1 + 2i: u_log of input i, 2 + 2i: u_QSF; the difference figure's column 1 + i is their difference.
  const auto glog = dat_column(figs / "replay_inputs.dat", 3), gqsf = dat_column(figs / "replay_inputs.dat", 4);
  const auto gdiff = dat_column(figs / "replay_difference.dat", 2);
  ASSERT_EQ(glog.size(), 401u);
  ASSERT_EQ(gdiff.size(), 401u);
  double worst = 0, largest = 0;
  for (std::size_t k = 0; k < glog.size(); ++k) {
    worst = std::max(worst, std::abs(gdiff[k] - (glog[k] - gqsf[k])));
    largest = std::max(largest, std::abs(gdiff[k]));
    EXPECT_NEAR(glog[k], r.run.u(static_cast<Eigen::Index>(k), 1), 1e-9 * (1 + std::abs(glog[k])));
  }
  EXPECT_LT(worst, 1e-9);
  EXPECT_GT(largest, 1e-3);  // the faulty controller's γ_φ differs visibly
  const std::string md = qsfv_test::slurp(fs::path(o.out_dir) / "index.md");
  EXPECT_CONTAINS(md, "Logged input against the exact QSF");
  // A verify run of the same scenario draws neither figure.
  const std::string run_h5 = dir / "car-run.h5";
  verify::write_run_h5(verify::run_scenario(sc, {}), run_h5);
  o.inputs = {run_h5};
  o.out_dir = dir / "report-run";
  ASSERT_EQ(reports::run(o, out, err), 0) << err.str();
  EXPECT_FALSE(fs::exists(fs::path(o.out_dir) / "car-thesis-circle" / "replay_inputs.png"));
}

}  // namespace
