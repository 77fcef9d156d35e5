// verify/replay/log_map.hpp — logs as people have them, mapped onto a model's coordinates
// (`verify --replay LOG --columns MAP --time-unit us`, docs/verify.md "Replaying a log").
//
// A map says, per model coordinate (state or input name, or x1…, u1…), which log column holds it,
// with an optional affine scale (value = scale · column + offset: units, signs, PX4's normalized
// setpoints), which column is the time and in what unit, and optionally a Hamilton attitude
// quaternion (w, x, y, z; body → frame, as PX4's vehicle_attitude.q) to be turned into the
// model's ZYX Euler angles, R = R3(ψ) R2(θ) R1(φ). Two forms:
//   inline   --columns t=timestamp,p1=x,thrust=T            (NAME=COLUMN, comma-separated)
//   file     --columns MAP.json  (format "qsfv-log-map/1", README "Replaying a log"):
//            {"format": "qsfv-log-map/1", "time": "timestamp", "time_unit": "us",
//             "time_base": "vehicle_torque_setpoint",
//             "columns": {"p1": "vehicle_local_position.x",
//                         "thrust": {"column": "vehicle_thrust_setpoint.xyz[2]", "scale": -31.4}},
//             "quaternion": {"columns": ["vehicle_attitude.q[0]", "…q[1]", "…q[2]", "…q[3]"],
//                            "euler_zyx": ["phi", "theta", "psi"]}}
// A log is one CSV (columns found by name, in any order; unmapped coordinates by their own name)
// or a directory of per-topic CSVs as pyulog's ulog2csv writes them (`<log>_<topic>_<instance>.csv`,
// each with its own `timestamp`); there every column is `TOPIC.FIELD` and the topics are merged
// on the time base's samples: each other topic contributes its latest row not after the sample
// (what a controller running on that topic saw; no interpolation), and samples before every
// topic has started are dropped (counted in the log's notes).
#pragma once

#include "verify/loop/run_data.hpp"

#include <array>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace verify {

inline constexpr long kMaxLogSamples = 1'000'000;

struct FlightLog {
  std::string path;
  std::vector<double> t;
  RowMatrix x, u;                  ///< N × n, N × m
  std::vector<std::string> notes;  ///< how it was assembled (merged topics, dropped samples)
};

/// Where a coordinate comes from: `topic` "" for a single CSV.
struct ColumnRef {
  std::string topic, column;
  double scale = 1.0, offset = 0.0;
  std::string text() const { return topic.empty() ? column : topic + "." + column; }
};

struct QuaternionRef {
  std::array<ColumnRef, 4> wxyz;
  std::array<std::string, 3> euler;  ///< the coordinates φ, θ, ψ are written to
};

struct LogMap {
  std::string where = "--columns";  ///< for messages: "--columns" or the map file
  ColumnRef time;  ///< column "" = the default: t in a CSV, timestamp in a directory of topics
  std::string time_unit = "s";
  std::string time_base;                     ///< directory logs: the topic whose samples are the replay's
  std::map<std::string, ColumnRef> columns;  ///< coordinate name → source
  std::optional<QuaternionRef> quaternion;
};

/// Seconds per unit of "s", "ms", "us" (also "µs"), "ns"; InputError naming `where` otherwise.
double seconds_per(const std::string& unit, const std::string& where);

/// `--columns` text: a .json file (qsfv-log-map/1) or the inline NAME=COLUMN list. Coordinate
/// names are checked against the model's by `load_mapped_log`.
LogMap parse_log_map(const std::string& text);

/// ZYX Euler angles (φ, θ, ψ) of the unit quaternion q = (w, x, y, z), R(q) = R3(ψ) R2(θ) R1(φ);
/// q is normalized first (logged quaternions drift off the unit sphere in the last digits).
std::array<double, 3> euler_zyx_of_quaternion(const std::array<double, 4>& q);

/// A CSV log or a directory of per-topic CSVs through `map`, for the model's state and input
/// names. Throws InputError naming the file, line, column or map field and the value.
FlightLog load_mapped_log(const std::string& path, const LogMap& map, const std::vector<std::string>& state_names,
                          const std::vector<std::string>& input_names);

}  // namespace verify
