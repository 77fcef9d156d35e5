// verify/campaign/campaign.hpp — Monte Carlo campaigns and sweeps of closed-loop runs
// (`verify --model M --campaign FILE.json`, README "Campaigns").
//
// A campaign (verify/campaign/campaign_spec.hpp) draws, for run i, values of variables from (seed, i)
// alone; setup_run() applies them to the scenario and the run options:
//   plant.NAME          plant parameter (the controller keeps the nominal; relative: ×(1 + draw))
//   x0.I                offset added to x0[I] (relative: x0[I] × (1 + draw))
//   control.rate        sampled-data rate [Hz]         control.delay   delay [periods]
//   rotor_lag           rotor time constant [s]        disturbance.F   a disturbance field (wind_speed, …)
// Each run's disturbance seed is stream 1 of (seed, i). The runs are spread over OpenMP threads
// and MPI ranks (verify/campaign/ranks.hpp): rank r takes runs r, r + size, …; rank 0 gathers the
// per-run summaries (metrics, pass flags, draws — no time series) and writes
//   DIR/<name>.campaign.h5   (qsfv-campaign/1)   and   DIR/<name>.campaign.json (statistics).
// Every number in them is the same for 1 or 2 threads and 1 or K ranks; only the timing differs.
#pragma once

#include "verify/campaign/campaign_spec.hpp"
#include "verify/campaign/ranks.hpp"
#include "verify/run/run.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace verify {

/// What a campaign keeps of one run.
struct CampaignRun {
  long index = 0;
  std::vector<Draw> draws;
  std::uint64_t disturbance_seed = 0;
  bool pass = false, completed = false;
  double t_end = 0, wall_s = 0;  ///< wall_s: the closed loop's integration
  int rank = 0;                  ///< the MPI rank that ran it (any rank gives the same result)
  double run_s = 0;              ///< wall time of the whole run on its rank (set-up, both loops, checks)
  std::string stop_reason;
  std::vector<std::pair<std::string, double>> metrics;  ///< check values and their numeric details
  std::vector<std::pair<std::string, bool>> checks;     ///< check name → pass
  double severity = 0;  ///< worst value/limit ratio of a check (> 1: fails); ranks the worst run
};

struct CampaignResult {
  CampaignSpec spec;
  std::vector<CampaignRun> runs;  ///< by index
  int ranks = 1, threads = 1;
  double wall_s = 0;
};

/// The variables a campaign of `model` may set (for parse_campaign).
VariableCheck campaign_variables(const std::string& model);

/// Load a campaign file for `model`: a file for another model is refused naming both, then its
/// variables are checked against the model. Throws InputError naming the file.
CampaignSpec load_campaign_for(const std::string& path, const std::string& model);

/// The file a --campaign argument names: a shipped campaign by name (no '/' and no ".json":
/// verify/campaigns/NAME.json of the checkout, e.g. `sls-figure8-robust`), else the argument (a
/// repository-relative path of a shipped file resolved by core::shipped_path). Throws InputError
/// for an unknown name, listing the shipped ones.
std::string campaign_path(const std::string& arg);

/// A campaign shipped in verify/campaigns/ (`verify --list-campaigns`).
struct ShippedCampaign {
  std::string name, model, description, path;
  long runs = 0;
};
std::vector<ShippedCampaign> shipped_campaigns();

/// The campaign's base scenario: a built-in name, or a .json path relative to the campaign file.
Scenario campaign_base_scenario(const CampaignSpec& spec);

/// A run of the campaign: the scenario and options with run i's draws applied.
struct RunSetup {
  Scenario scenario;
  RunOptions options;
  std::vector<Draw> draws;
  std::uint64_t disturbance_seed = 0;
};
/// Run i's setup from the base scenario and options. Throws InputError naming the variable.
RunSetup setup_run(const CampaignSpec& spec, const Scenario& base, const RunOptions& base_opt, long i);

/// How far a check is from its limit: value/limit (limit/value for ≥ checks), > 1 fails; 1e300
/// when the value is not finite. A run's severity is the largest over its checks.
double check_ratio(const CheckResult& c);

/// The campaign's summary of one finished run.
CampaignRun summarize_run(const RunSetup& setup, long i, const RunData& run);

/// Progress of a campaign on stderr: a line every `every_s` seconds (also when stderr is not a
/// terminal) and one at the end; off when `enabled` is false.
struct CampaignProgressOptions {
  bool enabled = true;
  double every_s = 5.0;
};

/// Run this rank's share of the campaign (OpenMP over runs, `threads` ≤ 0: the OpenMP default)
/// and gather every run on rank 0 (other ranks get an empty result). Throws InputError (on every
/// rank) when a run's draws cannot be applied (e.g. a drawn mass ≤ 0): the file is at fault.
CampaignResult run_campaign(const CampaignSpec& spec, const Scenario& base, const RunOptions& base_opt,
                            const ranks::World& world, int threads, const CampaignProgressOptions& progress);

/// The statistics JSON (format qsfv-campaign-stats/1): per metric mean, std, percentiles, worst
/// value and its run; failing fraction and failing runs; the worst run. Timing in "timing" only.
nlohmann::json campaign_statistics(const CampaignResult& result);
/// The worst run: failing before passing, stopped early before completed, then the largest
/// severity (−1 if there are no runs).
long worst_run(const CampaignResult& result);
/// Write the qsfv-campaign/1 file (temporary name, renamed when complete).
void write_campaign_h5(const CampaignResult& result, const nlohmann::json& statistics, const nlohmann::json& provenance,
                       const std::string& path);
/// The bytes write_campaign_h5 would write to `path` (for core::OutputDir::stage).
std::string campaign_h5_image(const CampaignResult& result, const nlohmann::json& statistics, const nlohmann::json& provenance,
                              const std::string& path);

}  // namespace verify
