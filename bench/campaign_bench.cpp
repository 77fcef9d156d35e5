// bench/campaign_bench.cpp — campaign throughput: the shipped SLS figure-8 campaign
// (verify/campaigns/sls-figure8-robust.json: 100 Hz ZOH, one sample of delay, PX4 clipped mixer,
// m_L ± 20 %, L ± 5 %, wind, Dryden gusts, drag), its first 16 runs per iteration, on 1 and 2
// OpenMP threads. Counter runs_per_s (wall); the ratio of the two is the thread speed-up.
// The ideal loop (the yardstick of `degradation`) is computed once per campaign, as verify does;
// files are not written.
// Run in Release:  campaign_bench --benchmark_min_time=1 --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
#include "verify/campaign/campaign.hpp"
#include "verify/config/scenario.hpp"

#include <benchmark/benchmark.h>

namespace {

void BM_SlsFigure8Campaign(benchmark::State& state) {
  verify::CampaignSpec spec = verify::load_campaign_file(QSFV_SOURCE_DIR "/verify/campaigns/sls-figure8-robust.json",
                                                         verify::campaign_variables("sls"));
  spec.runs = 16;
  const verify::Scenario base = verify::builtin_scenario("sls", spec.scenario);
  const int threads = static_cast<int>(state.range(0));
  long runs = 0;
  for (auto _ : state) {
    const auto res = verify::run_campaign(spec, base, {}, {}, threads, {false, 5.0});
    benchmark::DoNotOptimize(res.runs.data());
    runs += static_cast<long>(res.runs.size());
  }
  state.counters["runs_per_s"] = benchmark::Counter(static_cast<double>(runs), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SlsFigure8Campaign)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
