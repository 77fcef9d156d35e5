// The ./qsfv wrapper as a user meets it ("Paths and provenance"):
//   HelpIsUsage          `qsfv`, `qsfv --help` print the usage (listing bench) and exit 0; an
//                        unknown command exits 2
//   RelativePathsMeanTheCallersDirectory
//                        run from another directory, a relative --out and --scenario FILE are
//                        the caller's: the files appear there and nothing in the repository
//   HintRunsThroughTheScript  `qsfv verify` prints `next: <repo>/qsfv report …`, which exits 0 and
//                        writes the report when run as printed from the caller's directory
//   NoOpCallBuildsNothing a second `qsfv verify --help` runs no build step (no layering check,
//                        no git describe): ninja has no work to do
#include "test_util.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace {

namespace fs = std::filesystem;
using qsfv_test::slurp;

struct Result {
  int code = -1;
  std::string out, err;
};

/// `bash <repo>/qsfv ARGS` in `cwd`, with the test's build directory (QSFV_BUILD_DIR) as QSFV_BUILD.
Result qsfv(const std::string& args, const fs::path& cwd) {
  const char* build = std::getenv("QSFV_BUILD_DIR");
  const std::string out = (cwd / "q.out").string(), err = (cwd / "q.err").string();
  const std::string cmd = "cd '" + cwd.string() + "' && QSFV_BUILD='" + std::string(build ? build : "build") + "' bash '" +
                          std::string(QSFV_SOURCE_DIR) + "/qsfv' " + args + " >'" + out + "' 2>'" + err + "'";
  Result r{qsfv_test::shell(cmd), slurp(out), slurp(err)};
  fs::remove(out);
  fs::remove(err);
  return r;
}

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::path(testing::TempDir()) / "qsfv_script_test" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

TEST(QsfvScript, HelpIsUsage) {
  const fs::path d = fresh_dir("help");
  for (const char* args : {"", "--help", "-h", "help"}) {
    const Result r = qsfv(args, d);
    EXPECT_EQ(r.code, 0) << "qsfv " << args << ": " << r.err;
    EXPECT_CONTAINS(r.out, "usage: qsfv COMMAND");
    EXPECT_CONTAINS(r.out, "bench [BENCHMARK ARGS]");
  }
  const Result bad = qsfv("frobnicate", d);
  EXPECT_EQ(bad.code, 2);
  EXPECT_CONTAINS(bad.err, "unknown command 'frobnicate'");
}

TEST(QsfvScript, RelativePathsMeanTheCallersDirectory) {
  REQUIRE_VERIFY_EXE();
  const fs::path d = fresh_dir("relative");
  const std::string name = "qsfv-script-test-" + std::to_string(::getpid());
  std::string text = qsfv_test::slurp(std::string(QSFV_SOURCE_DIR) + "/scenarios/car/circle-on-track.json");
  const auto at = text.find("\"circle-on-track\"");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 17, "\"" + name + "\"");
  std::ofstream(d / "mine.json") << text;
  const Result r = qsfv("verify --model car --scenario mine.json --out " + name + " --quiet", d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(d / name / ("car-" + name + ".h5")));
  EXPECT_TRUE(fs::exists(d / name / ("car-" + name + ".json")));
  EXPECT_FALSE(fs::exists(fs::path(QSFV_SOURCE_DIR) / name)) << "wrote into the repository";
}

TEST(QsfvScript, HintRunsThroughTheScript) {
  REQUIRE_VERIFY_EXE();
  const fs::path d = fresh_dir("hint");
  const Result r = qsfv("verify --model pvtol --scenario step --out here", d);
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string want = "next: " + std::string(QSFV_SOURCE_DIR) + "/qsfv report ";
  const auto at = r.out.find(want);
  ASSERT_NE(at, std::string::npos) << r.out;
  std::string line = r.out.substr(at + 6, r.out.find('\n', at) - at - 6);
  line = line.substr(0, line.find("   ("));
  // As printed, from the caller's directory (QSFV_BUILD: the build this test runs in, as the user's
  // environment would carry it).
  const char* build = std::getenv("QSFV_BUILD_DIR");
  EXPECT_EQ(qsfv_test::shell("cd '" + d.string() + "' && QSFV_BUILD='" + std::string(build ? build : "build") + "' " + line +
                             " >/dev/null 2>&1"),
            0)
      << line;
  EXPECT_TRUE(fs::exists(d / "here" / "report" / "index.md")) << line;
}

TEST(QsfvScript, NoOpCallBuildsNothing) {
  const fs::path d = fresh_dir("noop");
  (void)qsfv("verify --help", d);
  const Result r = qsfv("verify --help", d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.err, "ninja: no work to do.");
  EXPECT_EQ(r.err.find("layering"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("git describe"), std::string::npos) << r.err;
}

}  // namespace
