// tests/h5io_test.cpp — the run-file writer/reader (core/h5io.hpp).
//
//   * round trip of every kind: string/double/int/bool attributes, int and double arrays,
//     on the root, on new nested groups and on a dataset; 1-D, 2-D (buffer, row- and
//     column-major Eigen) and empty datasets; creation order of attributes and children
//   * the temporary file: the final name appears only on commit(), nothing is left without it
//   * errors name the file and the object (missing file, object, attribute, wrong kind)
#include "core/h5io.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using core::h5::Error;
using core::h5::Reader;
using core::h5::Writer;

/// A fresh directory per test under the system temp directory, removed afterwards.
class H5Test : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           (std::string("qsfv_h5io_") + info->name() + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    cwd_ = fs::current_path();
  }
  void TearDown() override {
    fs::current_path(cwd_);
    fs::remove_all(dir_);
  }
  std::string file(const std::string& name) const { return (dir_ / name).string(); }

  /// what() of the Error `f` throws (test failure if none).
  template <typename F>
  static std::string error_of(F&& f) {
    try {
      f();
    } catch (const Error& e) {
      return e.what();
    }
    ADD_FAILURE() << "expected core::h5::Error";
    return {};
  }

  fs::path dir_;
  fs::path cwd_;
};

// The example at the top of core/h5io.hpp, verbatim (documentation that cannot rot).
TEST_F(H5Test, HeaderExample) {
  fs::create_directories(dir_ / "out");
  fs::current_path(dir_);  // the example uses a relative path; TearDown restores the cwd
  const std::size_t N = 3, n = 2;
  const std::vector<double> t{0, 1, 2}, x_rowmajor{1, 2, 3, 4, 5, 6};
  const Eigen::MatrixXd K = Eigen::MatrixXd::Identity(2, 4);
  {
    core::h5::Writer w("out/run.h5");            // builds the file in memory
    w.attr("/", "format", "qsfv-run/1");
    w.attr("/params", "l", 1.0);                    // creates /params
    w.attr("/controller", "orders", std::vector<int>{2, 2});
    w.dataset("/t", t);                             // std::vector<double>, 1-D
    w.dataset("/x", N, n, x_rowmajor);              // 2-D from a contiguous buffer
    w.dataset("/controller/K", K);                  // any Eigen matrix, 2-D
    w.commit();                                     // writes out/run.h5 atomically
  }
  core::h5::Reader r("out/run.h5");
  std::string format = r.attr_string("/", "format");
  core::h5::Array x = r.dataset("/x");          // x.shape = {N, n}, x.data row-major

  EXPECT_EQ(format, "qsfv-run/1");
  EXPECT_EQ(x.shape, (std::vector<std::size_t>{N, n}));
  EXPECT_EQ(x.data, x_rowmajor);
  EXPECT_EQ(r.matrix("/controller/K"), K);
}

