// verify/loop/cvode.hpp — the integrators behind one interface: SUNDIALS CVODE (the continuous
// loop), qsfv's own Dormand–Prince 5(4) (Method::erk, the sampled loop; dormand_prince.hpp) and
// ARKODE's ERKStep with the same table (Method::arkode_erk, its cross-check). This is the one
// place qsfv calls SUNDIALS (README "Architecture").
//
// Integrates an ODE system  ẏ = F(t, y),  y(t0) = y0,  y ∈ ℝⁿ  with CVODE (serial N_Vector),
// optionally stopping where one of the root functions g_i(t, y) crosses zero (used to stop a
// closed-loop run that leaves the QSF domain). Everything SUNDIALS allocates is owned by a
// `Cvode` object and released in reverse order of creation; every SUNDIALS call is checked.
//
// Example — y' = −2y from y(0) = 1, sampled at t = 0, 0.1, …, 1:
//
//     struct Decay final : verify::OdeSystem {
//       int dim() const override { return 1; }
//       int rhs(double, const double* y, double* ydot) override { ydot[0] = -2 * y[0]; return 0; }
//     };
//     Decay sys;
//     double y[1] = {1.0};
//     verify::Cvode cv(sys, 0.0, y, {.method = verify::Method::adams, .rtol = 1e-10});
//     for (int k = 0; k <= 10; ++k) cv.advance_to(0.1 * k, y);   // y[0] ≈ exp(−0.2 k)
//     verify::CvodeStats s = cv.stats();                           // steps, RHS calls, …
//
// Method and solvers:
//   * Method::adams (default): variable-order Adams–Moulton (orders 1–12), the method for a
//     smooth, non-stiff closed loop. Its implicit corrector is solved by fixed-point
//     (functional) iteration: for a non-stiff problem at tight tolerances the step size is
//     limited by accuracy, so h·‖∂F/∂y‖ ≪ 1 and the iteration contracts in 1–3 sweeps. It needs
//     no Jacobian, so it costs exactly one RHS evaluation per iteration — no n extra
//     evaluations per difference-quotient Jacobian and no O(n³) LU — and the RHS (a QSF
//     evaluation propagating Taylor jets) is the expensive part here. If the loop turns out to
//     be stiff (very fast poles), fixed point shows it as `nonlin_conv_fails` and tiny steps:
//     select Method::bdf, or NonlinearSolver::newton.
//   * Method::bdf: variable-order BDF (orders 1–5) with Newton iteration on a dense
//     SUNMatrix + dense SUNLinearSolver; the Jacobian is formed by CVODE's difference
//     quotients (n extra RHS calls each time, counted in `lin_rhs_evals`).
//
// Errors: every failing SUNDIALS call throws `CvodeError`, whose message names the function
// and the flag (`CVodeGetReturnFlagName`) and carries CVODE's own message (captured by an
// error handler — nothing is printed to stderr). An exception thrown by `OdeSystem::rhs` or
// `OdeSystem::roots` never unwinds through C: it is caught in the trampoline, CVODE is told the
// call failed unrecoverably, and the original exception is rethrown from `advance_to`.
//
// SUNDIALS versions: written for 6.4 (Debian 12); the calls that changed in 7.x (context
// creation, error handlers) are guarded on SUNDIALS_VERSION_MAJOR inside cvode.cpp. The
// header includes no SUNDIALS header.
//
// Threads: a Cvode owns its own SUNContext; distinct Cvode objects may run concurrently (e.g.
// in an OpenMP sweep). One object must not be used from two threads at once.
#pragma once

#include <limits>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace verify {

namespace detail {
struct CvodeState;  // defined in cvode.cpp; keeps SUNDIALS headers out of this header
}

/// The integration method: CVODE's linear multistep families, or an explicit Runge–Kutta pair.
enum class Method {
  adams,  ///< Adams–Moulton, orders 1–12: smooth, non-stiff problems (the closed loop).
  bdf,    ///< Backward differentiation formulas, orders 1–5: stiff problems.
  /// Not CVODE: qsfv's own Dormand–Prince 5(4) (7 stages, first same as last; class
  /// DormandPrince, dormand_prince.hpp), the sampled loop's integrator. A one-step method:
  /// `reinit` keeps the step size, so a restart at every input change costs one RHS evaluation,
  /// where CVODE restarts its history at order 1 with a tiny step. Every `advance_to` lands on
  /// tout exactly and never evaluates F beyond it. Roots are located on the step's cubic Hermite
  /// interpolant (less accurate in t than the steps: < 5e-9 s at rtol 1e-10, tests/erk_test.cpp).
  /// Errors name the function "DormandPrince" and DP_* flags (dormand_prince.hpp).
  erk,
  /// ARKODE's ERKStep with the same Dormand–Prince table and cubic dense output: Method::erk's
  /// second implementation (tests/erk_test.cpp compares them), slower per restart (verify_bench).
  arkode_erk,
};

