// verify/checks/agreement.cpp — the non-template part of the agreement check.
#include "verify/checks/agreement.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace verify {

void Agreement::add(double t, const double* x, int n, const double* ue, const double* uq, const std::vector<double>& scale) {
  const std::size_t m = scale.size();
  if (max_abs.empty()) max_abs.assign(m, 0.0), max_rel.assign(m, 0.0), sum_sq.assign(m, 0.0);
  ++samples;
  for (std::size_t i = 0; i < m; ++i) {
    const double d = std::abs(ue[i] - uq[i]), r = d / std::max(std::abs(uq[i]), scale[i]);
    max_abs[i] = std::max(max_abs[i], d), max_rel[i] = std::max(max_rel[i], r), sum_sq[i] += d * d;
    if (r > worst) {
      worst = r, worst_t = t, worst_input = static_cast<int>(i);
      worst_state.clear();
      for (int j = 0; j < n; ++j) worst_state.append(j ? ", " : "[").append(std::to_string(x[j]));
      worst_state += "]";
    }
  }
}

std::vector<double> Agreement::rms_abs() const {
  std::vector<double> v;
  for (double s2 : sum_sq) v.push_back(std::sqrt(s2 / static_cast<double>(std::max(1L, samples))));
  return v;
}

}  // namespace verify
