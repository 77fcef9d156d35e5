// domain/output.hpp — what every `domain` mode writes: the common HDF5 header of a
// `qsfv-domain/1` file, JSON summaries written atomically, and gnuplot runs to a PNG.
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <utility>
#include <vector>

namespace core::h5 {
class Writer;
}

namespace domain {

/// Known conditions as written to /conditions (attributes per name).
struct ConditionInfo {
  std::string name, description, source, kind;
  double threshold = 0, eps = 0;
  bool thesis = true;
};

/// What identifies a domain result: model, output choice, parameters and conditions.
struct Header {
  std::string model, output, mode;
  std::vector<std::pair<std::string, double>> params;
  std::vector<ConditionInfo> conditions;
  /// The QSFA structure the evaluator uses (empty for trajectory files).
  std::vector<int> r0, orders, independent, pivot_inputs, free_inputs;
  int zero_dynamics_dim = 0;
  bool full_linearization = false;
};

/// Structure of the header as JSON (for summaries).
nlohmann::json structure_json(const Header& h);

/// Root attributes format = "qsfv-domain/1", model, output, mode, qsfv_version, created;
/// /params, /conditions and (when known) /structure.
void write_header(core::h5::Writer& w, const Header& h);

/// Write `j` to `path` atomically (core::write_file_atomic). @throws core::IoError.
void write_json(const std::string& path, const nlohmann::json& j);

/// A string usable in a file name (non-alphanumerics → '_').
std::string file_token(const std::string& s);

}  // namespace domain
