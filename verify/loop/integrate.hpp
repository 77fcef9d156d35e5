// verify/loop/integrate.hpp — the two loops in time: the continuous one (the QSF evaluated inside the ODE
// right-hand side) and the sampled one (zero-order hold with delay, the integrator — ERK by default —
// reset at every input change). Both record every log sample and stop at an indicator root, a QSF or integrator
// failure or a crash, saying why and when.
#pragma once

#include "core/progress.hpp"
#include "verify/config/scenario.hpp"
#include "verify/loop/closed_loop.hpp"
#include "verify/loop/cvode.hpp"
#include "verify/loop/recorder.hpp"
#include "verify/loop/run_data.hpp"
#include "verify/robust/disturbance.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <span>
#include <utility>
#include <vector>

namespace verify {

/// One step of a loop, `step()` (false: the run stopped there, at a root or a crash); a QSF,
/// external-controller or integrator failure inside it also stops the run, saying why and when.
/// Returns whether the loop goes on.
template <typename Step>
bool step_or_stop(RunData& run, const Cvode& cv, Step&& step) {
  try {
    return step();
  } catch (const qsf::QsfError& e) {
    stop_on_error(run, "QSF not evaluable: ", e, cv.t());
  } catch (const ExternalError& e) {
    stop_on_error(run, "", e, cv.t());
  } catch (const CvodeError& e) {
    stop_on_error(run, "integration failed: ", e, cv.t());
  }
  return false;
}

/// A root found by the last advance stops the run there (recorded, the indicators named).
template <typename Model, int N>
bool stopped_at_root(RunData& run, const ClosedLoopSystem<Model, N>& sys, RunRecorder<Model, N>& rec, const StepResult& res,
                     std::vector<double>& y) {
  if (!res.root_found()) return false;
  rec.record(res.t, y.data());
  stop_at_root(run, sys, res);
  return true;
}

/// Integrate from y (= [x0, 0]) sample by sample to the final time, recording every sample and
/// the point where an indicator root stops the run; sets completed / stop_reason.
template <typename Model, int N>
void integrate_continuous_loop(Cvode& cv, ClosedLoopSystem<Model, N>& sys, RunRecorder<Model, N>& rec, std::vector<double>& y,
                               RunData& run, const Scenario& sc, core::Progress& progress) {
  // t_k = k / rate, and the final time is always a sample (the last step may be shorter). The
  // scenario parser bounds duration × rate (kMaxSamples).
  const double grid = sc.duration * sc.sample_rate;
  const long nsamp = static_cast<long>(std::ceil(grid - 1e-9)) + 1;
  run.completed = true;
  for (long k = 1; k < nsamp; ++k) {
    const double tout = std::min(sc.duration, static_cast<double>(k) / sc.sample_rate);
    const bool goes_on = step_or_stop(run, cv, [&] {
      if (stopped_at_root(run, sys, rec, cv.advance_to(tout, y.data()), y)) return false;
      rec.record(tout, y.data());
      return !crashed(run, rec);
    });
    if (!goes_on) break;
    progress.update(tout);
  }
  progress.finish();
}

/// An external controller's input at a control sample, in place of the QSF's r.u; a stateful
/// one (ABI 2) steps its state here, and its input is kept beside the QSF's for `agreement`.
template <typename Model, int N, typename Result>
void external_sample(QsfController<Model, N>& ctrl, double t, const Eigen::Matrix<double, Model::n, 1>& x, Result& r,
                     SampleComparisons& c) {
  if (!ctrl.external_stateful()) return ctrl.external_input(t, x, r.u);
  c.t.push_back(t);
  c.x.insert(c.x.end(), x.data(), x.data() + Model::n);
  c.uq.insert(c.uq.end(), r.u.data(), r.u.data() + r.u.size());
  ctrl.external_input(t, x, r.u);
  c.ue.insert(c.ue.end(), r.u.data(), r.u.data() + r.u.size());
}

/// Sampled-data controller (zero-order hold with delay): the QSF is evaluated at t_k = k / rate on
/// x(t_k) and its input applied from a_k = t_k + delay / rate until a_{k+1}; before a_0 the input
/// of x(0) is applied (as if the controller had run before t = 0). Between input changes the integrator
/// integrates the plant with the held input and is re-initialised at each change (the input is
/// discontinuous there; it is never interpolated). Log samples, control instants and application
/// instants are visited in time order; at one instant: log, then sample, then apply. With ERK
/// (Method::erk, the default here) a reset keeps the step size, so a restart costs one RHS. Returns the
/// integrator statistics summed over the re-initialisations.
template <typename Model, int N>
CvodeStats integrate_sampled_loop(Cvode& cv, ClosedLoopSystem<Model, N>& sys, QsfController<Model, N>& ctrl,
                                  RunRecorder<Model, N>& rec, std::vector<double>& y, RunData& run, const Scenario& sc,
                                  double rate, double delay, MeasurementNoise* noise, core::Progress& progress) {
  constexpr int n = Model::n;
  using Result = typename qsf::QsfEvaluator<Model, N>::Result;
  const double T = sc.duration, eps = 1e-12 * std::max(1.0, T);
  const long nlog = static_cast<long>(std::ceil(T * sc.sample_rate - 1e-9)) + 1;
  std::deque<std::pair<double, Result>> pending;  // (application time, QSF result)
  long k = 0, j = 1;                              // next control sample, next log sample
  auto sample_at = [&](double t) {
    Eigen::Matrix<double, n, 1> x;
    for (int i = 0; i < n; ++i) x(i) = y[static_cast<std::size_t>(i)];
    if (noise) noise->corrupt(x.data(), n);  // the controller sees a noisy state
    // The evaluations that drive the plant, one per sample; at a log instant without noise the
    // log's evaluation of the same (t, x) just before (closed_loop.hpp at()).
    Result r = ctrl.at(t, x, QsfCaller::rhs);
    if (ctrl.has_external()) external_sample(ctrl, t, x, r, run.compared);
    ctrl.advance_integral(1.0 / rate, r);  // ξ_{k+1} = ξ_k + T e_k, used from the next sample on
    ++run.control_samples;
    pending.emplace_back((static_cast<double>(k) + delay) / rate, r);
    ++k;
  };
  CvodeStats acc{};
  std::vector<double> g(static_cast<std::size_t>(sys.num_roots()));  // root values at a restart
  // Applies the inputs due at t; false: the new input puts an indicator below its threshold at
  // once (ClosedLoopSystem::indicators_below), and the run stops there like at a root.
  auto apply_due = [&](double t) {
    bool changed = false;
    while (!pending.empty() && pending.front().first <= t + eps) {
      ctrl.hold(pending.front().second);
      sys.actuator().on_input_change(t, pending.front().second.u);
      pending.pop_front();
      changed = true;
    }
    if (!changed || t >= T - eps) return true;  // an input applied at the final time never acts
    if (StepResult jump{StepStatus::root_found, t, sys.indicators_below(t, y.data(), g)}; !jump.roots.empty()) {
      rec.record_replacing(t, y.data());
      stop_at_root(run, sys, jump);
      return false;
    }
    accumulate(acc, cv.stats());
    cv.reinit(t, std::span<const double>(y.data(), y.size()), g);
    return true;
  };
  sample_at(0.0);
  ctrl.hold(pending.front().second);  // before the first application: the input of x(0)
  sys.actuator().on_input_change(0.0, pending.front().second.u);
  run.completed = true;
  double t = 0;
  if (!apply_due(0.0)) t = T;  // (x(0)'s indicators were checked before the run: not reached)
  while (t < T - eps) {
    const double t_log = j < nlog ? std::min(T, static_cast<double>(j) / sc.sample_rate) : T;
    const double t_ctl = static_cast<double>(k) / rate;
    const double t_app = pending.empty() ? T : pending.front().first;
    const double tn = std::min({t_log, t_ctl, t_app, T});
    const bool goes_on = step_or_stop(run, cv, [&] {
      if (stopped_at_root(run, sys, rec, cv.advance_to(tn, y.data()), y)) return false;
      t = tn;
      if (std::abs(t - t_log) <= eps) {
        rec.record(t, y.data());
        ++j;
        if (crashed(run, rec)) return false;
      }
      if (std::abs(t - t_ctl) <= eps && t < T - eps) sample_at(t);
      return apply_due(t);
    });
    if (!goes_on) break;
    progress.update(t);
  }
  progress.finish();
  accumulate(acc, cv.stats());
  return acc;
}

}  // namespace verify
