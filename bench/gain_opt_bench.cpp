// bench/gain_opt_bench.cpp — cost of one gain_opt candidate (target: ≥ 10 candidates/s for the
// SLS on 2 cores).
//
//   BM_SlsCandidate   GainProblem::evaluate at seeded points of the unit box, the SLS's default
//                     scenarios (stabilize, figure8) run in parallel with OpenMP exactly as
//                     `gain_opt --model sls` does (files not written). Counters: candidates_per_s
//                     (wall) and cpu_s_per_candidate (process CPU, all threads).
// Run in Release:  gain_opt_bench --benchmark_min_time=5 --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
#include "gain_opt/objective.hpp"
#include "verify/config/scenario.hpp"

#include <benchmark/benchmark.h>

#include <ctime>
#include <random>

namespace {

void BM_SlsCandidate(benchmark::State& state) {
  std::vector<verify::Scenario> scs;
  for (const auto& s : verify::default_scenario_names("sls")) scs.push_back(verify::resolve_scenario("sls", s));
  gain_opt::GainProblem P(scs, gain_opt::ObjectiveSpec{}, {});
  (void)P.calibrate();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> U(0.3, 0.7);  // around the box centre: mostly completing runs
  std::vector<double> u = P.start();
  long candidates = 0;
  const std::clock_t c0 = std::clock();
  for (auto _ : state) {
    for (auto& v : u) v = U(rng);
    const auto e = P.evaluate(u);
    benchmark::DoNotOptimize(e);
    ++candidates;
  }
  const double cpu = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  state.counters["candidates_per_s"] = benchmark::Counter(static_cast<double>(candidates), benchmark::Counter::kIsRate);
  state.counters["cpu_s_per_candidate"] = cpu / static_cast<double>(candidates);
}
BENCHMARK(BM_SlsCandidate)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
