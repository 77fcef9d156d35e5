// reports/baseline.hpp — numeric regression against a committed baseline (CI).
//
// Metrics. Every input contributes named numbers:
//   * each check of a run: "<model>-<scenario>.<check>" = /checks <check>_value
//     (for domain / gain_opt files with a /checks group: "<file stem>.<check>");
//   * whether it passed: "<model>-<scenario>.<check>.pass" = /checks <check>_pass (1 or 0) —
//     compared exactly, so a check that flips is a regression even when its value moved by
//     less than the tolerance (e.g. a value sitting on its limit);
//   * a run's headline metric, the RMS tracking error per output i = 1..m:
//     "<model>-<scenario>.tracking_rms.<i>" = sqrt(mean_k (y_i − y_d,i)²) over the samples
//     (the same number as verify's summary `checks.tracking.rms`).
// Solver statistics (steps, RHS evaluations, wall time) are not metrics: they differ across
// machines without anything being wrong.
//
// Baseline file (format `qsfv-baseline/1`):
//   {"format": "qsfv-baseline/1",
//    "metrics": {"sls-stabilize.linearity": {"value": 2.73e-10, "abs_tol": 1e-07, "rel_tol": 1e-06}, …}}
// Non-finite values are written as the strings "nan", "inf", "-inf". Other top-level keys
// (e.g. "tolerance_rule") are ignored on reading; inside a metric only value, abs_tol and
// rel_tol are allowed (a typo such as "reltol" is an error naming it, as in every input file).
//
// Comparison (numpy.isclose's rule): a metric holds when
//     |now − baseline| ≤ abs_tol + rel_tol · |baseline|
// (NaN holds only against NaN, ±inf only against the same infinity). Verdicts: ok,
// REGRESSION (fails), missing (in the baseline, not in the runs: fails), new (in the runs, not
// in the baseline: reported, does not fail).
//
// Default tolerances (`--update-baseline`), also written into the baseline's "tolerance_rule":
//     check values, tracking RMS:  rel_tol = 1e-6,
//                                  abs_tol = max(1000 · rtol, 1e-12), rtol = the run's CVODE
//                                  relative tolerance (/solver rtol; 1e-10 when the file has
//                                  none) — 1e-7 at the default rtol 1e-10;
//                                  and for a check value below 1e-2 · |limit|, at least
//                                  1e-2 · |limit|;
//     pass flags:                  abs_tol = rel_tol = 0 (exact).
// Why an absolute floor tied to rtol, and not one relative to the value (such as 10 × value):
// every check is computed from a trajectory integrated at tolerance rtol. Its global error is
// typically 10–100 × rtol (sls/figure8's linearity is 6.8e-9 at rtol 1e-10), and on another
// machine (compiler, libm, FMA) round-off changes the adaptive step sequence, so the error is a
// different draw of the same size. Values at that noise level (linearity, energy, decay
// deviation, a converged tracking error: 1e-13 … 1e-8) can therefore change by orders of
// magnitude relative to themselves without anything being wrong, but not by more than about
// 10 × the largest of them, 1000 × rtol. Some checks amplify that noise: `decay`'s logged rate
// is fitted down to 1000 × the integrator's error, so its deviation (1e−7 … 1e−5 on exact loops)
// moves with the error's draw. A value two orders of magnitude below its limit is noise with
// respect to what the check tests, so it may also move by 1e-2 of the limit (1e-4 for decay's
// 0.01; 1e-5 for tracking_final's 1e-3; for linearity and energy this is ≤ 1000 · rtol) and stays
// ≥ 50 × below the limit, while a real failure of the property moves it to the order of the
// limit (gains 5 % slower than claimed: decay 0.05).
// Every real change still exceeds the floor: an inexact
// linearization (≥ 1e-6, the linearity limit), a rotor command leaving [0, 1] by more than
// 1e-7, a gain or parameter change (it moves margins, tracking RMS and input peaks by far more
// than 1e-6 relative); and a check that changes its verdict fails through its pass flag.
// Tolerances in a baseline may be edited by hand; `--update-baseline` recomputes them all.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace reports {

