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
//   BM_<Model>Export[Float]   the exported QSF of the same evaluator (verify --export; qsf/export.hpp),
//                             compiled at start with cc -std=c99 -O2 (generic x86-64), in double
//                             or float, on the same states — targets: sls_pm ≤ 190 ns, car ≤ 100 ns
//   BM_<Model>ExportO3        the same in double at -O3, the flags the closed-form anchors were timed with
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
#include "bench/exported_qsf.hpp"

#include <benchmark/benchmark.h>

#include <complex>
#include <cmath>
#include <stdexcept>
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

/// The exported QSF on a workload: x and yd (row-major m × nyd) per state in T (double or float),
/// checked once against the workload's u before timing.
template <typename T, typename Eval>
void run_export(benchmark::State& state, const bench::ExportedQsf& ex, const Workload<Eval>& w) {
  constexpr int n = Eval::n, m = Eval::m;
  const int nyd = ex.nyd;
  std::vector<T> x(static_cast<std::size_t>(kStates * n)), yd(static_cast<std::size_t>(kStates * m * nyd));
  for (int s = 0; s < kStates; ++s) {
    for (int i = 0; i < n; ++i) x[static_cast<std::size_t>(s * n + i)] = static_cast<T>(w.x[s](i));
    for (int i = 0; i < m; ++i)
      for (int k = 0; k < nyd; ++k) yd[static_cast<std::size_t>((s * m + i) * nyd + k)] = static_cast<T>(w.yd[s](i, k));
  }
  T u[m];
  double worst = 0;
  for (int s = 0; s < kStates; ++s) {
    if (ex.eval(&x[static_cast<std::size_t>(s * n)], &yd[static_cast<std::size_t>(s * m * nyd)], nullptr, u, nullptr) != 0)
      return state.SkipWithError("the export returned a status at a workload state");
    for (int i = 0; i < m; ++i)
      worst = std::max(worst, std::abs(u[i] - w.u[s](i)) / std::max(1.0, std::abs(w.u[s](i))));
  }
  state.counters["worst_rel_diff"] = worst;
  if (!(worst < (sizeof(T) == sizeof(double) ? 1e-9 : 1e-1))) return state.SkipWithError("the export disagrees with the evaluator");
  int i = 0;
  for (auto _ : state) {
    const int status = ex.eval(&x[static_cast<std::size_t>(i * n)], &yd[static_cast<std::size_t>(i * m * nyd)], nullptr, u, nullptr);
    benchmark::DoNotOptimize(status);
    benchmark::DoNotOptimize(u);
    benchmark::ClobberMemory();
    i = (i + 1) % kStates;
  }
}

/// kind 0: double at -O2, 1: float at -O2, 2: double at -O3 (the closed-form anchors' flags).
template <typename Eval>
const bench::ExportedQsf& exported(const Eval& ev, int kind) {
  static const bench::ExportedQsf d = bench::load_export(ev, false, "-O2"), f = bench::load_export(ev, true, "-O2"),
                                  d3 = bench::load_export(ev, false, "-O3");
  return kind == 0 ? d : kind == 1 ? f : d3;
}

/// The export of ev in `kind` (as for exported()) timed on workload w.
template <typename Eval>
void export_benchmark(benchmark::State& state, const Eval& ev, const Workload<Eval>& w, int kind) {
  const auto& ex = exported(ev, kind);
  kind == 1 ? run_export<float>(state, ex, w) : run_export<double>(state, ex, w);
}
void BM_CarExport(benchmark::State& s, int kind) { export_benchmark(s, car_eval(true), car_work(), kind); }
void BM_SlsPmExport(benchmark::State& s, int kind) { export_benchmark(s, sls_pm_eval(true), sls_pm_work(), kind); }
void BM_SlsExport(benchmark::State& s, int kind) { export_benchmark(s, sls_eval(true), sls_work(), kind); }
#define QSFV_EXPORT_BENCHMARKS(fn)                                \
  BENCHMARK_CAPTURE(fn, double, 0)->Name(#fn);                    \
  BENCHMARK_CAPTURE(fn, float, 1)->Name(#fn "Float");             \
  BENCHMARK_CAPTURE(fn, double_O3, 2)->Name(#fn "O3")
QSFV_EXPORT_BENCHMARKS(BM_CarExport);
QSFV_EXPORT_BENCHMARKS(BM_SlsPmExport);
QSFV_EXPORT_BENCHMARKS(BM_SlsExport);
#undef QSFV_EXPORT_BENCHMARKS

}  // namespace

BENCHMARK_MAIN();
