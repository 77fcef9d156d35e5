// report — HDF5 results to a Markdown/HTML report with gnuplot figures, and numeric regression
// against a committed baseline (README "report"; the work is reports/report.hpp).
#include "reports/baseline.hpp"
#include "reports/report.hpp"

#include "core/files.hpp"

#include <CLI/CLI.hpp>
#include <unistd.h>

#include <iostream>

int main(int argc, char** argv) {
  reports::Options o;
  CLI::App app{
      "qsfv report: turn qsfv result files (qsfv-run/1 and qsfv-run/2 from verify, qsfv-domain/1 slice, check and\n"
      "trajectory files from domain, qsfv-gainopt/1, qsfv-campaign/1) into DIR/index.md and a standalone DIR/index.html\n"
      "with gnuplot figures, and compare their metrics with a baseline.\n"
      "Metrics: every check value (<model>-<scenario>.<check>) and verdict (<...>.<check>.pass, exact), and the RMS\n"
      "tracking error per output (<model>-<scenario>.tracking_rms.<i>). A metric holds when\n"
      "|now - baseline| <= abs_tol + rel_tol*|baseline|; --update-baseline sets rel_tol = 1e-6 and\n"
      "abs_tol = max(1000*rtol, 1e-12) (rtol: the run's CVODE tolerance; 1e-7 at 1e-10), and at least\n"
      "1e-2*|limit| for a check value below 1e-2*|limit| (reports/baseline.hpp explains why).\n"
      "The baseline's runs all come from tests/regression.sh VERIFY REPORT OUTDIR (every built-in scenario of every model).\n"
      "Exit 0: report written (and no regression); 1: --check found a regression or a missing metric; 2: bad input;\n"
      "4: the report could not be written (disk full, read-only)."};
  app.add_option("files", o.inputs, "result files FILE.h5 ...")->required()->check(CLI::ExistingFile);
  app.add_option("--out", o.out_dir, "output directory")->capture_default_str();
  app.add_option("--baseline", o.baseline, "baseline file (qsfv-baseline/1)")->capture_default_str();
  auto* check = app.add_flag("--check", o.check,
                             "compare the metrics with the baseline and print a regression table; exit 1 on a regression "
                             "or a metric of the baseline missing from the files");
  app.add_flag("--only-given", o.only_given,
               "with --check: compare only the baseline metrics of the runs given (their ids); the baseline's other runs "
               "are skipped and counted instead of failing as missing")
      ->needs(check);
  app.add_flag("--quiet", o.quiet,
               "no progress on stderr; with --check the table lists only the metrics that are not ok (the summary line "
               "counts all)");
  app.add_flag("--update-baseline", o.update_baseline,
               "rewrite the baseline from the files (default tolerances); review the diff before committing it")
      ->excludes(check);
  app.add_flag("--svg", o.svg, "also render every figure as SVG");
  app.add_option("--gnuplot", o.gnuplot, "gnuplot executable")->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  core::install_signal_cleanup();
  o.progress = !o.quiet;  // core::Progress: a bar on a terminal, else a line every ~5 s
  return reports::run(o, std::cout, std::cerr);
}
