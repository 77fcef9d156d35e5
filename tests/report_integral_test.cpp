// Integral action in the result file and the report (issue 27): /z names xi_<output>, /controller
// integral_poles reads back, and the report draws the ξ figure — and none without integral action.
#include "reports/figures.hpp"
#include "reports/inputs.hpp"
#include "verify/config/scenario.hpp"
#include "verify/run/run.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <variant>

#include <unistd.h>

namespace {

verify::RunData run(const std::string& model, const std::string& scenario, const verify::RunOptions& opt) {
  return verify::run_scenario(verify::builtin_scenario(model, scenario), opt);
}

TEST(ReportIntegral, FileAndReportShowXi) {
  verify::RunOptions opt;
  opt.integral = true;
  const verify::RunData r = run("quadrotor", "stabilize", opt);
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("qsfv-integral-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  verify::write_run_h5(r, (dir / "i.h5").string());
  verify::write_run_h5(run("quadrotor", "stabilize", {}), (dir / "p.h5").string());
  const auto f = std::get<reports::RunFile>(reports::load_input((dir / "i.h5").string()));
  EXPECT_EQ(f.integral_poles, r.integral_poles);
  EXPECT_EQ(f.z.cols(), r.z.cols());
  EXPECT_EQ(f.name("/z", 0, ""), "xi_px");
  bool drawn = false;
  for (const auto& fig : reports::run_figures(f)) drawn = drawn || fig.name == "integral";
  EXPECT_TRUE(drawn);
  const auto plain = std::get<reports::RunFile>(reports::load_input((dir / "p.h5").string()));
  for (const auto& fig : reports::run_figures(plain)) EXPECT_NE(fig.name, "integral");
  std::filesystem::remove_all(dir);
}

}  // namespace
