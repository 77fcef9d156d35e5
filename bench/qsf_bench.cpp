// bench/qsf_bench.cpp — cost of one exact QSF evaluation against one plant right-hand side.
//
//   BM_SlsEvaluate            QsfEvaluator<SlungLoad, 6>::evaluate with the compiled program (the
//                             default; centre output, [6,6,2,2]) — target ≤ 3 µs
//   BM_SlsEvaluateReference   the same through the generic Taylor-mode evaluator (the reference)
//   BM_SlsRhs                 models::rhs(SlungLoad, x, u) in double
//   BM_CarEvaluate            QsfEvaluator<KinematicCar, 3>::evaluate, compiled ([1,3]) — target ≤ 0.2 µs
//   BM_CarEvaluateReference   the same, generic
//   BM_CarRhs                 models::rhs(KinematicCar, x, u) in double
//   BM_SlsPmEvaluate          QsfEvaluator<SlungLoadPointMass, 4>::evaluate, compiled ([4,4,2]): the model
//                             whose hand-derived closed form (Maple → MATLAB Coder) runs at 110–125 ns
//   BM_SlsPmEvaluateReference the same, generic
// Each iteration cycles through a fixed set of pre-generated nonsingular states so that branch
// prediction and caches see realistic variety; the evaluator's result is consumed with
// DoNotOptimize. Run in Release:
//   qsf_bench --benchmark_min_time=1 --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include "models/car.hpp"
#include "models/sls.hpp"
#include "models/sls_pm.hpp"
#include "qsf/evaluator.hpp"
#include "qsf/gains.hpp"
#include "qsf/qsfa.hpp"
#include "registry/compiled.hpp"
#include "registry/registry.hpp"

#include <benchmark/benchmark.h>

#include <complex>
#include <random>
#include <vector>

