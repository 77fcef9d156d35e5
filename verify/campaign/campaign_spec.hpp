// verify/campaign/campaign_spec.hpp — campaign files (`verify --model sls --campaign FILE.json`): parsing,
// the per-run draws and the statistics of a metric over the runs. Pure functions: nothing here
// simulates; the caller applies each run's draws to a scenario and runs the loop.
//
// Campaign file format (strict JSON; the // comments below are explanations, not file syntax)
// ------------------------------------------------------------------------------------------
// A random campaign — N runs whose parameters, offsets and disturbance levels are drawn:
//
//   {
//     "format": "qsfv-campaign-spec/1",      // required, exactly this
//     "name": "sls-figure8-robust",          // required; [A-Za-z0-9_.-]{1,64}, no "..", not
//                                            //   starting with '.' or '-' (used in output file names)
//     "description": "free text",            // optional
//     "model": "sls",                        // required, non-empty (the caller checks it is registered)
//     "scenario": "figure8",                 // required: a built-in scenario name or a path to a .json
//     "runs": 200,                           // integer in [1, 100000]; required unless "grid" is given
//     "seed": 1,                             // optional unsigned integer ≤ 2^63 − 1, default 1
//     "actuator": "px4",                     // optional, passed through: ideal | clip | px4
//     "airmode": 0,                          // optional: PX4's MC_AIRMODE with px4
//     "fixed": { "control.rate": 100, "control.delay": 1 },   // variable -> number, every run
//     "vary": {                                               // variable -> distribution
//       "plant.m_L":  {"dist": "uniform", "min": -0.2, "max": 0.2, "relative": true},
//       "plant.L":    {"dist": "normal", "mean": 0, "std": 0.02, "relative": true},
//       "x0.0":       {"dist": "truncated_normal", "mean": 0, "std": 0.1, "min": -0.3, "max": 0.3},
//       "wind.speed": {"dist": "uniform", "min": 0, "max": 2}
//     },
//     "limits": { "tracking_rms": 1.0 }      // optional: check name -> number, passed through
//   }
//
// A grid campaign — the full factorial over listed values; "runs" may be left out (if given it
// must equal the number of grid points). "vary" may be combined with a grid: each grid point is
// then one run with its own draws.
//
//   { "format": "qsfv-campaign-spec/1", "name": "sls-rate-sweep", "model": "sls",
//     "scenario": "figure8",
//     "grid": { "control.rate": [50, 100, 250], "control.delay": [0, 1] } }   // 6 runs
//
// Variables are names [A-Za-z0-9_.\[\]]{1,64} that the model accepts (e.g. plant.m_L, x0.0,
// control.rate); each may appear in only one of fixed, vary and grid. Limit names use the same
// characters.
//
// Distributions (every key of a distribution object is checked; an unknown key is an error):
//   uniform           {"min", "max"}                  min < max, drawn on [min, max)
//   normal            {"mean", "std"}                 std >= 0
//   truncated_normal  {"mean", "std", "min", "max"}   std > 0, min < max, and [min, max] must
//                     hold probability >= 1e-6 of N(mean, std) (so rejection sampling ends)
//   "relative": true  (any distribution, default false) the run's value is nominal × (1 + draw)
//
// Run i (0-based):
//   fixed values, then grid point i, then the "vary" draws in file order from the portable
//   stream core::RandomStream(core::stream_seed(seed, i, 0)) — run i's values depend only on
//   (seed, i), not on the run count, the order the runs are drawn or the number of threads.
//   Grid point i is i in mixed radix over the grid lists with the FIRST listed variable varying
//   slowest: grid {"a": [1, 2, 3], "b": [10, 20]} gives (1,10) (1,20) (2,10) (2,20) (3,10) (3,20).
//
// Bounds (a file is at most 1 MiB): at most 100000 runs, 10000 values per grid variable, 100000
// grid points, 1000 keys per object, nesting depth 16. Every violation is a core::InputError
// (exit code 2) "FILE: FIELD: what, got VALUE", e.g.
//   camp.json: vary.plant.m_L.std: must be >= 0, got -1
// with echoed strings cut to 40 characters. Duplicate keys in an object are errors.
#pragma once

#include "core/errors.hpp"
#include "verify/config/actuator.hpp"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace verify {

/// The largest campaign seed (file and --seed): 2^63 − 1, so that it is stored exactly.
inline constexpr std::uint64_t kMaxSeed = 9223372036854775807ull;

