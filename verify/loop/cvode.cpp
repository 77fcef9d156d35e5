// verify/loop/cvode.cpp — RAII wrapper around SUNDIALS CVODE; see cvode.hpp for the contract.
//
// Set-up follows the fixed order of the SUNDIALS examples (cvRoberts_dns.c):
//   SUNContext → N_Vector y → CVodeCreate → error handler, user data → CVodeInit →
//   tolerances and limits → roots → (dense SUNMatrix + dense SUNLinearSolver | fixed-point
//   SUNNonlinearSolver) → integration loop (advance_to) → statistics.
// Teardown (CvodeState::~CvodeState) runs in the reverse order. Every call is checked; the
// exception names the function and the flag.
//
// SUNDIALS 6.4 vs 7.x differences handled here (guarded on SUNDIALS_VERSION_MAJOR):
//   * SUNContext_Create takes a `void*` communicator (NULL) in 6.x, a SUNComm
//     (SUN_COMM_NULL) in 7.x.
//   * Error messages: 6.x delivers them per integrator through CVodeSetErrHandlerFn (errors
//     and warnings, code CV_WARNING); 7.x removed that function — errors go to the context's
//     handler stack (SUNContext_ClearErrHandlers + SUNContext_PushErrHandler) and warnings to
//     the SUNLogger.
// Quirk common to both: CVodeGetReturnFlagName / CVodeGetLinReturnFlagName return a string
// allocated with malloc that the caller must free.
//
// Quirk of 6.x (fixed in 7.x): SUNNonlinSolSolve_FixedPoint `break`s out of its loop when the
// system function fails and then reports SUN_NLS_CONV_RECVR, so an *unrecoverable* RHS failure
// (negative return) inside the Adams corrector is treated as a recoverable convergence
// failure: CVODE shrinks the step and retries, creeping up to the failure point until it
// runs out of steps (CV_TOO_MUCH_WORK after up to max_steps steps). We therefore make RHS
// failure sticky: after the OdeSystem returns < 0 or throws, every further RHS call in that
// advance_to fails at once without calling the OdeSystem, CVODE gives up within maxncf (10)
// attempts, and advance_to reports CV_RHSFUNC_FAIL (or rethrows) whatever flag CVODE returned.
#include "verify/loop/cvode.hpp"

#include "verify/loop/dormand_prince.hpp"

#include <arkode/arkode_erkstep.h>
#include <cvode/cvode.h>
#include <cvode/cvode_ls.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sundials/sundials_types.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <sstream>
#include <utility>

#ifndef SUNDIALS_VERSION_MAJOR
#error "sundials_config.h did not define SUNDIALS_VERSION_MAJOR"
#endif
#if SUNDIALS_VERSION_MAJOR < 6
#error "qsfv needs SUNDIALS >= 6 (SUNContext)"
#endif

namespace verify {

namespace {

constexpr std::size_t max_warnings = 100;

// Copies and frees a flag name returned by CVodeGet*ReturnFlagName (malloc'd by SUNDIALS).
std::string take_flag_name(char* name) {
  std::string s = name != nullptr ? name : "UNKNOWN_FLAG";
  std::free(name);  // NOLINT(cppcoreguidelines-no-malloc): SUNDIALS allocated it with malloc
  return s;
}

std::string cvode_flag_name(int flag) { return take_flag_name(CVodeGetReturnFlagName(flag)); }
std::string erk_flag_name(int flag) { return take_flag_name(ERKStepGetReturnFlagName(flag)); }

// The ERKStep path relies on ARKODE's return codes meaning what CVODE's do.
static_assert(ARK_ROOT_RETURN == CV_ROOT_RETURN && ARK_RHSFUNC_FAIL == CV_RHSFUNC_FAIL && ARK_WARNING == CV_WARNING);
std::string cvls_flag_name(int flag) { return take_flag_name(CVodeGetLinReturnFlagName(flag)); }

}  // namespace

CvodeError::CvodeError(std::string function, int flag, std::string flag_name, std::string detail)
    : std::runtime_error([&] {
        std::ostringstream os;
        os << function << " failed: " << flag_name << " (" << flag << ")";
        if (!detail.empty()) os << ": " << detail;
        return os.str();
      }()),
      function_(std::move(function)),
      flag_(flag),
      flag_name_(std::move(flag_name)),
      detail_(std::move(detail)) {}

namespace detail {

/// Everything one integration owns. Lives on the heap so its address — given to CVODE as user
/// data and error-handler data — survives moves of the Cvode.
struct CvodeState {
  OdeSystem* system = nullptr;
  CvodeOptions opts;
  int n = 0;       // state dimension
  int nroots = 0;  // number of root functions

