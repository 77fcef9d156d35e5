// qsf/qsfa.cpp — the QSFA's non-template numerics (qsf/qsfa.hpp), compiled once: JacobiSVD on
// dynamic matrices is among the costliest Eigen instantiations.
#include "qsf/qsfa.hpp"

#include <Eigen/SVD>

namespace qsf::detail {

int numeric_rank(const Eigen::MatrixXd& A, double tol) {
  if (A.size() == 0) return 0;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A);
  const auto& s = svd.singularValues();
  if (s.size() == 0 || s(0) == 0.0) return 0;
  int r = 0;
  for (int i = 0; i < s.size(); ++i)
    if (s(i) > tol * s(0)) ++r;
  return r;
}

std::vector<std::vector<double>> to_rows(const Eigen::MatrixXd& A) {
  std::vector<std::vector<double>> rows(A.rows(), std::vector<double>(A.cols()));
  for (int i = 0; i < A.rows(); ++i)
    for (int j = 0; j < A.cols(); ++j) rows[i][j] = A(i, j);
  return rows;
}

}  // namespace qsf::detail
