// The "next:" hints print commands that run as printed from the user's directory (issue "edges a
// user hits": `next: report …` was `command not found` outside the build directory).
//   JobCommandIsTheLauncherOrTheSibling  QSFV_LAUNCHER (set by ./qsfv) wins when it names a file;
//                                        else the job binary beside this one, by absolute path;
//                                        planted: a launcher that does not exist is not printed
//   VerifyHintRunsAsPrinted              verify in a temporary directory prints `next: …report …`;
//                                        that line, run as printed in the same directory, exits 0
//                                        and writes the report
#include "core/process.hpp"
#include "test_util.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace {

namespace fs = std::filesystem;

TEST(NextHint, JobCommandIsTheLauncherOrTheSibling) {
  const qsfv_test::TempDir d;
  const std::string launcher = (d.p / "my qsfv").string();
  std::ofstream(launcher) << "#!/bin/sh\n";
  ::setenv("QSFV_LAUNCHER", launcher.c_str(), 1);
  EXPECT_EQ(core::job_command("report"), "'" + launcher + "' report");
  ::setenv("QSFV_LAUNCHER", (d.p / "missing").c_str(), 1);  // planted: not a file
  const std::string sibling = core::job_command("report");
  ::unsetenv("QSFV_LAUNCHER");
  EXPECT_EQ(sibling, core::job_command("report"));
  EXPECT_EQ(sibling.find("missing"), std::string::npos) << sibling;
  // A sibling that exists (this test binary itself) comes back absolute and quoted.
  const std::string self = fs::read_symlink("/proc/self/exe").filename().string();
  const std::string abs = core::job_command(self);
  EXPECT_EQ(abs, core::shell_word(fs::read_symlink("/proc/self/exe").string()));
}

TEST(NextHint, VerifyHintRunsAsPrinted) {
  REQUIRE_VERIFY_EXE();
  const qsfv_test::TempDir d;
  const auto r = qsfv_test::run_verify("--model pvtol --scenario step --out out", d.p);
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const auto at = r.out.find("next: ");
  ASSERT_NE(at, std::string::npos) << r.out;
  std::string line = r.out.substr(at + 6, r.out.find('\n', at) - at - 6);
  line = line.substr(0, line.find("   ("));  // the trailing explanation
  EXPECT_EQ(line.find(fs::path(qsfv_test::verify_exe()).parent_path().string() + "/report "), 0u) << line;
  const auto rep = qsfv_test::run_shell(line, d.p);
  EXPECT_EQ(rep.code, 0) << line << "\n" << rep.out << rep.err;
  EXPECT_TRUE(fs::exists(d.p / "out" / "report" / "index.md")) << line;
}

}  // namespace