/// How the implicit corrector equation of each step is solved.
enum class NonlinearSolver {
  automatic,    ///< fixed_point for Method::adams, newton for Method::bdf (see the file comment).
  fixed_point,  ///< functional iteration; no Jacobian, no linear solver.
  newton,       ///< Newton with a dense difference-quotient Jacobian and a dense LU solver.
};

/// Integrator settings. All fields have the defaults the verification runs use.
struct CvodeOptions {
  Method method = Method::adams;
  NonlinearSolver nonlinear = NonlinearSolver::automatic;
  double rtol = 1e-10;  ///< relative tolerance (scalar), CVodeSStolerances
  double atol = 1e-12;  ///< absolute tolerance (scalar, every component)
  /// Maximum internal steps in *one* `advance_to` call (CVODE's mxstep; counted by the wrapper
  /// for the ERKs); exceeding it throws CvodeError with CV_TOO_MUCH_WORK (DP_ / ARK_TOO_MUCH_WORK). 0 selects
  /// CVODE's default (500), for ERK too.
  long max_steps = 1'000'000;
  double max_step = 0;  ///< largest step size |h|; 0 = unlimited
  /// CVODE never steps past this time (CVodeSetStopTime), so F is never evaluated beyond it —
  /// use it when F is undefined after the end of the run. Infinity = no stop time.
  /// `advance_to(tout)` with tout beyond the stop time is an error.
  double stop_time = std::numeric_limits<double>::infinity();
};

/// Solver statistics (CVodeGet*), cumulative since construction or the last `reinit`.
struct CvodeStats {
  long steps = 0;              ///< internal steps taken
  long rhs_evals = 0;          ///< RHS calls by the integrator (excludes lin_rhs_evals)
  long lin_rhs_evals = 0;      ///< RHS calls for difference-quotient Jacobians (= dim·jac_evals)
  long jac_evals = 0;          ///< Jacobian evaluations (Newton only)
  long lin_setups = 0;         ///< linear-solver setups (Newton only)
  long err_test_fails = 0;     ///< steps rejected by the local error test
  long nonlin_iters = 0;       ///< nonlinear (corrector) iterations
  long nonlin_conv_fails = 0;  ///< nonlinear solver convergence failures
  long root_evals = 0;         ///< root-function evaluations
  long roots_found = 0;        ///< `advance_to` calls that returned StepStatus::root_found
  int last_order = 0;          ///< method order used on the last step
  double last_step = 0;        ///< size of the last internal step
  double t = 0;                ///< time of the last returned solution (Cvode::t())
  double wall_s = 0;           ///< wall-clock seconds spent inside CVode() calls
};

/// A failed SUNDIALS call. what() reads
/// "CVode failed: CV_RHSFUNC_FAIL (-8): At t = 0.5, the right-hand side routine failed …".
class CvodeError : public std::runtime_error {
 public:
  /// @param function   the SUNDIALS function that failed, e.g. "CVode"
  /// @param flag       its return value
  /// @param flag_name  the symbolic name of `flag`, e.g. "CV_RHSFUNC_FAIL" (or "NULL")
  /// @param detail     the message CVODE reported for it (may be empty)
  CvodeError(std::string function, int flag, std::string flag_name, std::string detail);

  const std::string& function() const noexcept { return function_; }
  int flag() const noexcept { return flag_; }
  const std::string& flag_name() const noexcept { return flag_name_; }
  const std::string& detail() const noexcept { return detail_; }

 private:
  std::string function_;
  int flag_;
  std::string flag_name_;
  std::string detail_;
};

/// The ODE ẏ = F(t, y) and optional root functions g(t, y) ∈ ℝᵏ, as CVODE sees them.
///
/// Implementations keep whatever workspace they need (preallocated, as a member); `rhs` and
/// `roots` are called on the hot path and must not allocate. The Cvode holding a reference to
/// an OdeSystem may call it from `advance_to` only.
class OdeSystem {
 public:
  virtual ~OdeSystem() = default;

  /// n, the state dimension (> 0). Read once, at construction of the Cvode.
  virtual int dim() const = 0;

  /// k, the number of root functions (≥ 0). Read once, at construction of the Cvode.
  virtual int num_roots() const { return 0; }

  /// Which crossings of g_i stop the integration: +1 only increasing (g_i goes − → +),
  /// −1 only decreasing, 0 both (default). Read once, at construction of the Cvode.
  virtual int root_direction(int /*i*/) const { return 0; }

  /// ydot[0..n) = F(t, y[0..n)).
  /// @return 0 on success;
  ///         > 0 for a recoverable failure: CVODE retries with a smaller step (e.g. a trial
  ///         point left the model's chart). If F keeps failing beyond some time, CVODE creeps up
  ///         to it and ends with CV_TOO_MUCH_WORK — stop before such a boundary with a root
  ///         function instead;
  ///         < 0 for an unrecoverable failure: `advance_to` throws CvodeError with
  ///         CV_RHSFUNC_FAIL (with either nonlinear solver; see the 6.x note in cvode.cpp).
  ///         Throwing is allowed and equivalent to returning −1, except that `advance_to`
  ///         rethrows the exception itself.
  virtual int rhs(double t, const double* y, double* ydot) = 0;

