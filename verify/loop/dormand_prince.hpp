// verify/loop/dormand_prince.hpp — qsfv's own Dormand–Prince 5(4) integrator: the sampled loop's
// (Method::erk of cvode.hpp; Cvode hands Method::erk to this class).
//
// Why not ARKODE's ERKStep, which has the same table (Method::arkode_erk, kept as the cross-check):
// a sampled loop restarts the integrator at every input change and takes about one step per
// sample interval, so what costs is the work *around* a step — ERKStep's reset (initial setup, a
// root-function evaluation at the restart point), N_Vector operations through function pointers,
// its root-finding bookkeeping — not the 6 RHS evaluations of the step itself. Measured on the
// 250 Hz figure8 loop (perf, docs/performance.md): ERKStep's own work was ~40 % of the loop. This
// class does the same arithmetic on plain arrays allocated once, takes the root values at a
// restart from the caller (the sampled loop has just computed them to check the new input), and
// allocates nothing while integrating.
//
// The method (Dormand & Prince 1980; Hairer, Nørsett & Wanner, Solving ODEs I, §II.5 and the code
// DOPRI5): 7 stages, the last one the first of the next step (FSAL), a 5th-order solution with a
// 4th-order embedded error estimate, and a PI step-size controller (β = 0.04, safety 0.9, the step
// changes by a factor in [0.2, 10]). The error is SUNDIALS' weighted RMS norm with weights
// 1/(rtol·|y_i| + atol) at the start of the step, accepted when ≤ 1 — the tolerances mean what
// they mean for CVODE. Every advance lands on tout exactly (no stage is evaluated past it: all
// Dormand–Prince nodes c_i lie in [0, 1]). Roots are located by the Illinois algorithm as CVODE
// does (tolerance 100·ε·(|t| + |h|)), on the step's cubic Hermite interpolant through
// (y_n, F_n, y_{n+1}, F_{n+1}) — the same dense output ERKStep was configured with.
//
// Root semantics: g_i is watched from the first point where it is nonzero; a crossing is a sign
// change, or g_i becoming exactly 0, between the watched value and the next one, in the direction
// OdeSystem::root_direction allows. After a root the integration continues from the root (where
// the crossing functions already have their new sign) with the interpolant's state there — O(h⁴),
// less accurate than the steps (~1e-9 at rtol 1e-10), where CVODE continues from its step's end:
// qsfv's loops stop at a root, so nothing of theirs continues past one.
//
// Failure: an OdeSystem exception propagates as is; otherwise CvodeError with function
// "DormandPrince" and DP_TOO_MUCH_WORK (more than max_steps steps in one call), DP_ERR_FAILURE
// (the step size fell below what t can resolve), DP_RHSFUNC_FAIL (rhs < 0), DP_FIRST_RHSFUNC_ERR
// (rhs > 0 at the start point), DP_REPTD_RHSFUNC_ERR (10 recoverable rhs failures in a row),
// DP_RTFUNC_FAIL (roots ≠ 0) or, at construction, DP_ILL_INPUT (tolerances not finite, rtol < 0 or
// atol ≤ 0). (t(), y()) stay the last accepted step's.
#pragma once

#include "verify/loop/cvode.hpp"

#include <array>
#include <span>
#include <vector>

namespace verify {

class DormandPrince {
 public:
  /// @param y0  system.dim() values (checked by the caller, Cvode)
  DormandPrince(OdeSystem& system, double t0, std::span<const double> y0, const CvodeOptions& options);

  /// Integrates to tout ≥ t() (landing on it) or to the first root crossing before it.
  StepResult advance_to(double tout);

  /// Restarts from (t0, y0), keeping the step size (the point of a one-step method); statistics
  /// restart. g0: the root functions' values at (t0, y0) if the caller knows them (then they are
  /// not evaluated again), else empty.
  void reinit(double t0, std::span<const double> y0, std::span<const double> g0 = {});

  double t() const noexcept { return t_; }
  std::span<const double> y() const noexcept { return y_; }
  CvodeStats stats() const;

 private:
  int rhs(double t, const double* y, double* f);  // counted; > 0 recoverable, < 0 throws
  void roots(double t, const double* y, double* g);
  double initial_step(double tout);
  int step(double t_end, double h, double& err);  // fills ynew_, k_[1..6]; 0 or a recoverable rhs code
  void error_weights();
  bool crosses(int i, double lo, double hi) const;
  bool any_crossing(const std::vector<double>& lo, const std::vector<double>& hi) const;
  void interpolate(double t0, double h, double t, double* out) const;
  StepResult locate_root(double t0, double t1);
  void accept(double t_end);

  OdeSystem& system_;
  CvodeOptions opts_;
  int n_ = 0, nroots_ = 0;
  double t_ = 0;
  double h_ = 0;             // the next step size to try; 0: not chosen yet
  double facold_ = 1e-4;     // the PI controller's previous error
  bool fsal_ = false;        // k_[0] holds F(t_, y_)
  bool g_known_ = false;     // g_lo_ holds g(t_, y_)
  bool rejected_ = false;    // the last step attempt was rejected
  std::vector<double> y_, ynew_, ytmp_, w_;
  std::array<std::vector<double>, 7> k_;
  std::vector<double> g_lo_, g_hi_, g_a_, g_b_, g_mid_;
  std::vector<int> direction_;
  CvodeStats st_;
};

}  // namespace verify
