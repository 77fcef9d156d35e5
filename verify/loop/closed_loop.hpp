// verify/loop/closed_loop.hpp — the closed loop plant + controller + actuator as a CVODE system.
//
//   ẋ = f_plant(x) + G_plant(x) u_applied,   u_applied = actuator(t, u_cmd),   u_cmd = controller(t, x)
//   Ẇ = P(x, u_applied)      (power quadrature for the energy check, when the model has one)
//
// One controller, QsfController: the exact QSF, held (zero-order hold) in sampled loops, or an
// external library's input behind the C ABI. The actuator is an interface (identity, per-rotor
// clip, PX4's allocation, rotor lag), and the plant's parameters may differ from the
// controller's. The default is the continuous ideal loop: the exact QSF and the identity.
#pragma once

#include "qsf/singular_values.hpp"
#include "qsf/evaluator.hpp"
#include "verify/loop/cvode.hpp"
#include "registry/rotorcraft.hpp"
#include "registry/trait.hpp"
#include "verify/config/scenario.hpp"
#include "verify/robust/disturbance.hpp"
#include "verify/external/external.hpp"

#include <Eigen/SVD>

#include <array>
#include <memory>
#include <span>
#include <type_traits>
#include <vector>

namespace verify {

using registry::IndicatorSpec;

/// Upper bound on a model's indicator count (buffers on the stack in the root functions).
inline constexpr std::size_t kMaxIndicators = registry::kMaxIndicators;

/// u_applied = actuator(t, u_cmd). The identity unless replaced.
template <int m>
class Actuator {
 public:
  virtual ~Actuator() = default;
  virtual void apply(double /*t*/, const Eigen::Matrix<double, m, 1>& u_cmd, Eigen::Matrix<double, m, 1>& u) {
    u = u_cmd;
  }
  /// A sampled-data controller changed its held command at time t (actuators with state latch it).
  virtual void on_input_change(double /*t*/, const Eigen::Matrix<double, m, 1>& /*u_cmd*/) {}
};

/// Who asked for a QSF evaluation (solver statistics: where the evaluations per RHS go).
enum class QsfCaller { rhs = 0, roots = 1, log = 2 };

/// The rotor path of a rotor model (verify --actuator clip | px4): controller output →
/// normalization → the trait's mixer → allocation (clip: each Ω̃² clipped to [0, 1], thesis (3.18);
/// px4: PX4's sequential desaturation with airmode) → the wrench of the allocated commands
/// (3.17)–(3.19); the identity, bit for bit, while the allocation changes nothing.
template <typename Model>
class RotorAllocationActuator : public Actuator<Model::m> {
 public:
  explicit RotorAllocationActuator(registry::rotorcraft::RotorAllocation a) : a_(a) {}
  /// A held command (sampled loop) is allocated once, not at every RHS and root evaluation.
  void apply(double /*t*/, const Eigen::Matrix<double, Model::m, 1>& u_cmd, Eigen::Matrix<double, Model::m, 1>& u) override {
    if (!(has_last_ && u_cmd == last_cmd_)) {
      last_u_ = registry::rotorcraft::allocated_input(registry::ModelTrait<Model>::rotors(), u_cmd, a_);
      last_cmd_ = u_cmd;
      has_last_ = true;
    }
    u = last_u_;
  }

 private:
  registry::rotorcraft::RotorAllocation a_;
  Eigen::Matrix<double, Model::m, 1> last_cmd_, last_u_;
  bool has_last_ = false;
};

/// The rotor path with first-order rotor lag (verify --rotor-lag TAU, sampled control only): each
/// allocated command Ω̃² is approached as c(t) = c_cmd + (c(t_a) − c_cmd) e^{−(t − t_a)/τ} after the
/// held command changes at t_a — the exact response of τ ċ = c_cmd − c to a held command, so no
/// extra ODE state is needed. The rotors start at the first command (steady state before t = 0).
/// c stays in [0, 1]: a convex combination of values in [0, 1].
template <typename Model>
class LaggedRotorActuator : public Actuator<Model::m> {
 public:
  using Trait = registry::ModelTrait<Model>;
  using U = Eigen::Matrix<double, Model::m, 1>;
  using Commands = typename std::remove_cvref_t<decltype(Trait::rotors())>::Commands;
  LaggedRotorActuator(double tau, registry::rotorcraft::RotorAllocation a) : tau_(tau), a_(a) {}
  void on_input_change(double t, const U& u_cmd) override {
    const Commands target = registry::rotorcraft::allocated_commands(Trait::rotors(), u_cmd, a_);
    c0_ = started_ ? commands_at(t) : target;
    c_cmd_ = target;
    t0_ = t;
    started_ = true;
  }
  void apply(double t, const U& u_cmd, U& u) override {
    if (!started_) on_input_change(t, u_cmd);
    u = Trait::rotors().delivered(commands_at(t));
  }