  // SUNDIALS objects, in order of creation (destroyed in reverse by ~CvodeState).
  SUNContext ctx = nullptr;
  N_Vector y = nullptr;            // initial state, then CVODE's output vector
  SUNMatrix A = nullptr;           // dense Jacobian (Newton only)
  SUNLinearSolver LS = nullptr;    // dense LU (Newton only)
  SUNNonlinearSolver NLS = nullptr;  // fixed point (Adams default); Newton uses CVODE's own
  void* mem = nullptr;             // CVODE memory, or ERKStep's (Method::arkode_erk)
  bool erk = false;                // mem is ERKStep's
  std::unique_ptr<DormandPrince> dp;  // Method::erk: qsfv's own integrator, no SUNDIALS object
  CvodeStats erk_base;             // ERKStep's counters at the last reset (ERKStepReset keeps them)
  long root_calls = 0;             // root-function calls (ERKStep's own counter is unreliable in 6.4, see erk_stats)

  double t = 0;                     // time of the solution in y
  std::vector<int> rootsfound;      // CVodeGetRootInfo workspace, size nroots
  std::vector<double> y_before;     // ERKStep: the solution at the start of advance_to (see evolve_erk)
  std::exception_ptr pending;       // exception thrown by the OdeSystem during CVode()
  bool rhs_failed = false;          // the RHS failed unrecoverably in this CVode() call
  double rhs_fail_t = 0;            // ... at this time
  int rhs_fail_code = 0;            // ... with this return value (-1 if it threw)
  std::string message;              // last error message CVODE reported
  std::vector<std::string> warnings;
  long roots_found = 0;
  double wall_s = 0;

  CvodeState() = default;
  CvodeState(const CvodeState&) = delete;
  CvodeState& operator=(const CvodeState&) = delete;

  ~CvodeState() {
    // CVodeFree first: it detaches (but does not free) the user-supplied NLS and LS.
    if (mem != nullptr) erk ? ERKStepFree(&mem) : CVodeFree(&mem);
    if (NLS != nullptr) SUNNonlinSolFree(NLS);
    if (LS != nullptr) SUNLinSolFree(LS);
    if (A != nullptr) SUNMatDestroy(A);
    if (y != nullptr) N_VDestroy(y);
    if (ctx != nullptr) SUNContext_Free(&ctx);
  }

  bool uses_newton() const { return LS != nullptr; }

