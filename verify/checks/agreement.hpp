// verify/checks/agreement.hpp — the `agreement` check of an external controller (verify --controller): its input
// against the exact QSF along the exact loop and at seeded states around it.
#pragma once

#include "core/random.hpp"
#include "verify/checks/checks.hpp"
#include "verify/config/scenario.hpp"
#include "verify/loop/closed_loop.hpp"
#include "verify/loop/run_data.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace verify {

/// "%.3g, input I at t = T s, x = [...]" of the worst sample, or that there was no difference at all.
inline std::string worst_text(double worst, const std::string& input, double t, const std::string& state) {
  if (worst == 0) return "0 (u_ext equals u_QSF bit for bit at every sample)";
  char buf[160];
  std::snprintf(buf, sizeof buf, "%.3g, input %s at t = %.6g s, x = ", worst, input.c_str(), t);
  return std::string(buf).append(state);
}

/// Per input: the largest absolute and relative difference and the RMS of the absolute one; the
/// worst relative difference over all inputs with where it happened.
struct Agreement {
  std::vector<double> max_abs, max_rel, sum_sq;
  long samples = 0;
  double worst = 0, worst_t = 0;
  int worst_input = 0;
  std::string worst_state, failure;
  /// One comparison at (t, x): the external input ue against the QSF's uq, relative to max(|uq|, scale).
  void add(double t, const double* x, int n, const double* ue, const double* uq, const std::vector<double>& scale);
  /// Per input, the RMS of the absolute difference over the samples.
  std::vector<double> rms_abs() const;
};

/// `agreement` of a stateful external controller (ABI 2): its input against the exact QSF (with
/// qsfv's own ξ) at every control sample of the loop it drove (run.compared); a library failure
/// (at the start or stopping the run) fails it.
void add_agreement_along_check(RunData& run, const Scenario& sc, const std::string& failed_at_start, int n, int m);

/// `agreement` (verify --controller): the external implementation against the exact QSF at every
/// sample of the exact closed loop and at 1000 seeded states scattered around it (5 % of each
/// state's range along the run, random times). Relative differences are per input, against
/// max(|u_QSF|, 1e−6 × the input's range along the run). A failing call fails the check.
template <typename Model, int N>
void add_agreement_check(RunData& run, const QsfController<Model, N>& ctrl, const RunData& exact, const Scenario& sc,
                         const std::string& failed_at_start) {
  constexpr int n = Model::n, m = Model::m;
  using X = Eigen::Matrix<double, n, 1>;
  using U = Eigen::Matrix<double, m, 1>;
  std::vector<double> scale(m);
  for (int i = 0; i < m; ++i) scale[static_cast<std::size_t>(i)] = std::max(1e-300, 1e-6 * exact.u.col(i).cwiseAbs().maxCoeff());
  Agreement along, around;
  auto compare = [&](Agreement& a, double t, const X& x, const U& uq) {
    U ue;
    ctrl.external_input(t, x, ue);
    a.add(t, x.data(), n, ue.data(), uq.data(), scale);
  };
  try {
    // A library that failed its first call is not called again (a hang would cost another timeout).
    if (!failed_at_start.empty()) throw ExternalError(failed_at_start);
    // The QSF at each logged state, not the logged input: in a sampled loop that is the input held
    // from the last control sample, which a correct implementation does not reproduce at x(t).
    typename qsf::QsfEvaluator<Model, N>::Result r;
    for (Eigen::Index k = 0; k < exact.x.rows(); ++k) {
      const double t = exact.t[static_cast<std::size_t>(k)];
      const X x = exact.x.row(k).transpose();
      try {
        ctrl.evaluate(t, x, r, QsfCaller::log);
      } catch (const qsf::QsfError&) {
        continue;
      }
      compare(along, t, x, r.u);
    }
    core::RandomStream rng(1);
    const X lo = exact.x.colwise().minCoeff().transpose(), hi = exact.x.colwise().maxCoeff().transpose();
    for (int trial = 0, kept = 0; kept < 1000 && trial < 20000; ++trial) {
      const Eigen::Index k = static_cast<Eigen::Index>(rng.uniform01() * static_cast<double>(exact.x.rows() - 1));
      X x = exact.x.row(k).transpose();
      for (int j = 0; j < n; ++j) x(j) += (0.05 * (hi(j) - lo(j)) + 1e-3) * rng.normal();
      const double t = rng.uniform01() * sc.duration;
      try {
        ctrl.evaluate(t, x, r, QsfCaller::log);
      } catch (const qsf::QsfError&) {
        continue;  // outside the QSF's domain: nothing to agree with
      }
      compare(around, t, x, r.u);
      ++kept;
    }
  } catch (const ExternalError& e) {
    along.failure = e.what();
  }
  const double worst = std::max(along.worst, around.worst);
  // A failed call fails the check; its value stays the worst difference before the failure.
  CheckResult c{"agreement", worst, limit_of(sc, run, "agreement"), "<=", false, "",
                nlohmann::json::object()};
  c.pass = along.failure.empty() && c.value <= c.limit;
  const Agreement& w = along.worst >= around.worst ? along : around;
  c.extra["along_run"] = {{"samples", along.samples}, {"max_abs", along.max_abs}, {"max_rel", along.max_rel}, {"rms_abs", along.rms_abs()}};
  c.extra["around_run"] = {{"samples", around.samples}, {"max_abs", around.max_abs}, {"max_rel", around.max_rel}, {"rms_abs", around.rms_abs()}};
  c.extra["worst_input"] = w.worst_input;
  c.extra["worst_time"] = w.worst_t;
  const std::string input = run.input_names.empty() ? std::to_string(w.worst_input) : run.input_names[static_cast<std::size_t>(w.worst_input)];
  char buf[200];
  std::snprintf(buf, sizeof buf, "max relative |u_ext - u_QSF| over %ld samples of the exact loop and %ld states around it: ",
                along.samples, around.samples);
  c.detail = along.failure.empty() ? std::string(buf).append(worst_text(worst, input, w.worst_t, w.worst_state))
                                   : std::string("the external controller failed: ").append(along.failure);
  run.checks.push_back(c);
  run.pass = true;
  for (const auto& k : run.checks) run.pass = run.pass && k.pass;
}

}  // namespace verify