TEST_F(H5Test, RoundTripOfEveryKind) {
  const std::string path = file("run.h5");
  const std::vector<double> t{0.0, 0.5, 1.0, 1.5};
  const std::vector<double> x{1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};  // 4 x 3, row-major
  Eigen::Matrix<double, 2, 3, Eigen::RowMajor> K;
  K << 1, 2, 3, 4, 5, 6;
  Eigen::Matrix2d Acl;  // column-major storage: must still be written as the matrix reads
  Acl << -1, 2, -3, 4;
  const Eigen::Vector3d v(7, 8, 9);
  {
    Writer w(path);
    w.attr("/", "format", "qsfv-run/1");
    w.attr("", "model", std::string("car"));
    w.attr("/", "unicode", "φ · q·Rn₃");
    w.attr("/", "empty", "");
    w.attr("/params", "l", 1.0);
    w.attr("params", "m", 0.25f);
    w.attr("/solver", "steps", 123456789012L);
    w.attr("/solver", "rhs_evals", 42);
    w.attr("/solver", "max", std::numeric_limits<std::int64_t>::max());
    w.attr("/checks", "decay_pass", true);
    w.attr("/checks", "realizable_pass", false);
    w.attr("/controller", "orders", std::vector<int>{2, 3, -1});
    w.attr("/controller", "poles", std::vector<double>{-1.0, -2.5, -3.25});
    w.attr("/controller", "none", std::vector<double>{});
    w.attr("/deep/nested/group", "answer", 42.0);
    w.dataset("/t", t);
    w.dataset("/x", 4, 3, x);
    w.dataset("/controller/K", K);
    w.dataset("/controller/Acl", Acl);
    w.dataset("/v", v);
    w.dataset("/margins/phi", std::vector<double>{0.1, 0.2});
    w.dataset("/margins/empty", std::vector<double>{});
    w.dataset("/z", 0, 5, std::vector<double>{});
    w.attr("/t", "units", "s");  // attribute on a dataset
    w.commit();
  }

  Reader r(path);
  EXPECT_EQ(r.path(), path);
  EXPECT_EQ(r.attr_string("/", "format"), "qsfv-run/1");
  EXPECT_EQ(r.attr_string("/", "model"), "car");
  EXPECT_EQ(r.attr_string("", "unicode"), "φ · q·Rn₃");
  EXPECT_EQ(r.attr_string("/", "empty"), "");
  EXPECT_EQ(r.attr_double("/params", "l"), 1.0);
  EXPECT_EQ(r.attr_double("/params/", "m"), 0.25);
  EXPECT_EQ(r.attr_int("/solver", "steps"), 123456789012L);
  EXPECT_EQ(r.attr_int("/solver", "rhs_evals"), 42);
  EXPECT_EQ(r.attr_double("/solver", "rhs_evals"), 42.0);  // integers read as double too
  EXPECT_EQ(r.attr_int("/solver", "max"), std::numeric_limits<std::int64_t>::max());
  EXPECT_EQ(r.attr_int("/checks", "decay_pass"), 1);
  EXPECT_EQ(r.attr_int("/checks", "realizable_pass"), 0);
  EXPECT_EQ(r.attr_ints("/controller", "orders"), (std::vector<int>{2, 3, -1}));
  EXPECT_EQ(r.attr_doubles("/controller", "poles"), (std::vector<double>{-1.0, -2.5, -3.25}));
  EXPECT_TRUE(r.attr_doubles("/controller", "none").empty());
  EXPECT_EQ(r.attr_doubles("/params", "l"), std::vector<double>{1.0});  // scalar as array
  EXPECT_EQ(r.attr_double("/deep/nested/group", "answer"), 42.0);
  EXPECT_EQ(r.attr_string("/t", "units"), "s");

  EXPECT_EQ(r.shape("/t"), (std::vector<std::size_t>{4}));
  EXPECT_EQ(r.dataset("/t").data, t);
  const auto xa = r.dataset("/x");
  EXPECT_EQ(xa.shape, (std::vector<std::size_t>{4, 3}));
  EXPECT_EQ(xa.rows(), 4u);
  EXPECT_EQ(xa.cols(), 3u);
  EXPECT_EQ(xa.data, x);
  EXPECT_EQ(r.matrix("/x")(3, 2), 12.0);
  EXPECT_EQ(r.matrix("/controller/K"), K);
  EXPECT_EQ(r.shape("/controller/Acl"), (std::vector<std::size_t>{2, 2}));
  EXPECT_EQ(r.dataset("/controller/Acl").data, (std::vector<double>{-1, 2, -3, 4}));
  EXPECT_EQ(r.matrix("/controller/Acl"), Acl);
  EXPECT_EQ(r.shape("/v"), (std::vector<std::size_t>{3}));  // Eigen vector -> 1-D
  EXPECT_EQ(r.matrix("/v").col(0), v);
  EXPECT_EQ(r.dataset("/margins/phi").data, (std::vector<double>{0.1, 0.2}));
  EXPECT_EQ(r.shape("/margins/empty"), (std::vector<std::size_t>{0}));
  EXPECT_TRUE(r.dataset("/margins/empty").data.empty());
  EXPECT_EQ(r.shape("/z"), (std::vector<std::size_t>{0, 5}));
  EXPECT_EQ(r.matrix("/z").rows(), 0);

  // Structure, in creation order.
  EXPECT_EQ(r.attr_names("/"), (std::vector<std::string>{"format", "model", "unicode", "empty"}));
  EXPECT_EQ(r.attr_names("/solver"), (std::vector<std::string>{"steps", "rhs_evals", "max"}));
  EXPECT_EQ(r.attr_names("/t"), std::vector<std::string>{"units"});
  EXPECT_EQ(r.children("/"),
            (std::vector<std::string>{"params", "solver", "checks", "controller", "deep", "t",
                                      "x", "v", "margins", "z"}));
  EXPECT_EQ(r.children("/controller"), (std::vector<std::string>{"K", "Acl"}));
  EXPECT_EQ(r.children("/margins"), (std::vector<std::string>{"phi", "empty"}));
  EXPECT_TRUE(r.children("/params").empty());
  EXPECT_TRUE(r.exists("/deep/nested"));
  EXPECT_TRUE(r.is_group("/deep/nested/group"));
  EXPECT_TRUE(r.is_dataset("/margins/phi"));
  EXPECT_FALSE(r.is_dataset("/margins"));
  EXPECT_FALSE(r.exists("/margins/theta"));
  EXPECT_FALSE(r.exists("/nope/deeper"));
  EXPECT_TRUE(r.has_attr("/params", "l"));
  EXPECT_FALSE(r.has_attr("/params", "g"));
  EXPECT_FALSE(r.has_attr("/nope", "g"));
}