  [[noreturn]] void fail(const char* function, int flag, std::string flag_name) {
    throw CvodeError(function, flag, std::move(flag_name), std::exchange(message, {}));
  }
  /// CVODE functions: success is CV_SUCCESS (0) or a positive informational return.
  void check(int flag, const char* function) {
    if (flag < 0) fail(function, flag, flag_name(flag));
  }
  std::string flag_name(int flag) const { return erk ? erk_flag_name(flag) : cvode_flag_name(flag); }
  /// CVLS functions (cvode_ls.h): CVLS_SUCCESS or a negative CVLS_* flag.
  void check_ls(int flag, const char* function) {
    if (flag != CVLS_SUCCESS) fail(function, flag, cvls_flag_name(flag));
  }
  /// SUNContext functions: 0 on success (an int in 6.x, a SUNErrCode in 7.x).
  void check_sun(int code, const char* function) {
    if (code != 0) fail(function, code, "SUNDIALS error code");
  }
  /// Constructors returning NULL on failure (allocation, or CVODE rejected an argument).
  template <typename P>
  P check_ptr(P p, const char* function) {
    if (p == nullptr) fail(function, 0, "NULL");
    return p;
  }
};

}  // namespace detail

namespace {

using detail::CvodeState;

// Callbacks handed to C. They never let a C++ exception escape into CVODE: the exception is stored and
// rethrown by advance_to after CVode() returns.

int qsfv_cvode_rhs(sunrealtype t, N_Vector y, N_Vector ydot, void* user_data) {
  auto* s = static_cast<CvodeState*>(user_data);
  if (s->rhs_failed) return -1;  // sticky failure, see the 6.x fixed-point quirk above
  int ret = 0;
  try {
    ret = s->system->rhs(t, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot));
  } catch (...) {
    s->pending = std::current_exception();
    ret = -1;
  }
  if (ret < 0) {
    s->rhs_failed = true;
    s->rhs_fail_t = t;
    s->rhs_fail_code = ret;
  }
  return ret;
}

int qsfv_cvode_roots(sunrealtype t, N_Vector y, sunrealtype* g, void* user_data) {
  auto* s = static_cast<CvodeState*>(user_data);
  ++s->root_calls;
  try {
    return s->system->roots(t, N_VGetArrayPointer(y), g);
  } catch (...) {
    s->pending = std::current_exception();
    return -1;
  }
}

#if SUNDIALS_VERSION_MAJOR >= 7
// 7.x: context-wide error handler; warnings go to the SUNLogger instead.
void qsfv_cvode_error(int /*line*/, const char* function, const char* /*file*/, const char* msg,
                      SUNErrCode /*code*/, void* data, SUNContext /*ctx*/) {
  auto* s = static_cast<CvodeState*>(data);
  try {
    s->message = std::string(function != nullptr ? function : "?") + ": " +
                 (msg != nullptr ? msg : "");
  } catch (...) {  // out of memory while recording a message: drop it
  }
}
#else
// 6.x: per-integrator handler for errors and warnings (code CV_WARNING).
void qsfv_cvode_error(int code, const char* /*module*/, const char* function, char* msg,
                      void* data) {
  auto* s = static_cast<CvodeState*>(data);
  try {
    std::string text = std::string(function != nullptr ? function : "?") + ": " +
                       (msg != nullptr ? msg : "");
    if (code == CV_WARNING) {
      if (s->warnings.size() < max_warnings) s->warnings.push_back(std::move(text));
    } else {
      s->message = std::move(text);
    }
  } catch (...) {  // out of memory while recording a message: drop it
  }
}
#endif

void copy_in(std::span<const double> from, N_Vector to) {
  std::copy(from.begin(), from.end(), N_VGetArrayPointer(to));
}

void check_initial(const CvodeState& s, double t0, std::span<const double> y0, const char* who) {
  if (y0.size() != static_cast<std::size_t>(s.n)) {
    throw std::invalid_argument(std::string("verify::Cvode::") + who + ": y0 has " +
                                std::to_string(y0.size()) + " values, OdeSystem::dim() is " +
                                std::to_string(s.n));
  }
  if (!std::isfinite(t0)) {
    throw std::invalid_argument(std::string("verify::Cvode::") + who + ": t0 is not finite");
  }
}

std::vector<int> root_directions(const CvodeState& s) {
  std::vector<int> directions(static_cast<std::size_t>(s.nroots));
  for (int i = 0; i < s.nroots; ++i) directions[static_cast<std::size_t>(i)] = s.system->root_direction(i);
  return directions;
}

// Steps 3–6 for CVODE.
void init_cvode(CvodeState& s, double t0) {
  // 3. Integrator memory; capture its messages before anything can fail.
  const int lmm = s.opts.method == Method::bdf ? CV_BDF : CV_ADAMS;
  s.mem = s.check_ptr(CVodeCreate(lmm, s.ctx), "CVodeCreate");
#if SUNDIALS_VERSION_MAJOR < 7
  s.check(CVodeSetErrHandlerFn(s.mem, qsfv_cvode_error, &s), "CVodeSetErrHandlerFn");
#endif
  s.check(CVodeSetUserData(s.mem, &s), "CVodeSetUserData");
  s.check(CVodeInit(s.mem, qsfv_cvode_rhs, t0, s.y), "CVodeInit");

  // 4. Tolerances and limits.
  s.check(CVodeSStolerances(s.mem, s.opts.rtol, s.opts.atol), "CVodeSStolerances");
  s.check(CVodeSetMaxNumSteps(s.mem, s.opts.max_steps), "CVodeSetMaxNumSteps");
  s.check(CVodeSetMaxStep(s.mem, s.opts.max_step), "CVodeSetMaxStep");  // 0 = unlimited
  if (std::isfinite(s.opts.stop_time)) {
    s.check(CVodeSetStopTime(s.mem, s.opts.stop_time), "CVodeSetStopTime");
  }

  // 5. Root functions.
  if (s.nroots > 0) {
    s.check(CVodeRootInit(s.mem, s.nroots, qsfv_cvode_roots), "CVodeRootInit");
    std::vector<int> directions = root_directions(s);
    s.check(CVodeSetRootDirection(s.mem, directions.data()), "CVodeSetRootDirection");
    s.rootsfound.assign(static_cast<std::size_t>(s.nroots), 0);
  }

  // 6. Corrector solver. Fixed point for Adams (non-stiff; see cvode.hpp), Newton with a
  //    dense Jacobian and dense LU for BDF. CVodeInit already attached a Newton solver owned
  //    by CVODE; it only needs the linear solver.
  const bool newton = s.opts.nonlinear == NonlinearSolver::newton ||
                      (s.opts.nonlinear == NonlinearSolver::automatic &&
                       s.opts.method == Method::bdf);
  if (newton) {
    const auto n = static_cast<sunindextype>(s.n);
    s.A = s.check_ptr(SUNDenseMatrix(n, n, s.ctx), "SUNDenseMatrix");
    s.LS = s.check_ptr(SUNLinSol_Dense(s.y, s.A, s.ctx), "SUNLinSol_Dense");
    s.check_ls(CVodeSetLinearSolver(s.mem, s.LS, s.A), "CVodeSetLinearSolver");
  } else {
    s.NLS = s.check_ptr(SUNNonlinSol_FixedPoint(s.y, 0, s.ctx), "SUNNonlinSol_FixedPoint");
    s.check(CVodeSetNonlinearSolver(s.mem, s.NLS), "CVodeSetNonlinearSolver");
  }

}

// Steps 3–5 for ERKStep (no corrector: explicit). Dormand–Prince 5(4), chosen by measurement
// among ARKODE 6.4's tables on the 100 and 250 Hz figure8 loops at rtol 1e-10: one step per
// sample interval there, 7.8 RHS per step; Fehlberg 7(8) took one step too at 17 RHS, Verner
// 6(5) two (docs/performance.md). The stop time is set per advance_to (every tout is landed on).
void init_erk(CvodeState& s, double t0) {
  s.erk = true;
  s.y_before.assign(static_cast<std::size_t>(s.n), 0.0);
  s.mem = s.check_ptr(ERKStepCreate(qsfv_cvode_rhs, t0, s.y, s.ctx), "ERKStepCreate");
#if SUNDIALS_VERSION_MAJOR < 7
  s.check(ERKStepSetErrHandlerFn(s.mem, qsfv_cvode_error, &s), "ERKStepSetErrHandlerFn");
#endif
  s.check(ERKStepSetUserData(s.mem, &s), "ERKStepSetUserData");
  s.check(ERKStepSetTableNum(s.mem, ARKODE_DORMAND_PRINCE_7_4_5), "ERKStepSetTableNum");
  // Cubic Hermite dense output: the default quintic costs extra RHS evaluations at every landing
  // (ERKStep interpolates even at the stop time), and roots stay located to < 5e-9 s at rtol 1e-10
  // (tests/erk_test.cpp); quadratic and linear ones miss that by 50–1000x.
  s.check(ERKStepSetInterpolantDegree(s.mem, 3), "ERKStepSetInterpolantDegree");
  s.check(ERKStepSStolerances(s.mem, s.opts.rtol, s.opts.atol), "ERKStepSStolerances");
  s.check(ERKStepSetMaxStep(s.mem, s.opts.max_step), "ERKStepSetMaxStep");
  if (s.nroots > 0) {
    s.check(ERKStepRootInit(s.mem, s.nroots, qsfv_cvode_roots), "ERKStepRootInit");
    std::vector<int> directions = root_directions(s);
    s.check(ERKStepSetRootDirection(s.mem, directions.data()), "ERKStepSetRootDirection");
    s.rootsfound.assign(static_cast<std::size_t>(s.nroots), 0);
  }
}

// One ERKStep advance, landing on tout exactly: the stop time keeps the last step from passing
// it (and the held input's discontinuity there) and from returning an interpolated solution.
// Step by step (ARK_ONE_STEP): ARK_NORMAL would evaluate the interpolant at tout even when the
// last step lands there (4 % of a 250 Hz run). max_steps bounds the steps of one call, as CVODE's
// mxstep does. On failure ERKStep leaves y at its last successful step but reports the time of
// the stage that failed, so (t, y) would not match: y goes back to the start of the call (s.t).
int evolve_erk(CvodeState& s, double tout, sunrealtype& tret) {
  s.check(ERKStepSetStopTime(s.mem, tout), "ERKStepSetStopTime");
  double* y = N_VGetArrayPointer(s.y);
  std::copy(y, y + s.n, s.y_before.begin());
  int flag = ARK_SUCCESS;
  const long max_steps = s.opts.max_steps > 0 ? s.opts.max_steps : 500;  // 0: CVODE's default, as documented
  for (long k = 0; flag == ARK_SUCCESS; ++k) {
    if (k >= max_steps) {
      s.message = "ERKStepEvolve: " + std::to_string(k) + " steps taken before reaching tout = " + std::to_string(tout);
      flag = ARK_TOO_MUCH_WORK;
      break;
    }
    flag = ERKStepEvolve(s.mem, tout, s.y, &tret, ARK_ONE_STEP);
    if (flag == ARK_SUCCESS && tret >= tout) break;  // (the stop time makes the last step land)
  }
  if (flag < 0) std::copy(s.y_before.begin(), s.y_before.end(), y);
  return flag == ARK_TSTOP_RETURN ? ARK_SUCCESS : flag;
}

// ERKStep's counters since the last reset (see CvodeState::erk_base).
CvodeStats erk_stats(CvodeState& s) {
  CvodeStats st;
  s.check(ERKStepGetNumSteps(s.mem, &st.steps), "ERKStepGetNumSteps");
  s.check(ERKStepGetNumRhsEvals(s.mem, &st.rhs_evals), "ERKStepGetNumRhsEvals");
  s.check(ERKStepGetNumErrTestFails(s.mem, &st.err_test_fails), "ERKStepGetNumErrTestFails");
  // Counted here: in 6.4 ERKStepGetNumGEvals returned garbage (~1e14) from the second ERKStep of
  // a process on (uninitialised memory, it seems), and it restarts at the first step after a reset.
  st.root_evals = s.root_calls;
  sunrealtype h = 0;
  s.check(ERKStepGetLastStep(s.mem, &h), "ERKStepGetLastStep");
  st.steps -= s.erk_base.steps;
  st.rhs_evals -= s.erk_base.rhs_evals;
  st.err_test_fails -= s.erk_base.err_test_fails;
  st.root_evals -= s.erk_base.root_evals;
  st.last_order = 5;  // Dormand–Prince 5(4)
  st.last_step = h;
  st.roots_found = s.roots_found;
  st.t = s.t;
  st.wall_s = s.wall_s;
  return st;
}

}  // namespace

