// The README's Python example (examples/read_run.py, h5py) reads a run file as documented: the
// column names and units of /x, /u, /y, /yd and their last rows, digit for digit the numbers the
// C++ reader (core::h5) finds in the same file. Needs python3-h5py (installed by ./qsfv test).
//   ReadsWhatTheFileHolds   names/units match the registry's, last rows match to the 17th digit
#include "core/h5io.hpp"
#include "test_util.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>

namespace {

namespace fs = std::filesystem;

std::string last_row_text(const core::h5::Reader& r, const std::string& name) {
  const core::h5::RowMatrix m = r.matrix(name);
  std::string s;
  char buf[40];
  for (Eigen::Index j = 0; j < m.cols(); ++j) {
    std::snprintf(buf, sizeof buf, "%s%.17g", j ? " " : "", m(m.rows() - 1, j));
    s += buf;
  }
  return s;
}

TEST(PythonExample, ReadsWhatTheFileHolds) {
  REQUIRE_VERIFY_EXE();
  const qsfv_test::TempDir d;
  ASSERT_EQ(qsfv_test::run_verify("--model pvtol --scenario step --out out --quiet", d.p).code, 0);
  const std::string h5 = (d.p / "out" / "pvtol-step.h5").string();
  const auto py = qsfv_test::run_shell("/usr/bin/python3 '" + std::string(QSFV_SOURCE_DIR) + "/examples/read_run.py' '" + h5 + "'", d.p);
  ASSERT_EQ(py.code, 0) << py.err << "\n(python3-h5py missing? ./qsfv test installs it)";
  const core::h5::Reader r(h5);
  for (const std::string name : {"/x", "/u", "/y", "/yd"}) {
    EXPECT_CONTAINS(py.out, name + " at t = ");
    EXPECT_CONTAINS(py.out, last_row_text(r, name));
  }
  EXPECT_CONTAINS(py.out, "/x: ");
  EXPECT_CONTAINS(py.out, "x [m]");  // "name [unit]" from the names and units attributes
}

}  // namespace