 private:
  Commands commands_at(double t) const { return c_cmd_ + (c0_ - c_cmd_) * std::exp(-(t - t0_) / tau_); }
  double tau_, t0_ = 0;
  registry::rotorcraft::RotorAllocation a_;
  Commands c0_ = Commands::Zero(), c_cmd_ = Commands::Zero();
  bool started_ = false;
};

/// An external implementation of the controller driving the loop (verify --controller): u from
/// the library at (t, x, y_d and its derivatives) with the controller's parameters and chain gains.
/// A stateful library (ABI 2) holds a context of the library's pool for the run: reset() before
/// the first sample, then compute() is one step per control sample with dt since the last one.
class ExternalInput {
 public:
  ExternalInput(const ExternalLibrary& lib, std::vector<double> params, std::vector<double> gains)
      : lib_(lib), params_(std::move(params)), gains_(std::move(gains)) {
    if (lib_.stateful()) context_ = lib_.acquire(params_, gains_);
  }
  ~ExternalInput() {
    if (context_ >= 0) lib_.release(context_);
  }
  ExternalInput(const ExternalInput&) = delete;
  ExternalInput& operator=(const ExternalInput&) = delete;
  bool stateful() const { return context_ >= 0; }
  /// ABI 2: the state as after init, the next step's dt 0.
  void reset() const {
    if (context_ < 0) return;
    lib_.reset(context_);
    has_last_ = false;
  }
  template <int n, int m, int C>
  void compute(double t, const Eigen::Matrix<double, n, 1>& x, const Eigen::Matrix<double, m, C>& yd,
               Eigen::Matrix<double, m, 1>& u) const {
    std::array<double, static_cast<std::size_t>(m * C)> ydr;  // row-major m × C (the ABI's layout)
    for (int i = 0; i < m; ++i)
      for (int k = 0; k < C; ++k) ydr[static_cast<std::size_t>(i * C + k)] = yd(i, k);
    if (context_ < 0) return lib_.eval(t, x.data(), n, ydr.data(), C, params_, gains_, u.data(), m);
    lib_.step(context_, t, has_last_ ? t - last_t_ : 0.0, x.data(), n, ydr.data(), C, u.data(), m);
    last_t_ = t, has_last_ = true;
  }

 private:
  const ExternalLibrary& lib_;
  std::vector<double> params_, gains_;
  std::int64_t context_ = -1;
  mutable double last_t_ = 0;
  mutable bool has_last_ = false;
};

/// The exact QSF with reference derivatives from jets of the scenario's reference signals.
template <typename Model, int N>
class QsfController {
 public:
  using Evaluator = qsf::QsfEvaluator<Model, N>;
  QsfController(const Evaluator& ev, std::vector<ReferenceSignal> ref)
      : ev_(ev), ref_(std::move(ref)), integral_(ev.has_integral()) {}

  void reference(double t, typename Evaluator::RefDerivs& yd) const {
    double d[Evaluator::kRefCols];
    for (int i = 0; i < Model::m; ++i) {
      ref_[i].template derivatives<Evaluator::kRefCols - 1>(t, d);
      for (int k = 0; k < Evaluator::kRefCols; ++k) yd(i, k) = d[k];
    }
  }
  /// One QSF evaluation, counted for `caller` in the solver statistics.
  void evaluate(double t, const Eigen::Matrix<double, Model::n, 1>& x, typename Evaluator::Result& r,
                QsfCaller caller = QsfCaller::log) const {
    typename Evaluator::RefDerivs yd;
    reference(t, yd);
    ++evaluations_;
    ++by_caller_[static_cast<int>(caller)];
    ev_.evaluate(x, yd, r, true, integral_ ? &xi_ : nullptr);
  }

