// bench/verify_bench.cpp — whole verification runs through verify::run_scenario (docs/performance.md): structure analysis, gains, the CVODE integration with root functions, dense
// sampling at the scenario rate (one QSF evaluation per sample), and all checks (including
// e^{A_cl t} per sample). No files are written.
//
//   BM_Run/sls_figure8_{adams,bdf}        40 s simulated at rtol 1e−10   (target ≤ 0.3 s wall)
//   BM_Run/sls_stabilize_{adams,bdf}      15 s simulated                (target ≤ 0.1 s)
//   BM_Run/car_thesis_circle_{adams,bdf}  400 s simulated               (target ≤ 0.05 s)
//   BM_Run/sls_figure8_zoh{100,250}       the same figure8 with a sampled controller (ZOH at 100 /
//                                         250 Hz, no delay, ideal actuator; integrator auto = ERK):
//                                         loop_s ≤ 1.2× / 1.5× sls_figure8_adams's loop_s. The run
//                                         also integrates the ideal loop (the degradation check's
//                                         yardstick), so compare loop_s, not the run time.
//
// Counters (per run): steps, rhs_evals (integrator RHS calls; BDF's difference-quotient Jacobian
// calls are not included), root_evals, loop_s (wall time of the integration loop, which includes
// the sampling), us_per_rhs = loop_s / rhs_evals. The benchmark's own time is the whole run.
// Run in Release:
//   verify_bench --benchmark_min_time=1 --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
#include "verify/run/run.hpp"
#include "verify/config/scenario.hpp"

#include <benchmark/benchmark.h>

#include <string>

namespace {

void BM_Run(benchmark::State& state, const std::string& model, const std::string& scenario, const std::string& method,
            double control_rate = 0) {
  const verify::Scenario sc = verify::builtin_scenario(model, scenario);
  verify::RunOptions opt;
  opt.method = method;
  if (control_rate > 0) opt.control_rate = control_rate;
  verify::SolverInfo last;
  double loop_s = 0;
  for (auto _ : state) {
    verify::RunData r = verify::run_scenario(sc, opt);
    benchmark::DoNotOptimize(r.checks.data());
    last = r.solver;
    loop_s += r.solver.wall_s;
    if (!r.completed) state.SkipWithError(("run stopped early: " + r.stop_reason).c_str());
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["steps"] = static_cast<double>(last.steps);
  state.counters["rhs_evals"] = static_cast<double>(last.rhs_evals);
  state.counters["root_evals"] = static_cast<double>(last.root_evals);
  state.counters["loop_s"] = loop_s / n;
  state.counters["us_per_rhs"] = last.rhs_evals > 0 ? 1e6 * loop_s / n / static_cast<double>(last.rhs_evals) : 0.0;
}

#define QSFV_RUN_BENCH(label, model, scenario)                                                    \
  BENCHMARK_CAPTURE(BM_Run, label##_adams, model, scenario, "adams")->Unit(benchmark::kMillisecond)->UseRealTime(); \
  BENCHMARK_CAPTURE(BM_Run, label##_bdf, model, scenario, "bdf")->Unit(benchmark::kMillisecond)->UseRealTime()

QSFV_RUN_BENCH(sls_figure8, "sls", "figure8");
QSFV_RUN_BENCH(sls_stabilize, "sls", "stabilize");
QSFV_RUN_BENCH(car_thesis_circle, "car", "thesis-circle");
BENCHMARK_CAPTURE(BM_Run, sls_figure8_zoh100, "sls", "figure8", "auto", 100.0)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_Run, sls_figure8_zoh250, "sls", "figure8", "auto", 250.0)->Unit(benchmark::kMillisecond)->UseRealTime();
// The same sampled loops on ARKODE's ERKStep (the same Dormand–Prince table): what the own integrator saves.
BENCHMARK_CAPTURE(BM_Run, sls_figure8_zoh100_arkode, "sls", "figure8", "arkode-erk", 100.0)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_Run, sls_figure8_zoh250_arkode, "sls", "figure8", "arkode-erk", 250.0)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
