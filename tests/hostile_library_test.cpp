// tests/hostile_library_test.cpp — controller libraries that misbehave, MPI ranks, reruns that
// fail: the fault half of the hostile-input suite (the input table is tests/hostile_input_test.cpp).
//
// The libraries are built from tests/hostile_libs/hostile_controller.c (build/tests/libhostile_*.so):
// the car's closed-form QSF with one planted behaviour each. Every test runs the built `verify` in
// a fresh directory with a deadline and asserts the exit code, a message fragment and what is left
// on disk.
#include "hostile_util.hpp"
#include "test_util.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

using namespace qsfv_hostile;

std::string lib(const std::string& name) {
  return fs::absolute(fs::path(build_dir()) / "tests" / ("libhostile_" + name + ".so")).string();
}

/// verify on the 2 s car scenario with the library `name` and `extra` options, --out {S}/out.
Result verify_with(const Sandbox& sb, const std::string& name, std::vector<std::string> extra = {}, double timeout = 60,
                   const WhileRunning& during = {}) {
  sb.write("s.json", short_car());
  std::vector<std::string> args = {"--model", "car", "--scenario", (sb.path() / "s.json").string(), "--controller",
                                   lib(name),  "--out",   (sb.path() / "out").string()};
  args.insert(args.end(), extra.begin(), extra.end());
  return run("verify", args, sb.path(), timeout, 0, true, during);
}

/// The result files of a run in {S}/out (no temporaries).
std::vector<std::string> results(const Sandbox& sb) {
  std::vector<std::string> v;
  for (const auto& e : entries(sb.path() / "out"))
    if (e.find(".tmp") == std::string::npos) v.push_back(e);
  return v;
}

nlohmann::json summary_of(const Sandbox& sb) {
  for (const auto& e : results(sb))
    if (e.size() > 5 && e.substr(e.size() - 5) == ".json") return nlohmann::json::parse(slurp(sb.path() / "out" / e));
  return {};
}

// ---- 3. exit() inside the library is never a pass ----

TEST(LibraryExit, ExitZeroInEvalIsExitThreeWithAMessage) {
  for (const char* name : {"exit0_eval", "exit1_eval"}) {
    SCOPED_TRACE(name);
    const Sandbox sb;
    const Result r = verify_with(sb, name);
    EXPECT_EQ(r.code, 3) << r.err;
    EXPECT_CONTAINS(r.err, "the controller library ended the process (exit() while calling");
    EXPECT_CONTAINS(r.err, "t = 0.5");
    EXPECT_CONTAINS(r.err, "--isolate");
    EXPECT_TRUE(entries(sb.path() / "out").empty()) << joined(entries(sb.path() / "out"));
  }
}

TEST(LibraryExit, IsolatedExitStopsTheRunWithResults) {
  const Sandbox sb;
  const Result r = verify_with(sb, "exit0_eval", {"--isolate"});
  EXPECT_EQ(r.code, 1) << r.err;
  const auto j = summary_of(sb);
  ASSERT_FALSE(j.empty()) << joined(entries(sb.path() / "out"));
  EXPECT_FALSE(j["completed"].get<bool>());
  EXPECT_CONTAINS(j["stop_reason"].get<std::string>(), "ended unexpectedly (exit 0)");
}

TEST(LibraryExit, ExitInAConstructorIsRefusedWhileLoading) {
  const Sandbox sb;
  const Result r = verify_with(sb, "exit0_ctor");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_CONTAINS(r.err, "ended the process while loading (exit() in a constructor of the library)");
  EXPECT_TRUE(entries(sb.path() / "out").empty());
}

// ---- 12. A truncated library is named, not a SIGBUS ----