namespace {

std::vector<Eigen::VectorXd> gains_for(const std::vector<int>& orders) {
  std::vector<Eigen::VectorXd> g;
  for (int r : orders) {
    qsf::ChainPoles p;
    for (int j = 0; j < r; ++j) p.push_back(-1.0 - 0.3 * j);
    g.push_back(qsf::chain_gains(p));
  }
  return g;
}

constexpr int kStates = 64;

template <typename Eval>
struct Workload {
  std::vector<typename Eval::VecN> x;
  std::vector<typename Eval::RefDerivs> yd;
  std::vector<typename Eval::VecM> u;
};

using SlsEval = qsf::QsfEvaluator<models::SlungLoad, 6>;
using CarEval = qsf::QsfEvaluator<models::KinematicCar, 3>;

const models::SlungLoad& sls() {
  static const models::SlungLoad m{};
  return m;
}
const SlsEval& sls_eval(bool compiled) {
  static const qsf::Structure S = qsf::analyze(sls());
  static const SlsEval ref(sls(), S, gains_for(S.orders));
  static const SlsEval fast = [] {
    SlsEval ev(sls(), S, gains_for(S.orders));
    if (!registry::attach_compiled(ev)) throw std::runtime_error("sls: compiled QSF refused");
    return ev;
  }();
  return compiled ? fast : ref;
}
const Workload<SlsEval>& sls_work() {
  static const Workload<SlsEval> w = [] {
    Workload<SlsEval> w;
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<double> ang(-0.5, 0.5), vel(-1, 1), ref(-1, 1);
    while (static_cast<int>(w.x.size()) < kStates) {
      SlsEval::VecN x;
      for (int i = 0; i < 16; ++i) x(i) = (i >= 3 && i < 8) ? ang(rng) : vel(rng);
      SlsEval::RefDerivs yd;
      for (int i = 0; i < 4; ++i)
        for (int k = 0; k < SlsEval::kRefCols; ++k) yd(i, k) = ref(rng);
      SlsEval::Result out;
      try {
        sls_eval(false).evaluate(x, yd, out);
      } catch (const qsf::QsfError&) {
        continue;
      }
      w.x.push_back(x);
      w.yd.push_back(yd);
      w.u.push_back(out.u);
    }
    return w;
  }();
  return w;
}

const models::KinematicCar& car() {
  static const models::KinematicCar m(1.0);
  return m;
}
const CarEval& car_eval(bool compiled) {
  static const qsf::Structure S = qsf::analyze(car());
  static const CarEval ref(car(), S, gains_for(S.orders));
  static const CarEval fast = [] {
    CarEval ev(car(), S, gains_for(S.orders));
    if (!registry::attach_compiled(ev)) throw std::runtime_error("car: compiled QSF refused");
    return ev;
  }();
  return compiled ? fast : ref;
}
const Workload<CarEval>& car_work() {
  static const Workload<CarEval> w = [] {
    Workload<CarEval> w;
    std::mt19937_64 rng(2);
    std::uniform_real_distribution<double> pos(-3, 3), ang(-1, 1), ref(-1, 1);
    while (static_cast<int>(w.x.size()) < kStates) {
      CarEval::VecN x(pos(rng), pos(rng), ang(rng), ang(rng));
      CarEval::RefDerivs yd;
      for (int i = 0; i < 2; ++i)
        for (int k = 0; k < CarEval::kRefCols; ++k) yd(i, k) = ref(rng);
      yd(0, 1) = 1.0;  // keep δ₁ away from 0
      CarEval::Result out;
      try {
        car_eval(false).evaluate(x, yd, out);
      } catch (const qsf::QsfError&) {
        continue;
      }
      w.x.push_back(x);
      w.yd.push_back(yd);
      w.u.push_back(out.u);
    }
    return w;
  }();
  return w;
}

/// The timed loop of every evaluator benchmark: one evaluation per iteration, cycling the states.
template <typename Eval>
void run_evaluations(benchmark::State& state, const Eval& ev, const Workload<Eval>& w) {
  typename Eval::Result out;
  int i = 0;
  for (auto _ : state) {
    ev.evaluate(w.x[i], w.yd[i], out);
    benchmark::DoNotOptimize(out.u.data());
    benchmark::ClobberMemory();
    i = (i + 1) % kStates;
  }
}

void BM_SlsEvaluate(benchmark::State& state, bool compiled) { run_evaluations(state, sls_eval(compiled), sls_work()); }
BENCHMARK_CAPTURE(BM_SlsEvaluate, compiled, true)->Name("BM_SlsEvaluate");
BENCHMARK_CAPTURE(BM_SlsEvaluate, reference, false)->Name("BM_SlsEvaluateReference");

void BM_SlsRhs(benchmark::State& state) {
  const auto& w = sls_work();
  int i = 0;
  for (auto _ : state) {
    SlsEval::VecN dx = models::rhs(sls(), w.x[i], w.u[i]);
    benchmark::DoNotOptimize(dx.data());
    benchmark::ClobberMemory();
    i = (i + 1) % kStates;
  }
}
BENCHMARK(BM_SlsRhs);

void BM_CarEvaluate(benchmark::State& state, bool compiled) { run_evaluations(state, car_eval(compiled), car_work()); }
BENCHMARK_CAPTURE(BM_CarEvaluate, compiled, true)->Name("BM_CarEvaluate");
BENCHMARK_CAPTURE(BM_CarEvaluate, reference, false)->Name("BM_CarEvaluateReference");

void BM_CarRhs(benchmark::State& state) {
  const auto& w = car_work();
  int i = 0;
  for (auto _ : state) {
    CarEval::VecN dx = models::rhs(car(), w.x[i], w.u[i]);
    benchmark::DoNotOptimize(dx.data());
    benchmark::ClobberMemory();
    i = (i + 1) % kStates;
  }
}
BENCHMARK(BM_CarRhs);

using SlsPmEval = qsf::QsfEvaluator<models::SlungLoadPointMass, 4>;

const SlsPmEval& sls_pm_eval(bool compiled) {
  static const models::SlungLoadPointMass model{};
  static const qsf::Structure S = qsf::analyze(model);
  static const SlsPmEval ref(model, S, gains_for(S.orders));
  static const SlsPmEval fast = [] {
    SlsPmEval ev(model, S, gains_for(S.orders));
    if (!registry::attach_compiled(ev)) throw std::runtime_error("sls_pm: compiled QSF refused");
    return ev;
  }();
  return compiled ? fast : ref;
}
/// States around hover (rod within 0.5 rad of vertical), references of unit size.
const Workload<SlsPmEval>& sls_pm_work() {
  static const Workload<SlsPmEval> w = [] {
    Workload<SlsPmEval> w;
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> ang(-0.5, 0.5), vel(-1, 1), ref(-1, 1);
    while (static_cast<int>(w.x.size()) < kStates) {
      SlsPmEval::VecN x;
      for (int i = 0; i < 10; ++i) x(i) = (i == 3 || i == 4) ? ang(rng) : vel(rng);
      SlsPmEval::RefDerivs yd;
      for (int i = 0; i < 3; ++i)
        for (int k = 0; k < SlsPmEval::kRefCols; ++k) yd(i, k) = ref(rng);
      SlsPmEval::Result out;
      try {
        sls_pm_eval(false).evaluate(x, yd, out);
      } catch (const qsf::QsfError&) {
        continue;
      }
      w.x.push_back(x), w.yd.push_back(yd), w.u.push_back(out.u);
    }
    return w;
  }();
  return w;
}

void BM_SlsPmEvaluate(benchmark::State& state, bool compiled) { run_evaluations(state, sls_pm_eval(compiled), sls_pm_work()); }
BENCHMARK_CAPTURE(BM_SlsPmEvaluate, compiled, true)->Name("BM_SlsPmEvaluate");
BENCHMARK_CAPTURE(BM_SlsPmEvaluate, reference, false)->Name("BM_SlsPmEvaluateReference");

}  // namespace

BENCHMARK_MAIN();
