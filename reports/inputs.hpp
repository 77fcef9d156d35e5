// reports/inputs.hpp — the files a report is made of, read into memory.
//
// The report reads files only (the layering: reports/ reads result files, never runs a job); the one piece of
// `verify` it uses is the HDF5 reader (core/h5io.hpp). Each file is dispatched on its root
// attribute `format`:
//
//   qsfv-run/1      a closed-loop verification run (docs/formats.md "Run files"): RunFile.
//   qsfv-run/2      the same datasets plus, per dataset, string attributes `names` and `units`
//                   (comma-separated, one per column), /x0 (n), /yd_derivatives (N × m·C) and
//                   /bodies (N × 3B, attrs bodies, names, units): RunFile. For /1 files the
//                   names and units come from the registry (states(), inputs(), the tracking
//                   layout's units) and the bodies from its body_positions(), when it has them.
//   qsfv-domain/1   a `domain` file, by its root attribute `mode`: a slice (heat map, read
//                   generically below, plus the singular curves /curves/NAME), a `check` (the
//                   soundness rows /soundness/NAME and their approach paths) or a `trajectory`
//                   (/t and /margins_rel/NAME). A heat map: the root attribute `heatmap`
//                   names a 2-D dataset; optional 1-D datasets /axis_x (columns) and /axis_y
//                   (rows) give its axes (a dataset stored as len(axis_x) × len(axis_y) is
//                   recognised by the lengths and transposed), root attributes x_label and
//                   y_label their names: DomainFile. A domain file without `heatmap` (e.g. a
//                   trajectory probe) is reported with its attributes and checks only.
//   qsfv-campaign/1 a campaign of runs (verify --campaign): CampaignFile.
//   qsfv-gainopt/1  a gain optimization, read generically: the 1-D dataset /history/objective
//                   (one value per evaluation) and, when present with the same length,
//                   /history/feasible (nonzero = feasible): GainoptFile.
//
// Any other format (or none) is an InputError naming the file and the format. For the generic
// formats, string attributes `label` and `units` on a dataset name its axis, and a `/checks`
// group with NAME_value / NAME_limit / NAME_pass / NAME_detail attributes is read as in a run.
#pragma once

#include "core/h5io.hpp"

#include <map>
#include <string>
#include <variant>
#include <vector>

namespace reports {

using RowMatrix = core::h5::RowMatrix;

inline constexpr const char* kRunFormat = "qsfv-run/1";
inline constexpr const char* kRunFormat2 = "qsfv-run/2";
inline constexpr const char* kDomainFormat = "qsfv-domain/1";
inline constexpr const char* kGainoptFormat = "qsfv-gainopt/1";
inline constexpr const char* kCampaignFormat = "qsfv-campaign/1";

/// One row of the /checks group: NAME_value, NAME_limit, NAME_pass, NAME_detail.
struct CheckRow {
  std::string name;
  double value = 0;
  bool has_limit = false;
  double limit = 0;
  bool has_pass = false;
  bool pass = false;
  std::string detail;
  std::string unit;  ///< NAME_unit (files before it: empty)
};

/// A root (or other) attribute rendered as text, for the "attributes" tables.
struct AttrText {
  std::string name;
  std::string text;
};

/// A domain indicator along a run: /margins/NAME with threshold_NAME and description_NAME.
struct MarginSeries {
  std::string name;
  std::string description;
  std::string unit;  ///< the dataset's `units` attribute (qsfv-run/2), else ""
  bool has_threshold = false;
  double threshold = 0;
  std::vector<double> values;  ///< N samples, aligned with RunFile::t
};

/// Per-column names and units of a dataset: the file's `names` / `units` attributes
/// (qsfv-run/2), else the registry's (qsfv-run/1); empty entries when unknown.
struct Columns {
  std::vector<std::string> names, units;
  bool from_file = false;
};

/// A `qsfv-run/1` or `qsfv-run/2` file.
struct RunFile {
  std::string path;
  std::string format;  ///< kRunFormat or kRunFormat2
  std::string model, scenario, output, qsfv_version, created, stop_reason;
  std::string frame;   ///< root attribute `frame` ("NED (…)" for the rotorcraft), "" when absent
  bool has_pass = false, pass = false;
  bool has_completed = false, completed = false;
  std::vector<std::pair<std::string, double>> params;  ///< /params, in file order
  std::vector<int> orders;                              ///< /controller orders
  std::vector<double> poles_re, poles_im;               ///< /controller poles (, poles_imag)
  std::vector<double> integral_poles;                  ///< /controller integral_poles (integral action; /z holds ξ_i first per chain)
  double designed_rate = 0;                             ///< /controller designed_rate, if any
  bool has_designed_rate = false;
  std::string solver_method;
  double rtol = 0, atol = 0;  ///< /solver rtol, atol (0 when absent)
  long long steps = -1, rhs_evals = -1;
  double wall_s = -1;

