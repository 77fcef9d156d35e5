// verify/replay/replay.hpp — logged flights and SITL runs against the exact QSF
// (`verify --model M --replay LOG [--scenario S]`, README "Replaying a log").
//
// A log holds, per sample, the time, the state and the input the flying controller applied:
//   CSV   a header line `t,<state names or x1..xn>,<input names or u1..um>` (the model's order,
//         README "Models"), then one row of numbers per sample, t strictly increasing;
//   HDF5  datasets /t (N), /x (N × n), /u (N × m) — e.g. a qsfv-run/2 file.
// The scenario gives the reference, the poles and the controller's parameters. At every sample
// the exact QSF is evaluated at the logged state; the report is how far the logged input is from
// it (per input max/RMS absolute, max relative, the worst sample), the flat output's tracking error
// and the domain margins along the log.
#pragma once

#include "verify/run/run.hpp"
#include "verify/config/scenario.hpp"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace verify {

inline constexpr long kMaxLogSamples = 1'000'000;

struct FlightLog {
  std::string path;
  std::vector<double> t;
  RowMatrix x, u;  ///< N × n, N × m
};

/// Read a CSV or HDF5 log for a model with n states and m inputs (names for the CSV header).
/// Throws InputError naming the file, the line/column or dataset and the value.
FlightLog load_flight_log(const std::string& path, const std::vector<std::string>& state_names,
                          const std::vector<std::string>& input_names);

/// The replay's checks: `agreement` (max relative |u_log − u_QSF|, limit `limits.agreement`),
/// `tracking` (final |y − y_d|), `margins` (smallest indicator / threshold along the log).
struct ReplayResult {
  std::string model, scenario, log;
  long samples = 0, not_evaluable = 0;
  std::vector<CheckResult> checks;
  bool pass = false;
  nlohmann::json summary;  ///< everything above, for the JSON file
};

ReplayResult replay_log(const Scenario& sc, const std::string& log_path, const RunOptions& opt);

}  // namespace verify
