// verify/replay/replay.hpp — logged flights and SITL runs against the exact QSF
// (`verify --model M --replay LOG [--scenario S]`, README "Replaying a log").
//
// A log holds, per sample, the time, the state and the input the flying controller applied:
//   CSV   a header naming t, the states and the inputs (the model's names or x1..xn, u1..um, in
//         any order; other columns are ignored), then one row of numbers per sample, t strictly
//         increasing; --columns/--time-unit map other names and units (verify/replay/log_map.hpp);
//   a directory of per-topic CSVs (pyulog's ulog2csv of a PX4 ULog), merged by time through a map;
//   HDF5  datasets /t (N), /x (N × n), /u (N × m) — e.g. a qsfv-run/2 file.
// The scenario gives the reference, the poles and the controller's parameters. At every sample
// the exact QSF is evaluated at the logged state; the report is how far the logged input is from
// it (per input max/RMS absolute, max relative, the worst sample), the flat output's tracking error
// and the domain margins along the log.
#pragma once

#include "verify/run/run.hpp"
#include "verify/config/scenario.hpp"
#include "verify/replay/log_map.hpp"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace verify {

/// Read a CSV or HDF5 log, or a directory of per-topic CSVs, for a model with these state and
/// input names, through `map` (CSV only; verify/replay/log_map.hpp). Throws InputError naming the
/// file, the line/column or dataset and the value.
FlightLog load_flight_log(const std::string& path, const std::vector<std::string>& state_names,
                          const std::vector<std::string>& input_names, const LogMap& map);
FlightLog load_flight_log(const std::string& path, const std::vector<std::string>& state_names,
                          const std::vector<std::string>& input_names);

/// The replay's checks: `agreement` (max relative |u_log − u_QSF|, limit `limits.agreement`),
/// `tracking` (final |y − y_d|), `margins` (smallest indicator / threshold along the log).
struct ReplayResult {
  std::string model, scenario, log;
  long samples = 0, not_evaluable = 0;
  std::vector<CheckResult> checks;
  bool pass = false;
  std::vector<std::string> notes;  ///< how the log was assembled (merged topics, dropped samples)
  nlohmann::json summary;  ///< everything above, for the JSON file
  /// The log as a run (qsfv-run/2 with /u_qsf: the exact QSF's input at each logged state; x, u
  /// the log's), for the run file and report's figures.
  RunData run;
};

ReplayResult replay_log(const Scenario& sc, const std::string& log_path, const RunOptions& opt, const LogMap& map);
/// The same with the log's own column names and time in seconds.
ReplayResult replay_log(const Scenario& sc, const std::string& log_path, const RunOptions& opt);

}  // namespace verify