Cvode::Cvode(OdeSystem& system, double t0, const double* y0, const CvodeOptions& options)
    : Cvode(system, t0,
            std::span<const double>(y0, y0 != nullptr ? static_cast<std::size_t>(
                                                            std::max(system.dim(), 0))
                                                      : 0),
            options) {}

Cvode::Cvode(OdeSystem& system, double t0, std::span<const double> y0,
             const CvodeOptions& options)
    : impl_(std::make_unique<CvodeState>()) {
  // If anything below throws, impl_ is destroyed and frees what was created so far.
  CvodeState& s = *impl_;
  s.system = &system;
  s.opts = options;
  s.n = system.dim();
  s.nroots = system.num_roots();
  if (s.n <= 0) {
    throw std::invalid_argument("verify::Cvode: OdeSystem::dim() must be positive, got " +
                                std::to_string(s.n));
  }
  if (s.nroots < 0) {
    throw std::invalid_argument("verify::Cvode: OdeSystem::num_roots() must be >= 0, got " +
                                std::to_string(s.nroots));
  }
  check_initial(s, t0, y0, "Cvode");
  s.t = t0;
  if (options.method == Method::erk) {
    s.dp = std::make_unique<DormandPrince>(system, t0, y0, options);
    return;
  }

  // 1. Context.
#if SUNDIALS_VERSION_MAJOR >= 7
  s.check_sun(SUNContext_Create(SUN_COMM_NULL, &s.ctx), "SUNContext_Create");
  s.check_sun(SUNContext_ClearErrHandlers(s.ctx), "SUNContext_ClearErrHandlers");
  s.check_sun(SUNContext_PushErrHandler(s.ctx, qsfv_cvode_error, &s),
              "SUNContext_PushErrHandler");
#else
  s.check_sun(SUNContext_Create(nullptr, &s.ctx), "SUNContext_Create");
#endif

  // 2. State vector, holding y0.
  s.y = s.check_ptr(N_VNew_Serial(static_cast<sunindextype>(s.n), s.ctx), "N_VNew_Serial");
  copy_in(y0, s.y);

  if (options.method == Method::arkode_erk)
    init_erk(s, t0);
  else
    init_cvode(s, t0);
}