  // ---- integral action: the controller state ξ = ∫ (y − y_d) dt (qsf/evaluator.hpp) ----------
  bool has_integral() const { return integral_; }
  /// ξ is part of the ODE state (continuous loop: y = [x, W, ξ]) rather than updated per sample.
  void set_integral_in_ode(bool on) { xi_in_ode_ = on && integral_; }
  bool integral_in_ode() const { return xi_in_ode_; }
  /// Take ξ from an ODE state y = [x, W, ξ] (no-op unless ξ is integrated with the plant).
  void load_integral_state(const double* y) {
    if (xi_in_ode_)
      for (int i = 0; i < Model::m; ++i) xi_(i) = y[Model::n + 1 + i];
  }
  /// ξ̇ = e = y − y_d of a result, per chain (0 on chains without integral action).
  void integral_rate(const typename Evaluator::Result& r, double* out) const {
    for (int i = 0; i < Model::m; ++i) out[i] = ev_.has_integral(i) ? ev_.tracking_error(r, i) : 0.0;
  }
  /// The sampled controller's update after sample r: ξ_{k+1} = ξ_k + T e_k (forward Euler, the
  /// rectangle rule of PX4's integrators: `integral += error * dt`).
  void advance_integral(double T, const typename Evaluator::Result& r) {
    if (!integral_) return;
    double e[Model::m];
    integral_rate(r, e);
    for (int i = 0; i < Model::m; ++i) xi_(i) += T * e[i];
  }
  /// The QSF at (t, x) through the one-entry cache: for the log (also while holding: the log
  /// records z̃ of the state), and for a sampled controller's sample at a log instant (the same
  /// (t, x): one evaluation serves both).
  const typename Evaluator::Result& at(double t, const Eigen::Matrix<double, Model::n, 1>& x,
                                       QsfCaller caller = QsfCaller::log) {
    evaluate_cached(t, x, caller);
    return last_;
  }
  /// QSF evaluations so far (cache hits not counted): the solver statistics report them.
  long evaluations() const { return evaluations_; }
  /// … and how many of them each caller caused (cache misses attributed to the caller that missed).
  long evaluations_by(QsfCaller c) const { return by_caller_[static_cast<int>(c)]; }
  /// The input for the right-hand side (counted as RHS evaluations).
  void compute(double t, const Eigen::Matrix<double, Model::n, 1>& x, Eigen::Matrix<double, Model::m, 1>& u) {
    input_for(t, x, u, QsfCaller::rhs);
  }
  /// The input now: the held one of a sampled-data controller, else the QSF at (t, x).
  void input_for(double t, const Eigen::Matrix<double, Model::n, 1>& x, Eigen::Matrix<double, Model::m, 1>& u,
                 QsfCaller caller) {
    if (held_) {
      u = held_result_.u;
      return;
    }
    evaluate_cached(t, x, caller);  // the exact QSF: z̃ and the indicators, also with an external u
    if (external_)
      external_input(t, x, u);
    else
      u = last_.u;
  }
  /// Drive the loop with an external implementation (nullptr: the exact QSF).
  void set_external(const ExternalInput* e) { external_ = e; }
  bool has_external() const { return external_ != nullptr; }
  bool external_stateful() const { return external_ != nullptr && external_->stateful(); }
  /// The external implementation's input at (t, x).
  void external_input(double t, const Eigen::Matrix<double, Model::n, 1>& x, Eigen::Matrix<double, Model::m, 1>& u) const {
    typename Evaluator::RefDerivs yd;
    reference(t, yd);
    external_->compute(t, x, yd, u);
  }
  /// Sampled-data control (verify/run/run_impl.hpp integrate_sampled): from now on compute() returns
  /// r.u and last() is r, whatever the state, until the next hold().
  void hold(const typename Evaluator::Result& r) {
    held_result_ = r;
    held_ = true;
  }
  /// The QSF result the loop applies now: the held one, or the last evaluation.
  const typename Evaluator::Result& last() const { return held_ ? held_result_ : last_; }
  const Evaluator& evaluator() const { return ev_; }
  /// The input applied now for a QSF result r of the current state (the held one when holding).
  const Eigen::Matrix<double, Model::m, 1>& applied(const typename Evaluator::Result& r) const {
    return held_ ? held_result_.u : r.u;
  }

 private:
  /// CVODE evaluates the root functions at the end of a step and the log samples at the same
  /// (t, x); a one-entry cache (exact equality) saves the repeat.
  void evaluate_cached(double t, const Eigen::Matrix<double, Model::n, 1>& x, QsfCaller caller) {
    if (!(has_last_ && t == last_t_ && x == last_x_ && xi_ == last_.xi)) {
      has_last_ = false;  // stays false if evaluate() throws
      evaluate(t, x, last_, caller);
      last_t_ = t;
      last_x_ = x;
      has_last_ = true;
    }
  }