inline constexpr const char* kBaselineFormat = "qsfv-baseline/1";
inline constexpr double kDefaultRelTol = 1e-6;
inline constexpr double kAbsTolPerRtol = 1000.0;
inline constexpr double kAbsTolFloor = 1e-12;
inline constexpr double kDefaultRtol = 1e-10;
inline constexpr double kNoiseBelowLimit = 1e-2;   ///< |value| < this·|limit|: noise w.r.t. the check
inline constexpr double kAbsTolPerLimit = 1e-2;    ///< … then abs_tol ≥ this·|limit|

/// A metric measured now, with the integration tolerance it was computed at (for the default
/// absolute tolerance; 0 = unknown, the default rtol is assumed).
struct Measured {
  double value = 0;
  double rtol = 0;
  std::string source;  ///< the file it came from
  bool exact = false;  ///< a flag (pass = 1/0): compared without tolerance
  double limit = 0;    ///< the check's limit (0 = none / not a check value)
};
using Metrics = std::map<std::string, Measured>;

/// A baseline entry.
struct BaselineMetric {
  double value = 0;
  double abs_tol = 0;
  double rel_tol = 0;
};

struct Baseline {
  std::map<std::string, BaselineMetric> metrics;
};

/// The default tolerances for a value computed at relative integration tolerance `rtol`
/// (0 = unknown: kDefaultRtol) and checked against `limit` (0 = none), or zero tolerances for an
/// `exact` one (see the file comment).
BaselineMetric default_metric(double value, double rtol, bool exact = false, double limit = 0);

/// A baseline from the metrics of the current runs, with default tolerances.
Baseline make_baseline(const Metrics& metrics);

/// Reads and validates a baseline file.
/// @throws InputError naming the file and, for a JSON syntax error, the line and column; for a
///         schema error, the offending key.
Baseline load_baseline(const std::string& path);

/// Parses baseline JSON text; `where` names it in error messages.
Baseline parse_baseline(const std::string& text, const std::string& where);

/// The baseline as JSON text (sorted keys, round-trip precision, with the tolerance rule).
std::string baseline_json(const Baseline& b);

/// Writes it (temporary name, then rename).
void save_baseline(const Baseline& b, const std::string& path);

enum class Verdict { ok, regression, missing, added };
const char* to_string(Verdict v);

struct Comparison {
  std::string metric;
  std::optional<double> baseline, now;
  double difference = 0;  ///< now − baseline (when both exist)
  double tolerance = 0;   ///< abs_tol + rel_tol·|baseline| (when in the baseline)
  Verdict verdict = Verdict::ok;
};

/// True when |now − base| ≤ abs_tol + rel_tol·|base| (non-finite: equal kind).
bool within_tolerance(double now, const BaselineMetric& base);

/// Compares every metric in the baseline and in the runs; sorted by metric name.
std::vector<Comparison> compare(const Baseline& baseline, const Metrics& now);

/// Whether the comparison fails CI (any regression or missing metric).
bool fails(const std::vector<Comparison>& cmp);

/// The baseline's metrics of the given ids only (a metric belongs to id X when its name starts
/// with "X."): `report --check --only-given` checks the runs it was given and no others.
/// `skipped` receives the other metrics' ids (their names up to the first '.'), each once.
Baseline restrict_to(const Baseline& baseline, const std::vector<std::string>& ids, std::vector<std::string>* skipped);

/// Aligned plain-text table (metric, baseline, now, difference, tolerance, verdict) and a
/// one-line summary of all of `cmp`; with only_not_ok the rows that are ok are left out.
std::string regression_table_text(const std::vector<Comparison>& cmp, bool only_not_ok = false);

/// One-line summary, e.g. "21 metrics: 20 ok, 1 REGRESSION, 0 missing, 0 new".
std::string regression_summary(const std::vector<Comparison>& cmp);

}  // namespace reports