Cvode::~Cvode() = default;
Cvode::Cvode(Cvode&&) noexcept = default;
Cvode& Cvode::operator=(Cvode&&) noexcept = default;

StepResult Cvode::advance_to(double tout, std::span<double> y_out) {
  if (y_out.size() != static_cast<std::size_t>(impl_->n)) {
    throw std::invalid_argument("verify::Cvode::advance_to: y_out has " +
                                std::to_string(y_out.size()) + " values, dim() is " +
                                std::to_string(impl_->n));
  }
  return advance_to(tout, y_out.data());
}

StepResult Cvode::advance_to(double tout, double* y_out) {
  CvodeState& s = *impl_;
  if (!std::isfinite(tout)) {
    throw std::invalid_argument("verify::Cvode::advance_to: tout is not finite");
  }
  if (std::isfinite(s.opts.stop_time)) {
    // Reject tout beyond the stop time, seen from the current time (either direction).
    const double to_stop = s.opts.stop_time - s.t;
    const double to_out = tout - s.t;
    if (to_stop * to_out >= 0 && std::abs(to_out) > std::abs(to_stop)) {
      std::ostringstream os;
      os.precision(17);
      os << "verify::Cvode::advance_to: tout = " << tout << " lies beyond stop_time = "
         << s.opts.stop_time;
      throw std::invalid_argument(os.str());
    }
  }

  if (s.dp) {
    const auto start = std::chrono::steady_clock::now();
    const auto settle = [&] {  // after the call, returned or thrown: its time, and where it left off
      s.wall_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      s.t = s.dp->t();
    };
    StepResult result;
    try {
      result = s.dp->advance_to(tout);
    } catch (...) {
      settle();
      throw;
    }
    settle();
    if (y_out != nullptr) std::copy(s.dp->y().begin(), s.dp->y().end(), y_out);
    return result;
  }
  StepResult result;
  if (tout != s.t) {
    s.pending = nullptr;
    s.rhs_failed = false;
    s.message.clear();
    sunrealtype tret = s.t;
    const auto start = std::chrono::steady_clock::now();
    const int flag = s.erk ? evolve_erk(s, tout, tret) : CVode(s.mem, tout, s.y, &tret, CV_NORMAL);
    s.wall_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    // On failure CVODE's y is the solution at its last successful step, at tret; ERKStep's is
    // too, but its tret is the stage time it failed at, so evolve_erk went back to the start.
    if (!(s.erk && flag < 0)) s.t = tret;

    if (s.pending) std::rethrow_exception(std::exchange(s.pending, nullptr));
    if (flag < 0 && s.rhs_failed) {
      // Report the RHS failure itself, whichever flag CVODE turned it into.
      std::ostringstream os;
      os.precision(17);
      os << "OdeSystem::rhs returned " << s.rhs_fail_code << " (unrecoverable) at t = "
         << s.rhs_fail_t;
      if (flag != CV_RHSFUNC_FAIL) os << (s.erk ? "; ARKODE reported " : "; CVODE reported ") << s.flag_name(flag);
      if (!s.message.empty()) os << "; " << s.message;
      s.message = os.str();
      s.fail(s.erk ? "ERKStepEvolve" : "CVode", CV_RHSFUNC_FAIL, s.flag_name(CV_RHSFUNC_FAIL));
    }
    s.check(flag, s.erk ? "ERKStepEvolve" : "CVode");

    if (flag == CV_ROOT_RETURN) {
      if (s.erk)
        s.check(ERKStepGetRootInfo(s.mem, s.rootsfound.data()), "ERKStepGetRootInfo");
      else
        s.check(CVodeGetRootInfo(s.mem, s.rootsfound.data()), "CVodeGetRootInfo");
      result.status = StepStatus::root_found;
      for (int i = 0; i < s.nroots; ++i) {
        const int dir = s.rootsfound[static_cast<std::size_t>(i)];
        if (dir != 0) result.roots.push_back({i, dir});
      }
      ++s.roots_found;
    }
  }
  result.t = s.t;
  if (y_out != nullptr) {
    const double* y = N_VGetArrayPointer(s.y);
    std::copy(y, y + s.n, y_out);
  }
  return result;
}

