// verify/checks/checks.hpp — the checks of a verification run (README "What each check means").
//
//   linearity  max_t ‖z̃(t) − e^{A_cl t} z̃(0)‖∞ / max(1, ‖z̃(0)‖∞): the loop is exactly linear in z̃
//   decay      per chain, (a) the poles of A_cl's block against the claimed design (algebraic,
//              well-conditioned for repeated poles) and (b) the logged decay rate of ‖z̃_i‖ against
//              the claimed design's own envelope e^{A t} z̃_i(0) on the same window
//              (verify/checks/decay.hpp); value = the worst chain's relative deviation; also t_2pct
//   tracking   final and RMS output error per output
//   inputs     SLS: ū, τ ranges and PX4 rotor commands Ω̃² inside [0, 1]; car: |v|, |γ_φ|, |φ|
//   margins    minimum of every QSF domain indicator along the run vs its threshold
//   energy     SLS: E(t) − E(0) − ∫ P dt, P = −ū (R n3)·v_Q + τ·ω, relative to the energy exchanged
#pragma once

#include "verify/config/scenario.hpp"
#include "verify/loop/run_data.hpp"

#include <Eigen/Core>

#include <vector>

namespace verify {

/// z_lin(t_k) = e^{A t_k} z0 for every sample time.
RowMatrix linear_prediction(const Eigen::MatrixXd& A, const Eigen::VectorXd& z0, const std::vector<double>& t);

/// Fill run.checks and run.pass from the sampled data. `energy` (E(t) − E(0)) is null when the
/// model has no energy check; `energy0` = E(0), the total mechanical energy at the start (kinetic
/// + potential about the frame's origin), one of the scales the energy residual is judged against.
void compute_checks(RunData& run, const Scenario& sc, const std::vector<double>* energy, double energy0 = 0);
/// Robustness runs (not run.ideal): `degradation` = max over the run of |y − y_ideal|, the
/// departure from the ideal loop (continuous, nominal plant) of the same scenario (limit
/// "degradation", default 0.05 in the outputs' units); recomputes run.pass.
void add_degradation_check(RunData& run, const RunData& ideal, const Scenario& sc,
                           const std::string& yardstick = "the ideal loop (continuous, nominal plant)");

/// `tracking_final`: per output the final |y − y_d| (value: the worst), RMS, the error after the
/// designed settling time and over the run; fails an incomplete run. Also replay's, on a log.
void check_tracking(RunData& run, const Scenario& sc);
/// `margins`: the smallest (indicator minimum / threshold) along run.margins; fails an incomplete
/// run. Also replay's, on a log.
void check_margins(RunData& run);

/// The unit of a check's value and limit, for tables: "s" (completed), the worst output's unit
/// (tracking_final), the outputs' units (tracking_rms, degradation: "m" or "m or rad" when they
/// differ), the bounded quantity's (inputs of a bound model, e.g. "rad"), "rel." for relative
/// measures (linearity, decay, energy, agreement), "ratio" (margins), "of capacity" (inputs of a
/// rotor model), "of the run" (saturation); "-" for a check it does not know.
std::string check_unit(const CheckResult& c, const RunData& run);

/// The limit of check `key` in a run: the scenario's override, else the default.
double limit_of(const Scenario& sc, const RunData& run, const std::string& key);
/// Default limits of the checks (overridable by a scenario's "limits").
double default_limit(const std::string& model, const std::string& key);

}  // namespace verify