TEST(LibraryFile, TruncatedLibraryIsExitTwoWithoutIsolate) {
  const Sandbox sb;
  const std::string good = fs::absolute(fs::path(build_dir()) / "examples" / "libcar_closed_form_example.so").string();
  const std::string bytes = slurp(good);
  ASSERT_GT(bytes.size(), 8000u);
  for (const std::size_t keep : {bytes.size() / 2, std::size_t{6000}, std::size_t{64}}) {
    SCOPED_TRACE(keep);
    const fs::path cut = sb.path() / "libcut.so";
    std::ofstream(cut, std::ios::binary) << bytes.substr(0, keep);
    sb.write("s.json", short_car());
    const Result r = run("verify", {"--model", "car", "--scenario", (sb.path() / "s.json").string(), "--controller", cut.string(),
                                    "--out", (sb.path() / "out").string()},
                         sb.path(), 60);
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_CONTAINS(r.err, "--controller " + cut.string() + ": ");
    // A SIGBUS in the load probe, or under AddressSanitizer its report and exit 1: either way named.
    EXPECT_TRUE(r.err.find("crashed while loading") != std::string::npos ||
                r.err.find("ended the process while loading (exit 1)") != std::string::npos ||
                r.err.find("cannot load it as a shared library") != std::string::npos)
        << r.err;
    EXPECT_TRUE(entries(sb.path() / "out").empty());
  }
}

TEST(LibraryFile, EveryKindOfNonFileIsNamed) {
  const Sandbox sb;
  fs::create_directories(sb.path() / "adir");
  ASSERT_EQ(::mkfifo((sb.path() / "afifo").c_str(), 0644), 0);
  fs::create_symlink(sb.path() / "loop2", sb.path() / "loop1");
  fs::create_symlink(sb.path() / "loop1", sb.path() / "loop2");
  sb.write("s.json", short_car());
  const std::vector<std::pair<std::string, std::string>> cases = {{(sb.path() / "adir").string(), "is a directory, not a file"},
                                                                   {(sb.path() / "afifo").string(), "is a FIFO, not a file"},
                                                                   {(sb.path() / "loop1").string(), "is a symbolic link loop"},
                                                                   {"/dev/zero", "is a device, not a file"}};
  for (const auto& [path, what] : cases)
    for (const char* option : {"--controller", "--replay"}) {
      SCOPED_TRACE(std::string(option) + " " + path);
      const Result r = run("verify", {"--model", "car", "--scenario", (sb.path() / "s.json").string(), option, path, "--out",
                                      (sb.path() / "out").string()},
                           sb.path(), 30);
      EXPECT_EQ(r.code, 2) << r.err;
      EXPECT_CONTAINS(r.err, path.substr(0, 40));
      EXPECT_CONTAINS(r.err, what);
      EXPECT_TRUE(results(sb).empty());
    }
}

// ---- 6. A library failing at t = 0 stops the run there: checks and files, exit 1 ----