inline constexpr const char* kCampaignFormat = "qsfv-campaign-spec/1";
inline constexpr long kMaxCampaignRuns = 100000;
inline constexpr std::size_t kMaxGridValues = 10000;      // per grid variable
inline constexpr long kMaxGridPoints = 100000;            // product of the grid sizes
inline constexpr std::size_t kMaxCampaignBytes = std::size_t{1} << 20;
inline constexpr std::size_t kMaxCampaignObjectKeys = 1000;
inline constexpr std::size_t kMaxCampaignDepth = 16;
/// Least probability mass of a truncated normal's interval: bounds the expected rejection
/// attempts per draw by 1e6.
inline constexpr double kMinTruncatedMass = 1e-6;
/// Rejection attempts before giving up: P(no accept) <= (1 - 1e-6)^1e8 ≈ e^-100, unreachable
/// for a parsed spec.
inline constexpr long kMaxRejectionAttempts = 100'000'000;

enum class Dist { uniform, normal, truncated_normal };

/// a, b = min, max (uniform, truncated_normal); mean, std (normal, truncated_normal).
struct Distribution {
  Dist dist;
  double a = 0, b = 0, mean = 0, std = 0;
  bool relative = false;
};

struct CampaignSpec {
  std::string source, text;  // file path as given, and the JSON text exactly (provenance)
  std::string name, description, model, scenario;
  std::optional<ActuatorKind> actuator;  ///< "actuator": passed through to every run
  std::optional<int> airmode;  ///< "airmode" (px4 actuator)
  long runs = 0;
  std::uint64_t seed = 1;
  std::vector<std::pair<std::string, double>> fixed;
  std::vector<std::pair<std::string, Distribution>> vary;         // file order
  std::vector<std::pair<std::string, std::vector<double>>> grid;  // file order
  std::vector<std::pair<std::string, double>> limits;
};

/// Returns an error text for a variable name the model rejects (e.g. "unknown parameter of model
/// sls (known: m_Q, m_L, …)"), nullopt for a known one. An empty function accepts every name.
using VariableCheck = std::function<std::optional<std::string>(const std::string&)>;

/// Parses and validates a campaign; `source` names the file in messages. @throws core::InputError
CampaignSpec parse_campaign(const std::string& text, const std::string& source, const VariableCheck& known);

/// Reads (a regular file of at most 1 MiB) and parses. @throws core::InputError naming the path
CampaignSpec load_campaign_file(const std::string& path, const VariableCheck& known);

/// Command-line --runs / --seed. --runs with a grid, or outside [1, 100000], is an InputError
/// naming "--runs".
void apply_overrides(CampaignSpec& spec, std::optional<long> runs, std::optional<std::uint64_t> seed);

/// The number of grid points (1 without a grid).
long grid_points(const CampaignSpec& spec);

/// P(a <= X <= b) for X ~ N(mean, std), std > 0, from the tail on the interval's side (no
/// cancellation far out in a tail).
double normal_mass(double mean, double std, double a, double b);

/// One value of run i. `relative`: value is the fraction to apply to the nominal (nominal ×
/// (1 + value)) — the caller applies it; otherwise the value itself.
struct Draw {
  std::string variable;
  double value;
  bool relative;
  friend bool operator==(const Draw&, const Draw&) = default;
};

/// Run i's values: fixed, then grid, then vary (draws in file order from
/// RandomStream(stream_seed(seed, i, 0))). @throws std::out_of_range if i is outside [0, runs)
std::vector<Draw> draw_run(const CampaignSpec& spec, long i);

/// Statistics of one metric over runs; non-finite values are skipped and counted in `missing`.
/// With count = 0 every statistic is 0 and argmin = argmax = -1.
struct MetricStats {
  long count = 0, missing = 0;
  double mean = 0, std = 0, min = 0, max = 0, p05 = 0, p50 = 0, p95 = 0, p99 = 0;
  long argmin = -1, argmax = -1;
};

/// std = sample standard deviation (n - 1; 0 for n = 1); percentiles by linear interpolation
/// between order statistics (R type 7); argmin/argmax index into `values` (first on ties).
MetricStats summarize(const std::vector<double>& values);

/// All fields by name; with count = 0 the statistics are null (there is no value, not a 0).
nlohmann::json to_json(const MetricStats& s);

}  // namespace verify
