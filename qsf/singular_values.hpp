// qsf/singular_values.hpp — the extreme singular values of a small fixed-size matrix (D°), without
// allocation.
#pragma once

#include <Eigen/SVD>

namespace qsf {

struct SingularExtremes {
  double max = 0, min = 0;
};

/// σ_max and σ_min of a fixed-size m × m matrix by Eigen's JacobiSVD (exact to rounding for the
/// small D° of a QSF; fixed size: no heap).
template <int m>
SingularExtremes singular_extremes(const Eigen::Matrix<double, m, m>& A) {
  // GCC 12 at -O3 reports the fixed-size SVD's singular values as "maybe uninitialized" for some
  // m (1, 3, 5: tests/qsf_evaluator_sizes_test.cpp) — a false positive inside Eigen's unrolled
  // sweeps that would break the -Werror build of any user's model with that input count. The
  // values are always written by compute(); the warning is silenced here only.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
  const Eigen::JacobiSVD<Eigen::Matrix<double, m, m>> svd(A);
  const auto& sv = svd.singularValues();
  const SingularExtremes e{sv(0), sv(m - 1)};
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
  return e;
}

}  // namespace qsf
