// verify/loop/run_data.hpp — what one closed-loop run produced: the sampled record, the design it
// ran, the solver's statistics and, once judged, its checks. Filled by the loop (verify/loop/),
// judged by verify/checks/, written by verify/run/run.cpp (qsfv-run/2 HDF5 and the JSON summary).
#pragma once

#include "registry/trait.hpp"
#include "verify/config/actuator.hpp"
#include "verify/robust/disturbance.hpp"

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <complex>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace verify {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct CheckResult {
  std::string name;
  double value = 0;
  double limit = 0;
  std::string relation = "<=";  ///< pass when value <relation> limit
  bool pass = false;
  std::string detail;           ///< human explanation (where/when, per-output values)
  nlohmann::json extra = nlohmann::json::object();  ///< further named numbers for the summary
};

using registry::IndicatorSpec;

struct SolverInfo {
  std::string method;
  double rtol = 0, atol = 0;
  long steps = 0, rhs_evals = 0, err_test_fails = 0, nonlin_iters = 0, root_evals = 0;
  long qsf_evals = 0;  ///< QSF evaluations (RHS, roots and the log, cache hits excluded)
  long qsf_evals_rhs = 0, qsf_evals_roots = 0, qsf_evals_log = 0;  ///< … by the caller that missed the cache
  std::string qsf_engine = "reference";  ///< "compiled" (generated program) or "reference" (generic)
  double wall_s = 0;
};

/// Stateful external controllers (ABI 2): per control sample the state, the library's input and
/// the exact QSF's at that state (with qsfv's own ξ) — what `agreement` compares along the loop.
struct SampleComparisons {
  std::vector<double> t, x, ue, uq;  ///< N, N × n, N × m, N × m (row-major)
};

struct RunData {
  std::string model, scenario, output, source, description;
  std::vector<std::pair<std::string, double>> params;
  std::vector<int> orders;  ///< the QSF's chain orders ρ_i
  /// Per chain: its ρ_i poles, and with integral action the integral pole last.
  std::vector<std::vector<std::complex<double>>> poles;
  /// Integral action: one pole per chain (the augmented chain's extra pole); empty: none. The error
  /// state z is then ζ = per chain [ξ_i, e_i, …, e_i^(ρ_i−1)], ξ_i = ∫ e_i dt.
  std::vector<double> integral_poles;
  RowMatrix K;    ///< m × nz, row i holds chain i's gains in its columns (ξ_i's first)
  RowMatrix Acl;  ///< nz × nz (of ζ with integral action)
  /// Length of chain i's error state: ρ_i, plus 1 with integral action.
  int chain_length(std::size_t i) const { return orders[i] + (integral_poles.empty() ? 0 : 1); }
  std::vector<int> chain_lengths() const {
    std::vector<int> l;
    for (std::size_t i = 0; i < orders.size(); ++i) l.push_back(chain_length(i));
    return l;
  }
  double designed_rate = 0;
  int max_multiplicity = 1;
  SolverInfo solver;

  std::vector<double> t;
  RowMatrix x, u, y, yd, z, z_lin, rotor;  ///< u: what the controller commands; rotor: its Ω̃² (rotor models)
  RowMatrix u_applied;  ///< what the plant gets after the actuator (= u for the ideal one)
  SampleComparisons compared;  ///< stateful external controllers only
  RowMatrix u_qsf;      ///< replay of a log: the exact QSF's input at each logged state (0 where not evaluable)
  RowMatrix yd_derivatives;  ///< N × m·C: y_d,i^(k) at column i·C + k, what the controller used
  std::vector<double> x0;    ///< the initial state (the scenario's, or computed "on_reference")
  bool x0_on_reference = false;
  RowMatrix bodies;          ///< N × 3B: positions of body_names (models with body_positions)
  std::vector<std::string> body_names;
  std::vector<registry::Coordinate> states, inputs, outputs;  ///< names, units, meanings of x, u, y
  std::vector<IndicatorSpec> indicators;
  std::string frame;                      ///< coordinate frame of x and y (the model's trait)
  registry::InputCheckSpec input_check;   ///< how the inputs check judges realizability (the model's trait)
  std::vector<std::string> input_names;   ///< the model's input names
  std::vector<double> input_quantity;     ///< bound-checked models: the bounded quantity per sample
  std::map<std::string, std::vector<double>> margins;
  std::vector<double> energy_residual;  ///< SLS only

  /// The loop: "continuous" (the ideal loop) or e.g. "ZOH 50 Hz, delay 1 period"; with model mismatch
  /// ", plant m_L = 0.192 (controller 0.16)". linearity and decay are checked only in the ideal loop.
  std::string loop = "continuous";
  bool ideal = true;
  double control_rate = 0, control_delay = 0;
  ActuatorKind actuator = ActuatorKind::ideal;
  int airmode = 0;                 ///< px4: MC_AIRMODE (0 disabled, 1 roll/pitch, 2 roll/pitch/yaw)
  std::vector<std::pair<std::string, double>> plant_params;  ///< plant values that differ from the controller's
  long control_samples = 0;  ///< QSF evaluations of the sampled controller
  std::string controller = "qsfv exact QSF";  ///< or the external library and its version
  double rotor_lag = 0;      ///< rotor time constant [s] (px4 actuator), 0 = none
  DisturbanceSpec disturbance;  ///< wind, gusts, drag, noise of the run (enabled = false: none)
  double gust_airspeed = 0;     ///< the airspeed [m/s] the Dryden field is flown through (planned_airspeed)

  bool completed = false;    ///< reached the final time
  std::string stop_reason;   ///< why it stopped early (indicator, chart, singularity)
  double t_end = 0;
  std::vector<CheckResult> checks;
  bool pass = false;
  nlohmann::json provenance = nlohmann::json::object();  ///< see RunOptions::provenance
  std::string config_hash;  ///< of everything that determines the run (refuses silent overwrites)
};

}  // namespace verify