 public:

  /// Fixes the scaling of σ_rel (registry::kSigmaRelDescription) from the evaluation at the
  /// start of the run: S = diag(1/‖row i of D°‖), σ_ref = σ_min(S D°).
  void calibrate_sigma(const typename Evaluator::Result& r0) {
    for (int i = 0; i < Model::m; ++i) {
      const double nr = r0.D.row(i).norm();
      row_scale_(i) = nr > 0 ? 1.0 / nr : 1.0;
    }
    sigma_ref_ = 1.0;
    sigma_ref_ = sigma_rel(r0);
    if (!(sigma_ref_ > 0)) sigma_ref_ = 1.0;
    for (SigmaEntry& e : sigma_cache_) e.valid = false;
  }
  /// σ_min(S D°) / σ_ref for an evaluation (fixed-size SVD: no allocation).
  double sigma_rel(const typename Evaluator::Result& r) const {
    const Eigen::Matrix<double, Model::m, Model::m> SD = row_scale_.asDiagonal() * r.D;
    return qsf::singular_extremes<Model::m>(SD).min / sigma_ref_;
  }
  /// σ_rel(r) through a small cache keyed on D°: the root functions ask for it at every call (a
  /// held result serves a whole sample period), and the result a sample holds — at once, or
  /// `delay` periods later — is one the log has judged already. The SVD was a tenth of a sampled
  /// run's time. Four entries: delays up to three periods hit.
  double sigma_rel_cached(const typename Evaluator::Result& r) const {
    for (const SigmaEntry& e : sigma_cache_)
      if (e.valid && e.D == r.D) return e.sigma;
    SigmaEntry& e = sigma_cache_[sigma_next_++ % sigma_cache_.size()];
    e.D = r.D, e.sigma = sigma_rel(r), e.valid = true;
    return e.sigma;
  }

 private:
  const ExternalInput* external_ = nullptr;
  mutable long evaluations_ = 0;
  mutable std::array<long, 3> by_caller_{};
  Eigen::Matrix<double, Model::m, 1> row_scale_ = Eigen::Matrix<double, Model::m, 1>::Ones();
  double sigma_ref_ = 1.0;
  struct SigmaEntry {
    Eigen::Matrix<double, Model::m, Model::m> D;
    double sigma = 0;
    bool valid = false;
  };
  mutable std::array<SigmaEntry, 4> sigma_cache_{};
  mutable std::size_t sigma_next_ = 0;
  const Evaluator& ev_;
  std::vector<ReferenceSignal> ref_;
  typename Evaluator::Result last_, held_result_;
  bool has_last_ = false, held_ = false;
  double last_t_ = 0;
  Eigen::Matrix<double, Model::n, 1> last_x_;
  bool integral_ = false, xi_in_ode_ = false;
  Eigen::Matrix<double, Model::m, 1> xi_ = Eigen::Matrix<double, Model::m, 1>::Zero();
};

/// The ODE: state [x, W]; root functions g_i = indicator_i − threshold_i, and for each indicator
/// that is |s| of a signed s (ModelTrait::abs_indicators) also s − threshold (falling) and
/// s + threshold (rising): |s| − threshold alone misses a crossing of s through 0 inside one step.
template <typename Model, int N>
class ClosedLoopSystem : public OdeSystem {
 public:
  static constexpr int n = Model::n, m = Model::m;
  using Checks = registry::ModelTrait<Model>;
  static_assert(Checks::indicator_count <= registry::kMaxIndicators, "indicator buffers too small for this model");
  static constexpr std::size_t kAbs = Checks::abs_indicators.size();
  using VecN = Eigen::Matrix<double, n, 1>;
  using VecM = Eigen::Matrix<double, m, 1>;

  ClosedLoopSystem(const Model& plant, QsfController<Model, N>& ctrl, Actuator<m>& act,
                   std::vector<IndicatorSpec> indicators)
      : plant_(plant), ctrl_(ctrl), act_(act), ind_(std::move(indicators)) {
    if (ind_.size() > kMaxIndicators) throw std::invalid_argument("ClosedLoopSystem: more than kMaxIndicators indicators");
  }