  /// g[0..k) = g(t, y). Same return convention as `rhs` (but any nonzero value is fatal).
  virtual int roots(double /*t*/, const double* /*y*/, double* /*g*/) { return 0; }
};

/// Outcome of one `advance_to` call.
enum class StepStatus {
  reached,     ///< the solution at tout was returned
  root_found,  ///< a root function crossed zero before tout; the solution at that time returned
};

/// One root function that crossed zero.
struct RootCrossing {
  int index;      ///< which g_i, 0-based
  int direction;  ///< +1: g_i was increasing through zero, −1: decreasing
};

/// Result of `advance_to`: where the solution returned lives and why the call stopped.
struct StepResult {
  StepStatus status = StepStatus::reached;
  double t = 0;                      ///< time of the returned solution (tout, or the root)
  std::vector<RootCrossing> roots;   ///< the crossings at t (empty unless root_found)

  bool root_found() const noexcept { return status == StepStatus::root_found; }
};

/// RAII owner of one CVODE integration (SUNContext, N_Vector, optional dense SUNMatrix and
/// SUNLinearSolver, SUNNonlinearSolver, CVODE memory), set up in the order of the SUNDIALS
/// examples and torn down in reverse. Non-copyable; movable (a moved-from Cvode may only be
/// destroyed or assigned to). `system` must outlive the Cvode.
class Cvode {
 public:
  /// Sets up CVODE for `system` from (t0, y0).
  /// @param y0  the initial state, size system.dim() (std::invalid_argument otherwise)
  /// @throws CvodeError if a SUNDIALS call fails (e.g. negative tolerances: CVodeSStolerances)
  Cvode(OdeSystem& system, double t0, std::span<const double> y0, const CvodeOptions& options = {});
  /// Same, with y0 pointing to system.dim() values.
  Cvode(OdeSystem& system, double t0, const double* y0, const CvodeOptions& options = {});
  ~Cvode();

  Cvode(Cvode&&) noexcept;
  Cvode& operator=(Cvode&&) noexcept;
  Cvode(const Cvode&) = delete;
  Cvode& operator=(const Cvode&) = delete;

  /// Integrates to `tout` (CV_NORMAL: CVODE steps past tout, unless stop_time forbids it, and
  /// interpolates) or to the first root crossing before it, whichever comes first. Calling it
  /// again after a root continues the integration. tout == t() returns the current solution
  /// without stepping (so the sample at t0 can be taken the same way as all others).
  /// @param y_out  receives the solution at result.t, dim() values; may be nullptr (then read
  ///               it with y()).
  /// @throws CvodeError naming "CVode" and the flag on failure (CV_TOO_MUCH_WORK,
  ///         CV_RHSFUNC_FAIL, CV_CONV_FAILURE, …); the exception thrown by the OdeSystem if it
  ///         threw; std::invalid_argument if tout is not finite or beyond stop_time.
  ///         After an exception CVODE and DormandPrince still hold their last successful step
  ///         (t(), y() are that step's); ERKStep's t(), y() are the start of the failed call while
  ///         its internal state is its last successful step — with any, call reinit() to start over.
  ///         Method::erk integrates forward only (tout < t(): std::invalid_argument).
  StepResult advance_to(double tout, double* y_out);
  /// Same, with y_out of size dim() (std::invalid_argument otherwise).
  StepResult advance_to(double tout, std::span<double> y_out);

  /// Restarts from (t0, y0) with the same system, options and solvers (CVodeReInit); resets
  /// the statistics. Cheaper than constructing a new Cvode for every run of a sweep.
  /// g0: the root functions' values at (t0, y0), num_roots() of them, when the caller has just
  /// computed them — Method::erk then does not evaluate them again (the sampled loop's restart);
  /// the SUNDIALS methods evaluate their own.
  void reinit(double t0, std::span<const double> y0, std::span<const double> g0 = {});

  int dim() const noexcept;
  /// Time of the solution last returned (t0 right after construction or reinit).
  double t() const noexcept;
  /// The solution at t(), dim() values; valid until the next advance_to/reinit.
  std::span<const double> y() const noexcept;
  const CvodeOptions& options() const noexcept;

  /// Current statistics. @throws CvodeError if a CVodeGet* call fails.
  CvodeStats stats() const;

  /// Warnings CVODE issued (e.g. "t + h = t on the next step"), oldest first, at most 100;
  /// they are recorded here instead of being printed.
  const std::vector<std::string>& warnings() const noexcept;

 private:
  std::unique_ptr<detail::CvodeState> impl_;
};

}  // namespace verify
