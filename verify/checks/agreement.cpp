// verify/checks/agreement.cpp — the non-template part of the agreement check.
#include "verify/checks/agreement.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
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

void add_agreement_along_check(RunData& run, const Scenario& sc, const std::string& failed_at_start, int n, int m) {
  const SampleComparisons& c = run.compared;
  const std::size_t N = c.t.size();
  std::vector<double> scale(static_cast<std::size_t>(m), 1e-300);
  for (std::size_t k = 0; k < N; ++k)
    for (int i = 0; i < m; ++i)
      scale[static_cast<std::size_t>(i)] = std::max(scale[static_cast<std::size_t>(i)], 1e-6 * std::abs(c.uq[k * static_cast<std::size_t>(m) + static_cast<std::size_t>(i)]));
  Agreement along;
  for (std::size_t k = 0; k < N; ++k)
    along.add(c.t[k], &c.x[k * static_cast<std::size_t>(n)], n, &c.ue[k * static_cast<std::size_t>(m)], &c.uq[k * static_cast<std::size_t>(m)], scale);
  // A library that failed stopped the run there: its reason fails the check.
  std::string failure = failed_at_start;
  if (failure.empty() && run.stop_reason.find("external controller") != std::string::npos) failure = run.stop_reason;
  CheckResult r{"agreement", along.worst, limit_of(sc, run, "agreement"), "<=", false, "", nlohmann::json::object()};
  r.pass = failure.empty() && along.samples > 0 && r.value <= r.limit;
  r.extra["along_run"] = {{"samples", along.samples}, {"max_abs", along.max_abs}, {"max_rel", along.max_rel}, {"rms_abs", along.rms_abs()}};
  r.extra["worst_input"] = along.worst_input;
  r.extra["worst_time"] = along.worst_t;
  const std::string input = run.input_names.empty() ? std::to_string(along.worst_input) : run.input_names[static_cast<std::size_t>(along.worst_input)];
  char buf[240];
  std::snprintf(buf, sizeof buf, "stateful controller: max relative |u_ext - u_QSF| over its %ld control samples of this loop (the QSF "
                "with qsfv's own integral state; no states around it: they would step its state): ",
                along.samples);
  r.detail = failure.empty() ? std::string(buf).append(worst_text(along.worst, input, along.worst_t, along.worst_state))
                             : "the external controller failed: " + failure;
  run.checks.push_back(r);
  run.pass = true;
  for (const auto& k : run.checks) run.pass = run.pass && k.pass;
}

}  // namespace verify