void Cvode::reinit(double t0, std::span<const double> y0, std::span<const double> g0) {
  CvodeState& s = *impl_;
  check_initial(s, t0, y0, "reinit");
  s.message.clear();
  if (s.dp) {
    s.dp->reinit(t0, y0, g0);
  } else if (s.erk) {
    copy_in(y0, s.y);
    // ERKStepReset keeps the step size (the point of ERK) and most counters (not the root
    // functions'): the statistics restart from what it leaves.
    s.check(ERKStepReset(s.mem, t0, s.y), "ERKStepReset");
    s.erk_base = {};
    s.erk_base = erk_stats(s);

  } else {
    copy_in(y0, s.y);
    s.check(CVodeReInit(s.mem, t0, s.y), "CVodeReInit");
    if (std::isfinite(s.opts.stop_time)) s.check(CVodeSetStopTime(s.mem, s.opts.stop_time), "CVodeSetStopTime");
  }
  s.t = t0;
  s.pending = nullptr;
  s.rhs_failed = false;
  s.warnings.clear();
  s.roots_found = 0;
  s.wall_s = 0;
}

int Cvode::dim() const noexcept { return impl_->n; }
double Cvode::t() const noexcept { return impl_->t; }
std::span<const double> Cvode::y() const noexcept {
  if (impl_->dp) return impl_->dp->y();
  return {N_VGetArrayPointer(impl_->y), static_cast<std::size_t>(impl_->n)};
}
const CvodeOptions& Cvode::options() const noexcept { return impl_->opts; }
const std::vector<std::string>& Cvode::warnings() const noexcept { return impl_->warnings; }

