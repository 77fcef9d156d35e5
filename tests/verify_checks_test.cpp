// tests/verify_checks_test.cpp — pieces of verify/checks/checks.cpp against independent truths.
//
//   linear_prediction  the recurrence z(t_{k+1}) = e^{A h} z(t_k) against e^{A t_k} z0 computed
//                      per sample (scaling and squaring), for the SLS design (16 × 16, repeated
//                      poles: a Jordan structure) over 40 s at 100 Hz with a shorter last step,
//                      and against the closed form of a scalar chain.
#include "qsf/gains.hpp"
#include "verify/checks/checks.hpp"

#include <unsupported/Eigen/MatrixFunctions>

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <vector>

namespace {

TEST(LinearPrediction, RecurrenceAgreesWithPerSampleExponential) {
  using P = std::vector<std::complex<double>>;
  const std::vector<P> poles = {P(6, {-1.5, 0}), P(6, {-1.5, 0}), P(2, {-1.5, 0}), P(2, {-2, 0})};
  std::vector<Eigen::VectorXd> gains;
  for (const auto& p : poles) gains.push_back(qsf::chain_gains(p));
  const Eigen::MatrixXd A = qsf::closed_loop_matrix(gains);
  ASSERT_EQ(A.rows(), 16);
  Eigen::VectorXd z0(16);
  for (int i = 0; i < 16; ++i) z0(i) = std::sin(1.0 + i);  // every mode excited
  std::vector<double> t;
  for (int k = 0; k <= 3999; ++k) t.push_back(k / 100.0);
  t.push_back(39.995);  // a root stop between two samples
  const verify::RowMatrix zl = verify::linear_prediction(A, z0, t);
  double worst = 0;
  for (std::size_t k = 0; k < t.size(); k += 37) {
    const Eigen::VectorXd ref = (A * t[k]).exp() * z0;
    worst = std::max(worst, (zl.row(static_cast<Eigen::Index>(k)).transpose() - ref).cwiseAbs().maxCoeff() /
                                std::max(1.0, z0.cwiseAbs().maxCoeff()));
  }
  const Eigen::VectorXd last = (A * t.back()).exp() * z0;
  worst = std::max(worst, (zl.row(zl.rows() - 1).transpose() - last).cwiseAbs().maxCoeff());
  EXPECT_LT(worst, 1e-12);  // the linearity limit is 1e-6; the integrator's error ~1e-9
}

TEST(LinearPrediction, ScalarChainClosedForm) {
  const Eigen::MatrixXd A = qsf::closed_loop_matrix({qsf::chain_gains({{-0.7, 0.0}})});
  ASSERT_EQ(A.rows(), 1);
  EXPECT_NEAR(A(0, 0), -0.7, 1e-15);
  const std::vector<double> t = {0.0, 0.1, 0.2, 0.3, 0.35};
  const verify::RowMatrix zl = verify::linear_prediction(A, Eigen::VectorXd::Constant(1, 2.0), t);
  for (std::size_t k = 0; k < t.size(); ++k) EXPECT_NEAR(zl(static_cast<Eigen::Index>(k), 0), 2.0 * std::exp(-0.7 * t[k]), 1e-15);
}

}  // namespace