TEST(LibraryFailsAtStart, TheRunStopsAtZeroWithItsReason) {
  struct Case {
    const char* lib;
    std::vector<std::string> extra;
    const char* reason;
  };
  const std::vector<Case> cases = {
      {"status_t0", {}, "external controller returned status 5 at t = 0"},
      {"nan_t0", {}, "external controller returned u[0] = nan at t = 0"},
      {"status_t0", {"--isolate"}, "external controller returned status 5 at t = 0"},
      {"hang_t0", {"--isolate", "--isolate-timeout", "0.3"}, "did not return within 0.3 s (killed) at t = 0"},
      {"status_t0", {"--control-rate", "50"}, "external controller returned status 5 at t = 0"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(std::string(c.lib) + " " + joined(c.extra));
    const Sandbox sb;
    const Result r = verify_with(sb, c.lib, c.extra);
    EXPECT_EQ(r.code, 1) << r.err;
    EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
    const auto j = summary_of(sb);
    ASSERT_FALSE(j.empty()) << joined(entries(sb.path() / "out"));
    EXPECT_FALSE(j["completed"].get<bool>());
    EXPECT_CONTAINS(j["stop_reason"].get<std::string>(), c.reason);
    EXPECT_FALSE(j["checks"]["agreement"]["pass"].get<bool>());
    EXPECT_CONTAINS(j["checks"]["agreement"]["detail"].get<std::string>(), "the external controller failed");
    EXPECT_EQ(results(sb).size(), 2u) << joined(results(sb));  // .h5 and .json
  }
}

/// A car campaign of `runs` runs over the car scenario of `duration` s (s.json beside it).
void write_car_campaign(const Sandbox& sb, int runs, double duration = 2) {
  json sc = short_car();
  sc["duration"] = duration;
  sb.write("s.json", sc);
  sb.write("c.json", nlohmann::json{{"format", "qsfv-campaign-spec/1"},
                                    {"name", "hostile"},
                                    {"model", "car"},
                                    {"scenario", "s.json"},
                                    {"runs", runs},
                                    {"seed", 4},
                                    {"vary", {{"x0.0", {{"dist", "uniform"}, {"min", -0.05}, {"max", 0.05}}}}}});
}

TEST(LibraryFailsAtStart, InACampaignEveryRunFailsAndTheCampaignIsWritten) {
  const Sandbox sb;
  write_car_campaign(sb, 3);
  const Result r = run("verify", {"--model", "car", "--campaign", (sb.path() / "c.json").string(), "--controller", lib("status_t0"),
                                  "--threads", "2", "--out", (sb.path() / "out").string()},
                       sb.path(), 120);
  EXPECT_EQ(r.code, 1) << r.err;
  const auto st = nlohmann::json::parse(slurp(sb.path() / "out" / "hostile.campaign.json"));
  EXPECT_EQ(st["failing_count"].get<long>(), 3);
  EXPECT_CONTAINS(st["worst_run"]["stop_reason"].get<std::string>(), "returned status 5 at t = 0");
}

// ---- 5. A library that is not thread-safe gives the same verdicts on any number of threads ----

TEST(LibraryThreads, CallsAreSerializedInCampaigns) {
  const Sandbox sb;
  write_car_campaign(sb, 6);
  std::set<std::string> verdicts;
  for (int attempt = 0; attempt < 2; ++attempt) {
    const std::string out = (sb.path() / ("out" + std::to_string(attempt))).string();
    const Result r = run("verify", {"--model", "car", "--campaign", (sb.path() / "c.json").string(), "--controller", lib("racy"),
                                    "--threads", "2", "--quiet", "--out", out},
                         sb.path(), 300);
    ASSERT_TRUE(r.code == 0 || r.code == 1) << r.err;
    const std::string text = slurp(fs::path(out) / "hostile.campaign.json");
    EXPECT_EQ(text.find("status 9"), std::string::npos) << "two threads were inside the library at once";
    const auto st = nlohmann::json::parse(text);
    verdicts.insert(std::to_string(st["failing_count"].get<long>()) + "/" + st["checks"].dump());
  }
  EXPECT_EQ(verdicts.size(), 1u) << "verdicts differ between identical campaigns";
}

// ---- 21. What the library prints never reaches verify's stdout ----

TEST(LibraryOutput, PrintsGoToStderrAndQuietJsonStaysJson) {
  for (const std::vector<std::string>& extra : {std::vector<std::string>{"--quiet"}, {"--quiet", "--isolate"}}) {
    SCOPED_TRACE(joined(extra));
    const Sandbox sb;
    const Result r = verify_with(sb, "chatty", extra);
    EXPECT_TRUE(r.code == 0 || r.code == 1) << r.err;
    EXPECT_TRUE(nlohmann::json::accept(r.out)) << r.out.substr(0, 300);
    EXPECT_EQ(r.out.find("hostile:"), std::string::npos);
    EXPECT_CONTAINS(r.err, "hostile: eval at t = ");
  }
}

// ---- 19. Processes the library forks do not survive --isolate; 17: nor does its child on SIGTERM ----

/// The pids of the processes whose parent is `ppid` (from /proc).
std::vector<pid_t> children_of(pid_t ppid) {
  std::vector<pid_t> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/proc", ec)) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream stat(e.path() / "stat");
    std::string line;
    std::getline(stat, line);
    const auto close = line.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream rest(line.substr(close + 2));
    char state = 0;
    long parent = 0;
    rest >> state >> parent;
    if (parent == ppid) out.push_back(static_cast<pid_t>(std::stol(name)));
  }
  return out;
}

/// A process that still runs (a zombie waiting for its parent counts as gone).
bool alive(pid_t pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(stat, line)) return false;
  const auto close = line.rfind(')');
  return close != std::string::npos && close + 2 < line.size() && line[close + 2] != 'Z';
}