CvodeStats Cvode::stats() const {
  CvodeState& s = *impl_;
  if (s.dp) {
    CvodeStats st = s.dp->stats();
    st.wall_s = s.wall_s;
    return st;
  }
  if (s.erk) return erk_stats(s);
  CvodeStats st;
  s.check(CVodeGetNumSteps(s.mem, &st.steps), "CVodeGetNumSteps");
  s.check(CVodeGetNumRhsEvals(s.mem, &st.rhs_evals), "CVodeGetNumRhsEvals");
  s.check(CVodeGetNumLinSolvSetups(s.mem, &st.lin_setups), "CVodeGetNumLinSolvSetups");
  s.check(CVodeGetNumErrTestFails(s.mem, &st.err_test_fails), "CVodeGetNumErrTestFails");
  s.check(CVodeGetNonlinSolvStats(s.mem, &st.nonlin_iters, &st.nonlin_conv_fails),
          "CVodeGetNonlinSolvStats");
  if (s.uses_newton()) {
    s.check_ls(CVodeGetNumJacEvals(s.mem, &st.jac_evals), "CVodeGetNumJacEvals");
    s.check_ls(CVodeGetNumLinRhsEvals(s.mem, &st.lin_rhs_evals), "CVodeGetNumLinRhsEvals");
  }
  if (s.nroots > 0) s.check(CVodeGetNumGEvals(s.mem, &st.root_evals), "CVodeGetNumGEvals");
  s.check(CVodeGetLastOrder(s.mem, &st.last_order), "CVodeGetLastOrder");
  sunrealtype h = 0;
  s.check(CVodeGetLastStep(s.mem, &h), "CVodeGetLastStep");
  st.last_step = h;
  st.roots_found = s.roots_found;
  st.t = s.t;
  st.wall_s = s.wall_s;
  return st;
}

}  // namespace verify
