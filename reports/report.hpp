// reports/report.hpp — the `report` command as a library call: HDF5 results in, a Markdown +
// HTML report with gnuplot figures out, and optionally a numeric regression check against a
// baseline (reports/baseline.hpp). reports/report_main.cpp only parses the command line.
//
//     reports::Options o;
//     o.inputs = {"qsfv-out/sls-stabilize.h5", "qsfv-out/car-thesis-circle.h5"};
//     o.out_dir = "qsfv-out/report";
//     o.check = true;                                // compare with o.baseline
//     int rc = reports::run(o, std::cout, std::cerr); // 0 ok, 1 regression, 2 bad input
//
// Output directory layout:
//     DIR/index.md, DIR/index.html       the report (HTML: figures embedded as data URIs)
//     DIR/<id>/<figure>.{png,svg,gp,dat} per input, id = "<model>-<scenario>" for a run and
//                                        the file stem for domain / gain_opt files
// Every file is written under a temporary name and renamed when complete; index.md and
// index.html are written last (and removed first), so a report directory with an index is a
// complete report.
//
// Exit status: 0 the report was written (and, with check, no metric regressed — failing checks
// inside the runs, such as the car's by-design failures, do not change it: they are what the
// report shows, and the baseline guards them); 1 with check: a regression or a missing metric;
// 2 bad input or usage (unreadable file, unsupported format, malformed baseline, gnuplot error).
// With only_given, the baseline's metrics of ids not among the inputs are skipped (and counted)
// instead of failing as missing.
#pragma once

#include "reports/baseline.hpp"
#include "reports/inputs.hpp"

#include <iosfwd>
#include <string>
#include <vector>

namespace reports {

/// The baseline the command uses unless told otherwise: tests/regression-baseline.json of the
/// source tree this binary was built from (so it works from any directory) — the record of every
/// built-in scenario's metrics that the regression test keeps, beside that test.
std::string default_baseline_path();

inline constexpr const char* kDefaultGnuplot = "gnuplot";

struct Options {
  std::vector<std::string> inputs;    ///< HDF5 files (qsfv-run/1 and /2, qsfv-domain/1, qsfv-gainopt/1, qsfv-campaign/1)
  std::string out_dir = "qsfv-out/report";  ///< the same root as every job's (verify, domain, gain_opt: qsfv-out/)
  std::string baseline = default_baseline_path();
  bool check = false;                 ///< compare the metrics with the baseline
  bool only_given = false;            ///< with check: compare only the baseline's metrics of the given files' ids
  bool update_baseline = false;       ///< rewrite the baseline from the inputs
  bool svg = false;                   ///< also render SVG figures
  std::string gnuplot = kDefaultGnuplot;  ///< executable; the default missing: figures skipped (with a note); another missing: exit 2
  bool progress = false;              ///< progress on stderr while rendering
  bool quiet = false;                 ///< with check: print only the metrics that are not ok (and the summary)
};

/// The metrics of the inputs (see reports/baseline.hpp for the names).
/// @throws InputError when two inputs have the same id (their metrics would collide).
Metrics collect_metrics(const std::vector<Input>& inputs);

/// Runs the command. Messages go to `out` (what was written, the regression table) and `err`
/// (errors, warnings). Returns the exit status (see the file comment).
int run(const Options& options, std::ostream& out, std::ostream& err);

}  // namespace reports
