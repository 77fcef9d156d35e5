// verify/loop/recorder.hpp — what a run records at each log sample (state, inputs, outputs, reference, z̃,
// indicators, energy balance terms) and the crash monitor that stops a rotor model that crashed.
#pragma once

#include "registry/trait.hpp"
#include "verify/loop/closed_loop.hpp"
#include "verify/loop/cvode.hpp"
#include "verify/loop/run_data.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cstdio>
#include <exception>
#include <iterator>
#include <map>
#include <string>
#include <vector>

namespace verify {

/// Stops a rotor model's run that has crashed: a body below the ground, or every rotor
/// command outside [0, 1] for longer than the scenario's full_saturation_limit. Judged at the log
/// samples; `reason` is set once.
template <typename Model>
struct CrashMonitor {
  using Trait = registry::ModelTrait<Model>;
  double ground = 0, limit = 2.0;
  double full_since = -1;  ///< start of the current stretch of full saturation, −1 when none
  std::string reason;
  template <typename Commands = Eigen::Vector4d>
  void check(const Model& plant, double t, const Eigen::Matrix<double, Model::n, 1>& x, const Commands* rc = nullptr) {
    if (!reason.empty()) return;
    char buf[200];
    if constexpr (requires { Trait::lowest_altitude(plant, x); }) {
      const double alt = Trait::lowest_altitude(plant, x);
      if (alt < ground) {
        std::snprintf(buf, sizeof buf, "ground: a body reached altitude %.4g m, below the ground at %.4g m, at t = %.6g s",
                      alt, ground, t);
        reason = buf;
        return;
      }
    }
    if (!rc) return;
    const bool full = ((rc->array() < 0.0) || (rc->array() > 1.0)).all();
    if (!full) {
      full_since = -1;
      return;
    }
    if (full_since < 0) full_since = t;
    if (t - full_since >= limit) {
      std::snprintf(buf, sizeof buf,
                    "saturated: every rotor command outside [0, 1] from t = %.6g s to %.6g s (limit %.4g s): no rotor can follow",
                    full_since, t, limit);
      reason = buf;
    }
  }
};

/// The sampled record of a run: one row per sample of state, commanded and applied input, output,
/// reference, z̃, input-check quantity and indicators (of the applied input, as the root functions
/// see them), and the energy balance terms.
template <typename Model, int N>
struct RunRecorder {
  static constexpr int n = Model::n, m = Model::m;
  using Trait = registry::ModelTrait<Model>;
  static constexpr bool has_rotors = registry::RotorTrait<Trait>;

  RunRecorder(const Model& p, QsfController<Model, N>& c, Actuator<m>& a, const std::vector<IndicatorSpec>& ind, int nz_,
              double E0_)
      : plant(p), ctrl(c), act(a), indicators(ind), nz(nz_), E0(E0_) {}

  const Model& plant;
  QsfController<Model, N>& ctrl;
  Actuator<m>& act;
  const std::vector<IndicatorSpec>& indicators;
  int nz;
  double E0;
  CrashMonitor<Model> crash;
  std::vector<double> t, xs, us, uas, ys, yds, ydds, zs, rot, quantity, E, W, bodies;
  std::vector<std::vector<double>> margins;  ///< per indicator, in the order of `indicators`
  /// Every vector record() appends to (but margins): record_replacing() takes the last sample back.
  std::array<std::vector<double>*, 13> per_sample_vectors() {
    return {&t, &xs, &us, &uas, &ys, &yds, &ydds, &zs, &rot, &quantity, &E, &W, &bodies};
  }
  std::array<std::size_t, 13> last_sizes_{};  ///< their sizes before the last record()

  /// Room for `samples` samples up front (no reallocation while the loop runs).
  void reserve(std::size_t samples) {
    const std::size_t S = samples, M = m;
    t.reserve(S), E.reserve(S), W.reserve(S), quantity.reserve(S);
    xs.reserve(S * n), us.reserve(S * M), uas.reserve(S * M), ys.reserve(S * M), yds.reserve(S * M);
    ydds.reserve(S * M * static_cast<std::size_t>(qsf::QsfEvaluator<Model, N>::kRefCols));
    zs.reserve(S * static_cast<std::size_t>(nz));
    if constexpr (has_rotors) rot.reserve(S * static_cast<std::size_t>(registry::rotor_count<Trait>));
    margins.assign(indicators.size(), {});
    for (auto& c : margins) c.reserve(S);
  }

  /// Records the sample at tt again if the last one is at tt (a sampled loop that stops at an
  /// input change: the stop sample shows the input that left the domain), else records it.
  void record_replacing(double tt, const double* yv) {
    if (!t.empty() && t.back() == tt) {
      const auto flat = per_sample_vectors();
      for (std::size_t k = 0; k < flat.size(); ++k) flat[k]->resize(last_sizes_[k]);
      for (auto& c : margins) c.pop_back();
    }
    record(tt, yv);
  }

