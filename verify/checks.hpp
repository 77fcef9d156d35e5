// verify/checks.hpp — the checks of a verification run (README "What each check means").
//
//   linearity  max_t ‖z̃(t) − e^{A_cl t} z̃(0)‖∞ / max(1, ‖z̃(0)‖∞): the loop is exactly linear in z̃
//   decay      measured exponential rate of z̃ per chain (fit of e^{−λt}·polynomial) vs the designed
//              rate from the poles; also the time to 2 % of the initial error
//   tracking   final and RMS output error per output
//   inputs     SLS: ū, τ ranges and PX4 rotor commands Ω̃² inside [0, 1]; car: |v|, |γ_φ|, |φ|
//   margins    minimum of every QSF domain indicator along the run vs its threshold
//   energy     SLS: E(t) − E(0) − ∫ P dt, P = −ū (R n3)·v_Q + τ·ω, relative to the energy exchanged
#pragma once

#include "verify/run.hpp"

#include <Eigen/Core>

#include <vector>

namespace verify {

/// z_lin(t_k) = e^{A t_k} z0 for every sample time.
RowMatrix linear_prediction(const Eigen::MatrixXd& A, const Eigen::VectorXd& z0, const std::vector<double>& t);

/// Fit ‖z(t)‖² ≈ Q(t) e^{−2λt} (Q a polynomial of degree 2·(mult−1)) on samples where ‖z‖ is
/// above `floor`·‖z(0)‖; returns λ. Exact for a chain whose poles all equal −λ.
double fit_decay_rate(const std::vector<double>& t, const std::vector<double>& norm2, int multiplicity,
                      double rate_guess, double floor = 1e-4);

/// Fill run.checks and run.pass from the sampled data. `energy` (E(t) − E(0)) is null when the
/// model has no energy check.
void compute_checks(RunData& run, const Scenario& sc, const std::vector<double>* energy);

/// Default limits of the checks (overridable by a scenario's "limits").
double default_limit(const std::string& model, const std::string& key);

}  // namespace verify
