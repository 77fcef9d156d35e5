// The `domain` command: exit codes (0 done, 1 check failed, 2 bad input), the files it writes,
// `trajectory` on a synthetic qsfv-run/1 file with known closest approaches, and options a
// subcommand would ignore refused (exit 2, nothing written).
#include "test_util.hpp"
#include "domain/trajectory.hpp"
#include "domain/space.hpp"
#include "core/h5io.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <utility>
#include <string>
#include <sys/wait.h>

namespace {

std::string domain_exe() {
  const char* dir = std::getenv("QSFV_BUILD_DIR");
  return std::string(dir ? dir : ".") + "/domain";
}

int run(const std::string& args) {
  const std::string cmd = domain_exe() + " " + args + " > /dev/null 2>&1";
  return qsfv_test::shell(cmd);
}

/// Exit code and stderr of `domain ARGS`.
std::pair<int, std::string> run_err(const std::string& args, const std::string& dir) {
  const std::string err = dir + "/stderr.txt";
  const std::string cmd = domain_exe() + " " + args + " > /dev/null 2>'" + err + "'";
  const int rc = qsfv_test::shell(cmd);
  std::ifstream in(err);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return {rc, text};
}

std::string tmp(const std::string& name) {
  const std::string d = testing::TempDir() + "/domain_cli_test/" + name;
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

/// A run file: t ∈ [0, 10], cos_phi = 1 − 0.05 t (crosses its threshold 0.1 at t = 18, i.e. never),
/// thrust = 5 + 4 cos(t) (closest 1 at t = π), and optionally a margin that dips below threshold.
void write_run(const std::string& path, bool dip) {
  core::h5::Writer w(path);
  w.attr("/", "format", "qsfv-run/1");
  w.attr("/", "model", "sls");
  w.attr("/", "scenario", "synthetic");
  w.attr("/", "output", "centre");
  w.attr("/params", "m_Q", 1.6);
  std::vector<double> t, x, a, b, c;
  for (int k = 0; k <= 1000; ++k) {
    const double tk = 0.01 * k;
    t.push_back(tk);
    for (int i = 0; i < 16; ++i) x.push_back(i == 5 ? 0.1 * tk : 0.0);
    a.push_back(1 - 0.05 * tk);
    b.push_back(5 + 4 * std::cos(tk));
    c.push_back(dip ? 1.0 - 0.95 * std::exp(-(tk - 7) * (tk - 7)) : 1.0);
  }
  w.dataset("/t", std::span<const double>(t));
  w.dataset("/x", t.size(), 16, std::span<const double>(x));
  w.dataset("/margins/cos_phi", std::span<const double>(a));
  w.dataset("/margins/thrust", std::span<const double>(b));
  w.dataset("/margins/sigma_min", std::span<const double>(c));
  w.attr("/margins", "threshold_cos_phi", 0.1);
  w.attr("/margins", "threshold_thrust", 0.1);
  w.attr("/margins", "threshold_sigma_min", 0.1);
  w.commit();
}

TEST(DomainCli, BadInputExitsWithTwo) {
  const std::string d = tmp("bad");
  EXPECT_EQ(run("--model sls slice --x nonsense --out " + d), 2);
  EXPECT_EQ(run("--model sls slice --resolution 1 --out " + d), 2);
  EXPECT_EQ(run("--model sls slice --x-range 1:1 --out " + d), 2);
  EXPECT_EQ(run("--model sls slice --x-range 2:-2 --out " + d), 2);
  EXPECT_EQ(run("--model sls slice --set phi=abc --out " + d), 2);
  EXPECT_EQ(run("--model sls check --box alpha=1:1 --out " + d), 2);
  EXPECT_EQ(run("--model sls check --box nonsense=0:1 --out " + d), 2);
  EXPECT_EQ(run("--model boat slice --out " + d), 2);
  EXPECT_EQ(run("--model sls --param m_Q=-1 slice --out " + d), 2);
  EXPECT_EQ(run("--model sls trajectory " + d + "/missing.h5 --out " + d), 2);
  EXPECT_EQ(run("--model sls --no-such-option slice"), 2);
  EXPECT_TRUE(std::filesystem::is_empty(d)) << "bad input must leave nothing behind";
  EXPECT_EQ(run("--help"), 0);
}

TEST(DomainCli, SliceAndCheckExitCodes) {
  const std::string d = tmp("ok");
  EXPECT_EQ(run("--model car slice --resolution 8 --no-plot --out " + d), 0);
  EXPECT_TRUE(std::filesystem::exists(d + "/car-slice-theta-delta1.h5"));
  EXPECT_TRUE(std::filesystem::exists(d + "/car-slice-theta-delta1.json"));
  EXPECT_EQ(run("--model car check --samples 10 --starts 2 --global-evals 300 --local-evals 100 --out " + d), 0);
  EXPECT_TRUE(std::filesystem::exists(d + "/car-check.h5"));
  // The load-point output with a massive rod: its own list (ū, cos φ, cos θ, the load surface)
  // is sound → exit 0; the thesis list lacks the load surface, and the search finds a witness
  // on it → exit 1.
  EXPECT_EQ(run("--model sls --output load check --samples 10 --no-search --out " + d), 0);
  EXPECT_TRUE(std::filesystem::exists(d + "/sls-load-check.json"));
  EXPECT_EQ(run("--model sls --output load check --conditions thesis --samples 10 --starts 8 --out " + d), 1);
  EXPECT_TRUE(std::filesystem::exists(d + "/sls-load-check-thesis.json"));
}

TEST(DomainTrajectory, ClosestApproachAndExitCode) {
  const std::string d = tmp("traj");
  write_run(d + "/run.h5", false);
  const auto r = domain::analyse_trajectory(d + "/run.h5");
  // Exactly the file's indicators: trajectory adds none of its own (verify records every
  // indicator of the model's trait, cos α included for the SLS).
  ASSERT_EQ(r.margins.size(), 3u);
  EXPECT_TRUE(r.pass);
  const auto& thrust = r.margins[1];
  EXPECT_EQ(thrust.name, "thrust");
  EXPECT_NEAR(thrust.t_min, M_PI, 0.006);
  EXPECT_NEAR(thrust.min_ratio, 10.0, 1e-3);
  EXPECT_NEAR(r.margins[0].min_ratio, 5.0, 1e-12);  // cos_phi: 0.5 / 0.1 at t = 10
  EXPECT_EQ(r.margins[r.closest].name, "cos_phi");
  EXPECT_EQ(run("trajectory " + d + "/run.h5 --no-plot --out " + d), 0);
  core::h5::Reader f(d + "/run-margins.h5");
  EXPECT_EQ(f.attr_string("/", "format"), "qsfv-domain/1");
  EXPECT_EQ(f.attr_string("/", "mode"), "trajectory");
  EXPECT_EQ(f.attr_string("/closest", "indicator"), "cos_phi");
  EXPECT_EQ(f.shape("/closest/x"), (std::vector<std::size_t>{16}));

  write_run(d + "/dip.h5", true);
  const auto r2 = domain::analyse_trajectory(d + "/dip.h5");
  EXPECT_FALSE(r2.pass);
  EXPECT_EQ(r2.margins[r2.closest].name, "sigma_min");
  EXPECT_NEAR(r2.margins[r2.closest].t_min, 7.0, 1e-9);
  EXPECT_NEAR(r2.margins[r2.closest].min_ratio, 0.5, 1e-9);
  EXPECT_EQ(run("trajectory " + d + "/dip.h5 --out " + d), 1);

  // Not a run file.
  {
    core::h5::Writer w(d + "/other.h5");
    w.attr("/", "format", "something-else/1");
    w.commit();
  }
  EXPECT_THROW(domain::analyse_trajectory(d + "/other.h5"), domain::InputError);
  EXPECT_EQ(run("trajectory " + d + "/other.h5 --out " + d), 2);
}

TEST(DomainCli, IgnoredOptionsAreErrors) {
  const std::string d = tmp("ignored");
  write_run(d + "/run.h5", false);
  auto refused = [&](const std::string& args, const std::string& why) {
    const auto [rc, err] = run_err(args + " --out " + d + "/out", d);
    EXPECT_EQ(rc, 2) << args;
    EXPECT_NE(err.find(why), std::string::npos) << args << ": " << err;
    EXPECT_FALSE(std::filesystem::exists(d + "/out")) << args << " wrote its output directory";
  };
  refused("--model car", "give a subcommand: slice, check or trajectory");
  refused("--model car trajectory " + d + "/run.h5", "--model: trajectory takes the model, output and parameters from the run file");
  refused("--param m_Q=2 trajectory " + d + "/run.h5", "--param: trajectory takes");
  refused("--output load trajectory " + d + "/run.h5", "--output: trajectory takes");
  refused("--seed 3 trajectory " + d + "/run.h5", "--seed: trajectory takes");
  refused("--model car --seed 3 slice --resolution 4", "--seed: only check draws random states");
  // The same without the ignored option runs (the refusal is about the option, not the file).
  EXPECT_EQ(run("trajectory " + d + "/run.h5 --no-plot --out " + d + "/ok"), 0);
}

}  // namespace
