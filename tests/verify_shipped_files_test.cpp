// Shipped files work from the user's directory (issue "edges a user hits", item 2): the README's
// commands name campaigns, gains files, objectives and example logs by repository-relative paths,
// which failed (exit 2) from any other directory.
//   CampaignsByName          `--campaign sls-figure8-robust` is verify/campaigns/sls-figure8-robust.json
//                            of the checkout; an unknown name is refused listing the shipped ones;
//                            --list-campaigns lists them
//   ShippedPathResolution    a relative path that exists where the user is stays theirs (planted: a
//                            file of the same name in the temporary directory wins); one that does
//                            not, but names a shipped file, becomes the checkout's; "../" never does
//   EveryShippedPathInTheDocsResolves  every verify/campaigns/…, examples/…, gain_opt/examples/…
//                            path in README.md and docs/*.md resolves from a temporary directory
//   ReadmeCommandsRunFromElsewhere     the README/docs commands that name shipped files run from a
//                            temporary directory with their documented exit codes and files
#include "core/files.hpp"
#include "test_util.hpp"
#include "verify/campaign/campaign.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <cctype>
#include <cstring>
#include <set>
#include <string>

namespace {

namespace fs = std::filesystem;

/// Changes the working directory for the scope of the object.
struct InDir {
  explicit InDir(const fs::path& d) : old(fs::current_path()) { fs::current_path(d); }
  ~InDir() { fs::current_path(old); }
  fs::path old;
};

TEST(ShippedFiles, CampaignsByName) {
  const fs::path want = core::source_dir() / "verify/campaigns/sls-figure8-robust.json";
  EXPECT_EQ(verify::campaign_path("sls-figure8-robust"), want.string());
  const std::string err = qsfv_test::input_error([] { (void)verify::campaign_path("sls-figure9"); });
  EXPECT_CONTAINS(err, "--campaign 'sls-figure9': no shipped campaign of that name");
  EXPECT_CONTAINS(err, "sls-figure8-robust-designed");
  std::set<std::string> names;
  for (const auto& c : verify::shipped_campaigns()) names.insert(c.name);
  EXPECT_EQ(names, (std::set<std::string>{"sls-figure8-rate-sweep", "sls-figure8-robust", "sls-figure8-robust-designed"}));
  REQUIRE_VERIFY_EXE();
  const qsfv_test::TempDir d;
  const auto r = qsfv_test::run_verify("--list-campaigns", d.p);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.out, "sls-figure8-robust-designed  (sls, 200 runs)");
}

TEST(ShippedFiles, ShippedPathResolution) {
  const qsfv_test::TempDir d;
  const InDir in(d.p);
  const std::string rel = "verify/campaigns/sls-thesis.gains.json";
  EXPECT_EQ(core::shipped_path(rel), (core::source_dir() / rel).string());
  EXPECT_EQ(core::shipped_path("no/such/file.json"), "no/such/file.json");
  EXPECT_EQ(core::shipped_path("verify/../verify/campaigns/sls-thesis.gains.json"), "verify/../verify/campaigns/sls-thesis.gains.json");
  fs::create_directories(d.p / "verify/campaigns");
  std::ofstream(d.p / rel) << "{}";  // planted: the user's own file of that name wins
  EXPECT_EQ(core::shipped_path(rel), rel);
}

TEST(ShippedFiles, EveryShippedPathInTheDocsResolves) {
  // (A plain scan, not std::regex: GCC 12's <regex> trips -Wmaybe-uninitialized in the sanitizer build.)
  auto path_char = [](char ch) { return std::isalnum(static_cast<unsigned char>(ch)) || std::strchr("_.+-/", ch) != nullptr; };
  auto scan = [&](const std::string& text, std::set<std::string>& out) {
    for (const std::string prefix : {"verify/campaigns/", "examples/", "gain_opt/examples/"}) {
      for (std::size_t at = text.find(prefix); at != std::string::npos; at = text.find(prefix, at + 1)) {
        if (at > 0 && path_char(text[at - 1])) continue;  // inside a longer path (gain_opt/examples/…)
        std::size_t end = at + prefix.size();
        while (end < text.size() && path_char(text[end]) && text[end] != '/') ++end;
        std::string p = text.substr(at, end - at);
        while (!p.empty() && p.back() == '.') p.pop_back();  // a sentence's full stop
        for (const char* ext : {".json", ".csv", ".c", ".cpp"})
          if (p.size() > std::strlen(ext) && p.compare(p.size() - std::strlen(ext), std::string::npos, ext) == 0) out.insert(p);
      }
    }
  };
  std::set<std::string> paths;
  std::vector<fs::path> docs{core::source_dir() / "README.md"};
  for (const auto& e : fs::directory_iterator(core::source_dir() / "docs"))
    if (e.path().extension() == ".md") docs.push_back(e.path());
  for (const auto& f : docs) {
    scan(qsfv_test::slurp(f), paths);
  }
  EXPECT_GE(paths.size(), 8u);
  const qsfv_test::TempDir d;
  const InDir in(d.p);
  for (const auto& p : paths) {
    const std::string r = core::shipped_path(p);
    EXPECT_TRUE(fs::path(r).is_absolute() && fs::is_regular_file(r)) << p << " → " << r;
  }
}

TEST(ShippedFiles, ReadmeCommandsRunFromElsewhere) {
  REQUIRE_VERIFY_EXE();
  const qsfv_test::TempDir d;
  struct Cmd {
    std::string args;
    int code;
    std::string file;  ///< a file it must write (under out/)
  };
  const std::vector<Cmd> cmds = {
      {"--model sls --campaign verify/campaigns/sls-figure8-robust.json --runs 2 --out out", 1, "out/sls-figure8-robust.campaign.json"},
      {"--model sls --campaign sls-figure8-robust-designed --runs 1 --gains verify/campaigns/sls-thesis.gains.json --no-integral "
       "--param rotor_drag=0 --out out2",
       1, ""},
      {"--model car --scenario thesis-circle --replay examples/car-sign-error-log.csv --out out3", 1, ""},
      {"--campaign sls-figure8-robust --runs 1 --out out4", 1, ""},  // the model from the campaign, by name
  };
  for (const auto& c : cmds) {
    const auto r = qsfv_test::run_verify(c.args, d.p);
    EXPECT_EQ(r.code, c.code) << c.args << "\n" << r.out << r.err;
    if (!c.file.empty()) {
      EXPECT_TRUE(fs::exists(d.p / c.file)) << c.args;
    }
  }
}

}  // namespace