  /// One sample at time tt of the integrator state yv = [x, ∫power].
  void record(double tt, const double* yv) {
    {
      const auto flat = per_sample_vectors();
      for (std::size_t k = 0; k < flat.size(); ++k) last_sizes_[k] = flat[k]->size();
    }
    Eigen::Matrix<double, n, 1> x;
    for (int i = 0; i < n; ++i) x(i) = yv[i];
    ctrl.load_integral_state(yv);
    const auto& r = ctrl.at(tt, x);  // cached: a root located at this point was just evaluated
    Eigen::Matrix<double, m, 1> u, ua;  // what the controller asks for (held, external or the QSF's), what the plant gets
    ctrl.input_for(tt, x, u, QsfCaller::log);
    act.apply(tt, u, ua);
    typename qsf::QsfEvaluator<Model, N>::RefDerivs yd;
    ctrl.reference(tt, yd);
    const auto y = plant.h(x);
    t.push_back(tt);
    for (int i = 0; i < n; ++i) xs.push_back(x(i));
    for (int i = 0; i < m; ++i) us.push_back(u(i)), uas.push_back(ua(i)), ys.push_back(y(i)), yds.push_back(yd(i, 0));
    for (int i = 0; i < m; ++i)
      for (int k = 0; k < yd.cols(); ++k) ydds.push_back(yd(i, k));
    if constexpr (requires { Trait::body_positions(plant, x, nullptr); }) {
      std::array<double, 3 * 8> p{};
      Trait::body_positions(plant, x, p.data());
      bodies.insert(bodies.end(), p.begin(), p.begin() + static_cast<long>(3 * Trait::body_names().size()));
    }
    if (ctrl.has_integral()) {  // ζ = per chain [ξ_i, e_i, …]
      const std::size_t at = zs.size();
      zs.resize(at + static_cast<std::size_t>(nz));
      ctrl.evaluator().error_state(r, zs.data() + at);
    } else {
      for (int i = 0; i < nz; ++i) zs.push_back(r.z(i));
    }
    if constexpr (has_rotors) {
      const auto rc = Trait::rotors().commands(u);
      rot.insert(rot.end(), rc.data(), rc.data() + rc.size());
      crash.check(plant, tt, x, &rc);
    } else {
      quantity.push_back(Trait::input_quantity(plant, x, u));
      crash.check(plant, tt, x);
    }
    std::array<double, kMaxIndicators> vals{};
    Trait::indicator_values(plant, x, ua, ctrl.sigma_rel_cached(r), vals.data());
    if (margins.size() != indicators.size()) margins.assign(indicators.size(), {});
    for (std::size_t i = 0; i < indicators.size(); ++i) margins[i].push_back(vals[i]);
    E.push_back(Trait::energy(plant, x) - E0);
    W.push_back(yv[n]);
  }

  /// The samples as matrices in `run`.
  void assemble(RunData& run) const {
    const Eigen::Index N_ = static_cast<Eigen::Index>(t.size());
    run.t = t;
    run.x = Eigen::Map<const RowMatrix>(xs.data(), N_, n);
    run.u = Eigen::Map<const RowMatrix>(us.data(), N_, m);
    run.u_applied = Eigen::Map<const RowMatrix>(uas.data(), N_, m);
    run.y = Eigen::Map<const RowMatrix>(ys.data(), N_, m);
    run.yd = Eigen::Map<const RowMatrix>(yds.data(), N_, m);
    const Eigen::Index C = static_cast<Eigen::Index>(ydds.size()) / std::max<Eigen::Index>(1, N_ * m);
    run.yd_derivatives = Eigen::Map<const RowMatrix>(ydds.data(), N_, m * C);
    if constexpr (requires { Trait::body_names(); }) {
      run.body_names = Trait::body_names();
      run.bodies = Eigen::Map<const RowMatrix>(bodies.data(), N_, static_cast<Eigen::Index>(bodies.size()) / N_);
    }
    run.z = Eigen::Map<const RowMatrix>(zs.data(), N_, nz);
    if constexpr (has_rotors) run.rotor = Eigen::Map<const RowMatrix>(rot.data(), N_, registry::rotor_count<Trait>);
    run.input_quantity = quantity;
    run.margins.clear();
    for (std::size_t i = 0; i < indicators.size(); ++i) run.margins[indicators[i].name] = margins[i];
    if (Trait::has_energy) {
      run.energy_residual.resize(t.size());
      for (std::size_t k = 0; k < t.size(); ++k) run.energy_residual[k] = E[k] - W[k];
    }
  }
};

/// A root stopped the run: name the indicators (each once) and the time.
template <typename Model, int N>
void stop_at_root(RunData& run, const ClosedLoopSystem<Model, N>& sys, const StepResult& res) {
  std::string which;
  std::vector<int> seen;
  for (const auto& rc : res.roots) {
    const int i = sys.indicator_of_root(rc.index);
    if (std::find(seen.begin(), seen.end(), i) != seen.end()) continue;
    seen.push_back(i);
    which += (which.empty() ? "" : ", ") + run.indicators[static_cast<std::size_t>(i)].name;
  }
  run.completed = false;
  run.stop_reason = "domain indicator " + which + " fell below its threshold at t = " + std::to_string(res.t);
}

/// The crash monitor stopped the run at the last sample (ground contact, sustained full saturation).
template <typename Model, int N>
bool crashed(RunData& run, const RunRecorder<Model, N>& rec) {
  if (rec.crash.reason.empty()) return false;
  run.completed = false;
  run.stop_reason = rec.crash.reason;
  return true;
}

/// Integrator statistics summed over re-initialisations (Cvode::stats() restarts at reinit).
void accumulate(CvodeStats& a, const CvodeStats& b);

/// The QSF or the integrator gave up: the run stops there, saying why and when.
void stop_on_error(RunData& run, const char* what, const std::exception& e, double t);

}  // namespace verify
