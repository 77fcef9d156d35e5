// bench/gain_opt_bench.cpp — cost of one gain_opt candidate (target: ≥ 10 candidates/s for the
// SLS on 2 cores).
//
//   BM_SlsCandidate   GainProblem::evaluate at seeded points of the unit box, the SLS's default
//                     scenarios (stabilize, figure8) run in parallel with OpenMP exactly as
//                     `gain_opt --model sls` does (files not written). Counters: candidates_per_s
//                     (wall) and cpu_s_per_candidate (process CPU, all threads).
//   BM_SlsCampaignCandidate  the same for robust gains: `gain_opt --model sls --campaign
//                     verify/campaigns/sls-figure8-robust.json --runs 32` — every candidate runs
//                     the campaign's first 32 runs (100 Hz ZOH, PX4 allocation, wind, gusts, drag)
//                     and their shared ideal loop (target: ≥ 1 candidate/s on 2 cores).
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

void BM_SlsCampaignCandidate(benchmark::State& state) {
  std::vector<verify::Scenario> scs(1);
  std::vector<gain_opt::PlantVariant> plants =
      gain_opt::campaign_plants(QSFV_SOURCE_DIR "/verify/campaigns/sls-figure8-robust.json", "sls", scs[0], 32);
  gain_opt::GainProblem P(scs, gain_opt::ObjectiveSpec{}, plants);
  (void)P.calibrate();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> U(0.3, 0.7);
  std::vector<double> u = P.start();
  long candidates = 0;
  for (auto _ : state) {
    for (auto& v : u) v = U(rng);
    const auto e = P.evaluate(u);
    benchmark::DoNotOptimize(e);
    ++candidates;
  }
  state.counters["candidates_per_s"] = benchmark::Counter(static_cast<double>(candidates), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SlsCampaignCandidate)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