TEST(LibraryProcesses, WhatTheLibraryForksDiesWithTheIsolatedChild) {
  const Sandbox sb;
  std::set<pid_t> seen;  // the isolated child and its children, collected while verify runs
  const Result r = verify_with(sb, "forker", {"--isolate"}, 60, [&](pid_t verify, double) {
    for (const pid_t c : children_of(verify)) {
      seen.insert(c);
      for (const pid_t g : children_of(c)) seen.insert(g);
    }
  });
  EXPECT_TRUE(r.code == 0 || r.code == 1) << r.err;
  EXPECT_GE(seen.size(), 2u) << "expected the isolated child and what it forked";
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  for (const pid_t p : seen) EXPECT_FALSE(alive(p)) << "pid " << p << " outlived verify";
}

TEST(LibraryProcesses, SigtermDuringAHungIsolatedCallKillsTheChild) {
  const Sandbox sb;
  std::set<pid_t> seen;
  bool sent = false;
  const Result r = verify_with(sb, "hang_t0", {"--isolate", "--isolate-timeout", "100"}, 30, [&](pid_t verify, double t) {
    for (const pid_t c : children_of(verify)) seen.insert(c);
    if (t > 1.5 && !sent && !seen.empty()) {
      ::kill(verify, SIGTERM);
      sent = true;
    }
  });
  EXPECT_TRUE(sent);
  EXPECT_FALSE(r.timed_out);
  EXPECT_EQ(r.code, 128 + SIGTERM) << r.err;
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  for (const pid_t p : seen) EXPECT_FALSE(alive(p)) << "the isolated child " << p << " outlived verify";
  EXPECT_TRUE(entries(sb.path() / "out").empty()) << joined(entries(sb.path() / "out"));
}

// ---- 20. --isolate-timeout limits calls, not loading ----

TEST(LibraryLoading, ASlowConstructorIsNotACallTimeout) {
  const Sandbox sb;
  const Result r = verify_with(sb, "slow_ctor", {"--isolate", "--isolate-timeout", "0.01"});
  EXPECT_TRUE(r.code == 0 || r.code == 1) << r.err;
  EXPECT_EQ(r.err.find("while loading"), std::string::npos) << r.err;
}

// ---- 2. MPI: an error on rank 0 ends every rank ----

TEST(MpiRanks, UnusableOutEndsBothRanksWithExitTwo) {
  const Sandbox sb;
  write_car_campaign(sb, 4);
  const std::string mpirun = "/usr/bin/mpirun";
  ASSERT_TRUE(fs::exists(mpirun)) << "openmpi-bin is a dependency";
  ::setenv("OMPI_ALLOW_RUN_AS_ROOT", "1", 1);
  ::setenv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1", 1);
  ::setenv("OMPI_MCA_rmaps_base_oversubscribe", "1", 1);
  ::setenv("ASAN_OPTIONS", "detect_leaks=0", 1);  // sanitized builds: Open MPI's own allocations at exit are not ours
  const auto t0 = std::chrono::steady_clock::now();
  const Result r = run_exe(mpirun, "mpirun",
                           {"--oversubscribe", "-n", "2", fs::absolute(fs::path(build_dir()) / "verify").string(), "--model", "car",
                            "--campaign", (sb.path() / "c.json").string(), "--out", "/proc/nope", "--threads", "1"},
                           sb.path(), 30);
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_FALSE(r.timed_out) << "a rank hung";
  EXPECT_LT(took, 10.0);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_CONTAINS(r.err, "--out '/proc/nope'");
}

// ---- 4. A failed rerun leaves the previous complete results in place ----

/// The bytes of every result file in `dir`.
std::map<std::string, std::string> snapshot(const fs::path& dir) {
  std::map<std::string, std::string> m;
  for (const auto& e : entries(dir)) m[e] = slurp(dir / e);
  return m;
}

