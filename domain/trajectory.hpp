// domain/trajectory.hpp — `domain trajectory FILE.h5`: how close a `verify` run (qsfv-run/2)
// comes to the QSF's singular domain. For every margin /margins/NAME with its threshold (attribute
// threshold_NAME of /margins) the ratio value/threshold is formed over time; its minimum is the
// closest approach to that indicator (below 1: the run crossed the threshold). The overall closest
// approach is the smallest ratio over all indicators, reported with its time and state.
#pragma once

#include "domain/output.hpp"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace domain {

struct MarginTrace {
  std::string name, description;
  double threshold = 0;
  std::vector<double> value, ratio;  ///< per sample; ratio = value / threshold
  double min_ratio = 0, t_min = 0, value_at_min = 0;
  std::size_t k_min = 0;
};

struct TrajectoryResult {
  Header header;
  std::string source, scenario;
  std::vector<double> t;
  std::size_t n = 0;               ///< state dimension
  std::vector<double> x;           ///< N × n row-major
  std::vector<MarginTrace> margins;
  int closest = -1;                ///< index into margins
  bool pass = false;               ///< every ratio ≥ 1
};

/// Read and analyse a run file. Throws InputError when the file is missing, not qsfv-run/2, or
/// lacks /t, /x or margins.
TrajectoryResult analyse_trajectory(const std::string& path);

/// DIR/<stem>.h5 (qsfv-domain/1, mode trajectory), DIR/<stem>.png, DIR/<stem>.json; returns the summary.
nlohmann::json write_trajectory(const TrajectoryResult& r, const std::string& dir, const std::string& stem, bool plot = true);
nlohmann::json trajectory_summary(const TrajectoryResult& r);
std::string trajectory_table(const TrajectoryResult& r);

}  // namespace domain