TEST_F(H5Test, RewritingReplaces) {
  const std::string path = file("replace.h5");
  {
    Writer w(path);
    w.attr("/checks", "err_value", 1.0);
    w.attr("/checks", "err_value", "now a string");
    w.dataset("/t", std::vector<double>{1, 2, 3});
    w.dataset("/t", std::vector<double>{4, 5});
    w.commit();
  }
  Reader r(path);
  EXPECT_EQ(r.attr_string("/checks", "err_value"), "now a string");
  EXPECT_EQ(r.dataset("/t").data, (std::vector<double>{4, 5}));
}

TEST_F(H5Test, TemporaryFileUntilCommit) {
  const std::string path = file("run.h5");
  {
    Writer w(path);
    EXPECT_EQ(w.path(), path);
    w.dataset("/t", std::vector<double>{1, 2});
    EXPECT_TRUE(fs::is_empty(dir_));  // the image is in memory until commit
    EXPECT_FALSE(fs::exists(path));
    w.commit();
    EXPECT_TRUE(w.committed());
    EXPECT_TRUE(fs::exists(path));
    EXPECT_FALSE(fs::exists(path + ".tmp"));
    EXPECT_NE(error_of([&] { w.attr("/", "late", 1.0); }).find("already committed"),
              std::string::npos);
  }
  EXPECT_TRUE(fs::exists(path));  // the destructor leaves a committed file alone
}

TEST_F(H5Test, UncommittedWriterLeavesNothing) {
  const std::string path = file("run.h5");
  {
    Writer w(path);
    w.attr("/", "format", "qsfv-run/1");
    w.dataset("/x", 2, 2, std::vector<double>{1, 2, 3, 4});
    EXPECT_TRUE(fs::is_empty(dir_));
  }  // e.g. an exception unwound past it
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  EXPECT_FALSE(fs::exists(path));
  EXPECT_TRUE(fs::is_empty(dir_));
}

TEST_F(H5Test, UncommittedWriterKeepsPreviousResult) {
  const std::string path = file("run.h5");
  {
    Writer w(path);
    w.attr("/", "version", 1);
    w.commit();
  }
  {
    Writer w(path);  // a second run that fails half-way
    w.attr("/", "version", 2);
  }
  Reader r(path);
  EXPECT_EQ(r.attr_int("/", "version"), 1);
  EXPECT_FALSE(fs::exists(path + ".tmp"));
}

