// gain_opt — choose QSF chain poles with NLopt against costs and constraints over scenarios
// (README "gain_opt"; gain_opt/driver.hpp for the files, gain_opt/objective.hpp for the costs).
#include "gain_opt/driver.hpp"
#include "verify/campaign/campaign_spec.hpp"
#include "registry/registry.hpp"
#include "models/model_base.hpp"

#include "core/cli.hpp"
#include "core/files.hpp"
#include "core/process.hpp"

#include <CLI/CLI.hpp>

#include <iostream>

namespace {

/// The exact verify command that runs the optimized gains on the same scenarios (or campaign runs).
std::string next_step(const gain_opt::Config& cfg, const gain_opt::Outcome& o) {
  std::string cmd = "next: " + core::job_command("verify") + " --model " + cfg.model;
  if (!cfg.campaign_file.empty()) {
    cmd += " --campaign " + core::shell_word(cfg.campaign_file);
    if (cfg.campaign_runs) cmd += " --runs " + std::to_string(*cfg.campaign_runs);
    return cmd + " --gains " + core::shell_word(o.gains_path) + "   (the robust poles on the campaign they were tuned for)";
  }
  for (const auto& s : cfg.scenarios.empty() ? o.scenario_names : cfg.scenarios) cmd += " --scenario " + core::shell_word(s);
  return cmd + " --gains " + core::shell_word(o.gains_path) + "   (the optimized poles in closed loop; then report)";
}

/// The command line into cfg; --quiet, --no-plot, --percentile, --max-failing into the flags.
struct Flags {
  bool quiet = false, no_plot = false;
  double percentile = -1, max_failing = -1;
};
void add_options(CLI::App& app, gain_opt::Config& cfg, Flags& f) {
  app.add_option("--model", cfg.model, registry::model_choices())->required()->check(CLI::IsMember(registry::model_names()));
  app.add_option("--scenario", cfg.scenarios, "built-in scenario name or FILE.json (repeatable; default: the model's built-ins)");
  app.add_option("--objective", cfg.objective_file,
                 "objective file (qsfv-objective/1): weights, constraint limits, chain parameterization and bounds");
  app.add_option("--algorithm", cfg.algorithm,
                 "GLOBAL+LOCAL: GLOBAL isres|direct|crs|esch|none, LOCAL cobyla|bobyqa|sbplx|neldermead|none\n"
                 "(bobyqa/sbplx/neldermead run inside NLopt's AUGLAG for the constraints)")
      ->capture_default_str();
  app.add_option("--max-evals", cfg.max_evals, "distinct candidates to evaluate (default: car 150, sls 120)")
      ->check(core::cli::count_in(1, 100000));
  app.add_option("--seed", cfg.seed, "seed of NLopt's random generator (isres, crs, esch)")->capture_default_str();
  app.add_option("--global-fraction", cfg.global_fraction, "share of --max-evals for the global stage")
      ->check(core::cli::finite_in(0.0, 1.0, /*lo_closed=*/true))
      ->capture_default_str();
  app.add_option("--out", cfg.out_dir, "output directory")->capture_default_str();
  app.add_option("--perturb", cfg.perturb_file,
                 "perturbed plants, e.g. {\"params\": [{\"m_L\": 0.192}, {\"m_L\": 0.128}, {\"L\": 1.05}]};\n"
                 "\"controller\": \"nominal\" (default: the QSF keeps the nominal model) or \"matched\"");
  app.add_option("--campaign", cfg.campaign_file,
                 "robust gains: optimize the worst run of a campaign (a shipped NAME or FILE.json, as for verify --campaign:\n"
                 "sampled control, clipped rotors, plant mismatch, wind) instead of the ideal loop; constraints hold\n"
                 "in every run. Keep it small: each candidate runs every campaign run");
  app.add_option("--runs", cfg.campaign_runs,
                 "with --campaign: its first N runs only, the same runs as `verify --campaign FILE --runs N`\n"
                 "(each run's draws are seeded by its index)")
      ->check(CLI::Range(1L, verify::kMaxCampaignRuns));
  app.add_option("--percentile", f.percentile,
                 "with several plants (--campaign, --perturb): minimize this percentile of their objectives\n"
                 "(default 100: the worst plant)")
      ->check(core::cli::finite_in(0.0, 100.0));
  app.add_option("--max-failing", f.max_failing,
                 "with several plants: the constraints may fail in at most this fraction of them (default 0)")
      ->check(core::cli::finite_in(0.0, 1.0, /*lo_closed=*/true));
  app.add_flag("--integral", cfg.integral,
               "every candidate flies with integral action (verify --integral), each chain's integral pole its "
               "slowest pole; the gains file gets \"integral_poles\"");
  app.add_flag("--no-plot", f.no_plot, "do not draw the convergence plot");
  app.add_flag("--quiet", f.quiet, "no table on stdout and no progress line");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "qsfv gain_opt: choose the closed-loop poles of the QSF error chains with NLopt. Every candidate is\n"
      "run through full CVODE closed loops (all scenarios, in parallel; --perturb adds perturbed plants and\n"
      "optimizes the worst case). Objective: ISE + 2 % settling time + input activity, normalized by the\n"
      "scenarios' default poles (weights in --objective). Constraints: completed runs, domain indicators\n"
      "above their thresholds, rotor commands in [margin, 1 - margin] (rotorcraft) or the model's input bound\n"
      "(e.g. the car's |phi|, constraints.input_bound).\n"
      "Writes DIR/<model>-gains.json (qsfv-gains/1, for `verify --gains`), <model>-history.h5\n"
      "(qsfv-gainopt/1), <model>-summary.json and <model>-convergence.png.\n"
      "Exit 0: a feasible optimum was found and it passes verify's checks on the scenarios; 1: no feasible\n"
      "candidate, or the optimum fails a verify check (named); 2: bad input; 4: the results could not be\n"
      "written (disk full, read-only; nothing kept)."};
  gain_opt::Config cfg;
  Flags flags;
  add_options(app, cfg, flags);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  core::install_signal_cleanup();
  const bool quiet = flags.quiet;  // (read after parsing)
  cfg.plot = !flags.no_plot;
  if (flags.percentile >= 0) cfg.percentile = flags.percentile;
  if (flags.max_failing >= 0) cfg.max_failing = flags.max_failing;
  cfg.progress = !quiet;
  try {
    const gain_opt::Outcome o = gain_opt::run(cfg);
    if (!quiet) {
      gain_opt::print_summary(o, cfg.model, std::cout);
      if (o.result.feasible && o.verify_pass) std::cout << next_step(cfg, o) << "\n";
    }
    if (o.result.feasible && !o.verify_pass)
      std::cerr << "gain_opt: the optimized design fails verify's checks (" << o.verify_failures << "); exit 1\n";
    return o.result.feasible && o.verify_pass ? 0 : 1;
  } catch (...) {
    return core::exit_code_of("gain_opt", std::current_exception());
  }
}
