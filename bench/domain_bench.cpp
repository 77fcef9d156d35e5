// bench/domain_bench.cpp — cost of `domain slice` (issue: SLS 400 × 400 in ≤ 3 s on 2 cores).
//
//   BM_SlsSlice/400     the default SLS slice (phi × alpha, centre output) at 400 × 400 with the
//                       known curves traced, as `domain --model sls slice --resolution 400` does
//                       (files not written); counters: points/s and points/s per core (threads),
//                       process CPU s per iteration and the wall time that means on idle cores
//   BM_SlsProbe         one generalized-state evaluation (D°, σ_rel, indicators), one thread
//   BM_CarSlice/400     the default car slice
// Run in Release:  domain_bench --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
#include "domain/domain.hpp"
#include "registry/registry.hpp"

#include <benchmark/benchmark.h>
#include <omp.h>

#include <ctime>
#include <random>

namespace {

void slice(benchmark::State& state, const char* model) {
  domain::SliceOptions o;
  o.resolution = static_cast<int>(state.range(0));
  long points = 0;
  const std::clock_t c0 = std::clock();  // process CPU time, all threads
  for (auto _ : state) {
    const auto r = domain::slice_model({model, "", {}}, o);
    benchmark::DoNotOptimize(r.sigma.data());
    points += static_cast<long>(r.nx * r.ny);
  }
  const double cpu = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  const double threads = omp_get_max_threads();
  state.counters["threads"] = threads;
  // On a shared machine wall time includes other processes' load; the process CPU time per
  // iteration divided by the thread count is the wall time the slice needs on idle cores.
  state.counters["cpu_s_per_iter"] = cpu / static_cast<double>(state.iterations());
  state.counters["idle_wall_s_per_iter"] = cpu / static_cast<double>(state.iterations()) / threads;
  state.counters["points_per_cpu_s"] = static_cast<double>(points) / cpu;
  state.counters["points_per_s"] = benchmark::Counter(static_cast<double>(points), benchmark::Counter::kIsRate);
  state.counters["points_per_s_per_core"] =
      benchmark::Counter(static_cast<double>(points) / threads, benchmark::Counter::kIsRate);
}
void BM_SlsSlice(benchmark::State& state) { slice(state, "sls"); }
void BM_CarSlice(benchmark::State& state) { slice(state, "car"); }
BENCHMARK(BM_SlsSlice)->Arg(400)->Iterations(2)->Unit(benchmark::kSecond)->UseRealTime();
BENCHMARK(BM_CarSlice)->Arg(400)->Iterations(2)->Unit(benchmark::kSecond)->UseRealTime();

void BM_SlsProbe(benchmark::State& state) {
  using Probe = domain::Probe<models::SlungLoad, registry::ModelTrait<models::SlungLoad>::jet_order>;
  static const models::SlungLoad model;
  static const Probe P(model, qsf::analyze(model));
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> U(-0.6, 0.6);
  std::vector<Probe::State> states(64, P.reference());
  for (auto& s : states) {
    for (int i = 3; i < 16; ++i) s.x(i) = U(rng);
    for (int k = 0; k <= 4; ++k) s.v1(0, k) = U(rng), s.v1(1, k) = U(rng);
  }
  std::size_t i = 0;
  for (auto _ : state) {
    const auto smp = P.evaluate(states[i]);
    benchmark::DoNotOptimize(smp.sigma);
    i = (i + 1) % states.size();
  }
}
BENCHMARK(BM_SlsProbe)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