TEST_F(H5Test, MovedWriterOwnsTheFile) {
  const std::string path = file("moved.h5");
  Writer a(path);
  a.attr("/", "x", 1.0);
  Writer b(std::move(a));
  b.attr("/", "y", 2.0);
  b.commit();
  Reader r(path);
  EXPECT_EQ(r.attr_names("/"), (std::vector<std::string>{"x", "y"}));
}

TEST_F(H5Test, MissingObjectErrorsNameFileAndObject) {
  const std::string path = file("run.h5");
  {
    Writer w(path);
    w.attr("/solver", "rtol", 1e-10);
    w.dataset("/t", std::vector<double>{0, 1});
    w.commit();
  }
  Reader r(path);
  auto contains = [](const std::string& what, const std::string& part) {
    return what.find(part) != std::string::npos;
  };

  std::string e = error_of([&] { r.attr_double("/solver", "atol"); });
  EXPECT_TRUE(contains(e, path)) << e;
  EXPECT_TRUE(contains(e, "no attribute 'atol' on '/solver'")) << e;

  e = error_of([&] { r.attr_double("/margins", "phi"); });
  EXPECT_TRUE(contains(e, path) && contains(e, "no object '/margins'")) << e;

  e = error_of([&] { r.dataset("/margins/phi"); });
  EXPECT_TRUE(contains(e, path) && contains(e, "no dataset '/margins/phi'")) << e;

  e = error_of([&] { r.shape("/x"); });
  EXPECT_TRUE(contains(e, "no dataset '/x'")) << e;

  e = error_of([&] { r.dataset("/solver"); });
  EXPECT_TRUE(contains(e, "'/solver' is not a dataset")) << e;

  e = error_of([&] { r.children("/t"); });
  EXPECT_TRUE(contains(e, "'/t' is not a group")) << e;

  e = error_of([&] { r.attr_string("/solver", "rtol"); });
  EXPECT_TRUE(contains(e, "attribute 'rtol' on '/solver' is floating-point, not a string")) << e;

  e = error_of([&] { r.attr_int("/solver", "rtol"); });
  EXPECT_TRUE(contains(e, "not an integer")) << e;
}

TEST_F(H5Test, FileErrorsNameTheFile) {
  const std::string missing = file("nope.h5");
  std::string e = error_of([&] { Reader r(missing); });
  EXPECT_NE(e.find(missing), std::string::npos) << e;
  EXPECT_NE(e.find("no such file"), std::string::npos) << e;

  const std::string text = file("not.h5");
  std::ofstream(text) << "not HDF5\n";
  e = error_of([&] { Reader r(text); });
  EXPECT_NE(e.find("not an HDF5 file"), std::string::npos) << e;

  const std::string nodir = file("no/such/dir/run.h5");
  ::testing::internal::CaptureStderr();
  e = error_of([&] { Writer w(nodir); });
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "") << "HDF5 printed its error stack";
  EXPECT_NE(e.find(nodir), std::string::npos) << e;
  EXPECT_NE(e.find("cannot create file"), std::string::npos) << e;
  EXPECT_NE(e.find("No such file or directory"), std::string::npos) << e;
}

TEST_F(H5Test, WrongWritesAreRejected) {
  Writer w(file("bad.h5"));
  w.dataset("/t", std::vector<double>{1});
  EXPECT_THROW(w.dataset("/x", 2, 3, std::vector<double>{1, 2, 3}), std::invalid_argument);
  std::string e = error_of([&] { w.dataset("/", std::vector<double>{1}); });
  EXPECT_NE(e.find("root group cannot be a dataset"), std::string::npos) << e;
  w.attr("/params", "l", 1.0);
  e = error_of([&] { w.dataset("/params", std::vector<double>{1}); });
  EXPECT_NE(e.find("a group of that name exists"), std::string::npos) << e;
  e = error_of([&] { w.attr("/t/sub", "a", 1.0); });  // a group below a dataset
  EXPECT_NE(e.find("'/t' exists and is not a group"), std::string::npos) << e;
}

}  // namespace