TEST(FailedRerun, VerifyWithTwoScenariosKeepsThePreviousFiles) {
  const Sandbox sb;
  json small = short_car(), big = short_car();
  big["name"] = "clong";
  big["duration"] = 400;
  sb.write("a.json", small);
  sb.write("b.json", big);
  const std::vector<std::string> args = {"--model", "car", "--scenario", (sb.path() / "a.json").string(), "--scenario",
                                         (sb.path() / "b.json").string(), "--out", (sb.path() / "out").string()};
  const Result first = run("verify", args, sb.path(), 120);
  ASSERT_TRUE(first.code == 0 || first.code == 1) << first.err;
  const auto before = snapshot(sb.path() / "out");
  ASSERT_EQ(before.size(), 4u);
  const auto a = fs::file_size(sb.path() / "out" / "car-cshort.h5"), b = fs::file_size(sb.path() / "out" / "car-clong.h5");
  ASSERT_LT(a * 2, b) << "the second run's file must be the larger one";
  // A size limit that lets the first run's files through and stops the second's: the old code
  // had renamed the first over the previous results and then deleted them.
  const Result again = run("verify", args, sb.path(), 120, static_cast<long>((a + b) / 2));
  EXPECT_EQ(again.code, 4) << again.err;
  EXPECT_CONTAINS(again.err, "File too large");
  EXPECT_EQ(snapshot(sb.path() / "out"), before) << "the previous results changed or went missing";
}

TEST(FailedRerun, CampaignKeepsThePreviousFiles) {
  const Sandbox sb;
  write_car_campaign(sb, 3, 400);  // the worst run's file is then larger than the campaign's
  const std::vector<std::string> args = {"--model", "car", "--campaign", (sb.path() / "c.json").string(), "--threads", "1",
                                         "--out", (sb.path() / "out").string()};
  const Result first = run("verify", args, sb.path(), 120);
  ASSERT_TRUE(first.code == 0 || first.code == 1) << first.err;
  const auto before = snapshot(sb.path() / "out");
  ASSERT_GE(before.size(), 2u);
  std::uintmax_t campaign_h5 = 0, largest = 0;
  for (const auto& [name, bytes] : before) {
    if (name == "hostile.campaign.h5") campaign_h5 = bytes.size();
    largest = std::max<std::uintmax_t>(largest, bytes.size());
  }
  ASSERT_GT(largest, campaign_h5 + 1000) << "needs a worst-run file larger than the campaign file";
  const Result again = run("verify", args, sb.path(), 120, static_cast<long>(campaign_h5 + 512));
  EXPECT_EQ(again.code, 4) << again.err;
  EXPECT_EQ(snapshot(sb.path() / "out"), before) << "the previous results changed or went missing";
}

}  // namespace

namespace {

// ---- 18. SIGTERM at any moment: the invocation's files are all there or none ----

TEST(Signals, SigtermAtAnyMomentLeavesAllFilesOrNone) {
  const Sandbox sb;
  write_car_campaign(sb, 20, 400);
  auto args = [&](const std::string& out) {
    return std::vector<std::string>{"--model", "car", "--campaign", (sb.path() / "c.json").string(), "--threads", "1", "--out",
                                    (sb.path() / out).string()};
  };
  const auto t0 = std::chrono::steady_clock::now();
  const Result full = run("verify", args("full"), sb.path(), 120);
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(full.code == 0 || full.code == 1) << full.err;
  const std::vector<std::string> complete = entries(sb.path() / "full");
  ASSERT_GE(complete.size(), 4u) << joined(complete);  // campaign .h5/.json and the worst run's .h5/.json
  int partial = 0, none = 0, all = 0;
  // Moments over the second half of the run and past its end: the write phase is the last part.
  for (int k = 1; k <= 16; ++k) {
    const double at = took * (0.5 + 0.6 * k / 16.0);
    const std::string out = "cut" + std::to_string(k);
    bool sent = false;
    const Result r = run("verify", args(out), sb.path(), 120, 0, true, [&](pid_t pid, double t) {
      if (!sent && t >= at) ::kill(pid, SIGTERM), sent = true;
    });
    const std::vector<std::string> left = entries(sb.path() / out);
    if (left.empty()) ++none;
    else if (left == complete) ++all;
    else ++partial, ADD_FAILURE() << "SIGTERM at " << at << " s left " << joined(left);
  }
  std::printf("SIGTERM at 16 moments over %.2f s: %d left nothing, %d the complete set, %d a part\n", took, none, all, partial);
  EXPECT_EQ(partial, 0);
}

}  // namespace