  std::vector<double> t;         ///< N sample times
  RowMatrix x, u, y, yd;         ///< N × n, N × m, N × m, N × m
  RowMatrix z, z_lin;            ///< N × nz (0 × 0 when absent)
  RowMatrix rotor;               ///< N × R rotor commands of a rotor model (0 × 0 when absent)
  RowMatrix K, Acl;              ///< /controller/K (m × nz), /controller/Acl (nz × nz); 0 × 0 when absent
  std::vector<double> x0;        ///< /x0 (qsfv-run/2), else empty
  RowMatrix yd_derivatives;      ///< /yd_derivatives, N × m·C (qsfv-run/2), else 0 × 0
  RowMatrix u_qsf;               ///< /u_qsf, N × m: a replayed log's exact QSF input (verify --replay LOG), else 0 × 0
  RowMatrix bodies;              ///< N × 3B body positions in `frame` (0 × 0 when unknown)
  std::vector<std::string> body_names;  ///< B names ("drone", "load")
  bool bodies_from_file = false;        ///< /bodies (else computed with the registry from /x)
  std::map<std::string, Columns> columns;  ///< "/x", "/u", "/y", "/yd", "/z", "/bodies", … → names, units
  std::vector<MarginSeries> margins;
  std::vector<CheckRow> checks;

  /// "<model>-<scenario>", the name `verify` gives the file and the prefix of its metrics.
  std::string id() const { return model + "-" + scenario; }
  /// Unit of column `col` of `dataset` ("" when unknown).
  std::string unit(const std::string& dataset, std::size_t col) const;
  /// Name of column `col` of `dataset` (`fallback` when unknown).
  std::string name(const std::string& dataset, std::size_t col, const std::string& fallback) const;
};

/// One condition of a `domain check` file (/soundness/NAME attributes).
struct SoundnessRow {
  std::string name, kind, detail, statement;
  bool pass = false;
  long samples = 0, on_singular = 0, off_regular = 0;
  double exponent = 0, exponent_min = 0, on_sigma_max = 0, off_sigma_min = 0;
  std::vector<double> distance;  ///< K distances of the approach (empty when not measured)
  RowMatrix sigma_rel;           ///< samples × K: σ_rel along each sample's approach
};

/// A singular curve of a slice: straight pieces (x0, y0, x1, y1) of an indicator's zero set.
struct SliceCurve {
  std::string name;
  RowMatrix segments;  ///< S × 4
};

/// A `qsfv-domain/1` file.
struct DomainFile {
  std::string path;
  std::string id;                  ///< the file name without extension
  std::string mode, model;         ///< root attributes ("slice", "check", "trajectory"; "" when absent)
  std::vector<AttrText> attrs;     ///< root attributes
  std::string heatmap;             ///< dataset path named by the `heatmap` attribute ("" = none)
  RowMatrix map;                   ///< ny × nx (rows follow axis_y, columns axis_x)
  std::vector<double> axis_x, axis_y;  ///< nx and ny values (indices 0.. when absent)
  std::string xlabel, ylabel, zlabel;
  std::vector<SliceCurve> curves;         ///< slice: /curves/NAME
  std::vector<SoundnessRow> soundness;    ///< check: /soundness/NAME
  std::vector<double> t;                  ///< trajectory: /t
  std::vector<MarginSeries> margins_rel;  ///< trajectory: /margins_rel/NAME (value / threshold)
  /// /checks rows; for check and trajectory files, one row per condition / indicator made
  /// from the file (soundness.NAME: pass; margin.NAME: min value / threshold ≥ 1).
  std::vector<CheckRow> checks;
};

/// A `qsfv-gainopt/1` file (generic).
struct GainoptFile {
  std::string path;
  std::string id;               ///< the file name without extension
  std::vector<AttrText> attrs;  ///< root attributes
  std::vector<double> objective;  ///< /history/objective, one value per evaluation
  std::vector<double> feasible;   ///< /history/feasible (1 / 0 per evaluation), empty when absent
  std::string ylabel;
  std::vector<CheckRow> checks;
};

/// A `qsfv-campaign/1` file (verify --campaign): per-run draws, metrics and pass flags.
struct CampaignFile {
  std::string path, id, name, model, scenario;
  std::vector<AttrText> attrs;                 ///< root attributes (the long JSON ones left out)
  std::vector<std::string> variables, metrics;  ///< /runs/draws columns, /runs/metrics rows
  std::vector<bool> relative;  ///< per variable: a relative draw (×(1 + d)); /runs/draws attr relative
  RowMatrix draws;             ///< N × V
  RowMatrix values;            ///< M × N (NaN: not computed in that run)
  std::vector<double> pass;    ///< N, 1 = the run passed
  std::vector<double> severity;  ///< N, a run's worst check value / limit (> 1 fails); empty in older files
  std::vector<std::pair<std::string, double>> limits;  ///< the campaign spec's check limits ("degradation", …)
  std::string statistics_json;  ///< the root attribute statistics_json (qsfv-campaign-stats/1)
  std::vector<CheckRow> checks;  ///< per verify check: the fraction of runs failing it (limit 0)
};

using Input = std::variant<RunFile, DomainFile, GainoptFile, CampaignFile>;

/// The root attribute `format` of an HDF5 file.
/// @throws InputError naming the file if it cannot be opened or has no `format` attribute.
std::string file_format(const std::string& path);

/// Reads one input file, dispatching on its `format`.
/// @throws InputError naming the file (and the dataset or attribute) if the file is missing,
///         not HDF5, of an unsupported format, or inconsistent with its format.
Input load_input(const std::string& path);

/// The /checks rows of an open file (empty when there is no /checks group).
std::vector<CheckRow> read_checks(const core::h5::Reader& r);

/// Path of an input, and a display kind ("run", "domain", "gainopt").
const std::string& input_path(const Input& in);
std::string input_kind(const Input& in);
std::string input_id(const Input& in);

}  // namespace reports