  /// [x, W], and ξ (m entries) when the controller's integral states are integrated with the plant.
  int dim() const override { return n + 1 + (ctrl_.integral_in_ode() ? m : 0); }
  int num_roots() const override { return static_cast<int>(ind_.size() + 2 * kAbs); }
  // Only falling below a threshold stops; s + threshold rises into the band (−threshold, threshold).
  int root_direction(int i) const override {
    const int k = static_cast<int>(ind_.size());
    return i < k || (i - k) % 2 == 0 ? -1 : +1;
  }
  /// The indicator (index into indicators()) that root function i watches.
  int indicator_of_root(int i) const {
    const int k = static_cast<int>(ind_.size());
    return i < k ? i : Checks::abs_indicators[static_cast<std::size_t>((i - k) / 2)];
  }

  int rhs(double t, const double* y, double* ydot) override {
    const Eigen::Map<const VecN> x(y);
    VecM ucmd, u;
    ctrl_.load_integral_state(y);
    ctrl_.input_for(t, x, ucmd, QsfCaller::rhs);
    act_.apply(t, ucmd, u);
    if (ctrl_.integral_in_ode()) ctrl_.integral_rate(ctrl_.last(), ydot + n + 1);  // ξ̇ = y − y_d
    VecN dx = models::rhs(plant_, VecN(x), u);
    double power = Checks::has_energy ? Checks::power(plant_, x, u) : 0.0;
    if constexpr (HasAeroBodies<Model>)
      if (aero_) aero_->add(plant_, t, VecN(x), dx, power);
    for (int i = 0; i < n; ++i) ydot[i] = dx(i);
    ydot[n] = power;
    return 0;
  }

  int roots(double t, const double* y, double* g) override {
    const Eigen::Map<const VecN> x(y);
    VecM u;
    ctrl_.load_integral_state(y);
    const std::array<double, kMaxIndicators> vals = indicators_now(t, x, u);
    for (std::size_t i = 0; i < ind_.size(); ++i) g[i] = vals[i] - ind_[i].threshold;
    double s[kAbs > 0 ? kAbs : 1] = {};
    Checks::abs_indicator_signed(plant_, x, u, s);
    for (std::size_t j = 0; j < kAbs; ++j) {
      const double thr = ind_[static_cast<std::size_t>(Checks::abs_indicators[j])].threshold;
      g[ind_.size() + 2 * j] = s[j] - thr;
      g[ind_.size() + 2 * j + 1] = s[j] + thr;
    }
    return 0;
  }

  /// The indicators below their thresholds at (t, y) with the input applied now, as falling
  /// crossings of their root functions; g receives all num_roots() root values there (the
  /// integrator's restart takes them instead of evaluating them again). A sampled controller's
  /// new held input moves the input-dependent indicators (thrust, vertical acceleration, σ_rel)
  /// at once: no root function sees that jump (each is constant until the next change), so the
  /// sampled loop asks here. (g_i = indicator_i − threshold_i ≥ 0 exactly when indicator_i ≥
  /// threshold_i: a difference of finite doubles is 0 only if they are equal.)
  std::vector<RootCrossing> indicators_below(double t, const double* y, std::span<double> g) {
    roots(t, y, g.data());
    std::vector<RootCrossing> below;
    for (std::size_t i = 0; i < ind_.size(); ++i)
      if (!(g[i] >= 0)) below.push_back({static_cast<int>(i), -1});
    return below;
  }

  const std::vector<IndicatorSpec>& indicators() const { return ind_; }
  Actuator<m>& actuator() { return act_; }
  /// Wind and drag on the plant (nullptr: still air, no drag).
  void set_disturbance(const AeroDisturbance<Model>* aero) { aero_ = aero; }

 private:
  /// The indicator values at (t, x) with the input the plant gets now (u: that input).
  std::array<double, kMaxIndicators> indicators_now(double t, const Eigen::Map<const VecN>& x, VecM& u) {
    VecM ucmd;
    ctrl_.input_for(t, x, ucmd, QsfCaller::roots);
    act_.apply(t, ucmd, u);
    std::array<double, kMaxIndicators> vals{};
    Checks::indicator_values(plant_, x, u, ctrl_.sigma_rel_cached(ctrl_.last()), vals.data());
    return vals;
  }

  const AeroDisturbance<Model>* aero_ = nullptr;
  const Model& plant_;
  QsfController<Model, N>& ctrl_;
  Actuator<m>& act_;
  std::vector<IndicatorSpec> ind_;
};

}  // namespace verify
