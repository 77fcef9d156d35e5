// domain — map the QSF's singular domain, prove the known singular sets, search for unknown ones
// (domain/README.md).
//
//   domain --model car|sls [--output centre|load] [--param K=V] [--out DIR] slice|check|trajectory …
// Exit 0: done / all checks hold; 1: a check failed (check: a known condition is not singular or
// an unlisted singularity was found; trajectory: a margin fell below its threshold); 2: bad input;
// 4: the results could not be written.
#include "domain/domain.hpp"
#include "registry/registry.hpp"

#include "core/cli.hpp"
#include "core/files.hpp"

#include <CLI/CLI.hpp>

#include <cstdio>
#include <filesystem>
#include <iostream>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace {

using domain::InputError;

/// The command that turns what was just written into a report (not with --quiet: stdout is JSON).
void next_step(const std::string& out_dir, const std::string& stem, bool quiet) {
  if (!quiet) std::cout << "next: report " << out_dir << "/" << stem << ".h5 --out " << out_dir << "/report   (Markdown/HTML with figures)\n";
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "qsfv domain: where can the QSF be evaluated? Maps sigma_min of the final decoupling matrix D° over slices\n"
      "of the generalized state (x, v1, v1', ...), checks that each known singular condition really is singular\n"
      "(soundness) and searches with NLopt for singularities nobody listed (completeness), and measures how close a\n"
      "verify run comes to the singular set. Exit 0: done / checks hold; 1: a check failed; 2: bad input;\n"
      "4: the results could not be written (disk full, read-only; nothing kept)."};
  app.fallthrough();
  app.require_subcommand(0, 1);
  domain::ModelOptions mo;
  std::vector<std::string> params;
  std::string out_dir = "qsfv-out";
  unsigned long seed = 1;
  int threads = 0;
  bool quiet = false, list = false;
  auto* model_opt =
      app.add_option("--model", mo.model, registry::model_choices() + " (required for slice and check; trajectory takes it from the run file)")
          ->check(CLI::IsMember(registry::model_names()));
  auto* output_opt = app.add_option("--output", mo.output, "the model's output (default: its first; see --list)");
  auto* param_opt = app.add_option("--param", params, "model parameter NAME=VALUE (repeatable), e.g. --param m_C=0");
  app.add_option("--out", out_dir, "output directory")->capture_default_str();
  auto* seed_opt =
      app.add_option("--seed", seed, "random seed (check only); results do not depend on the thread count")->capture_default_str();
  auto* threads_opt = app.add_option("--threads", threads, "OpenMP threads for slice and check (default: OMP_NUM_THREADS or all cores)")
                          ->check(core::cli::count_in(1, 1024));
  app.add_flag("--quiet", quiet, "print the JSON summary on stdout instead of the table and the progress line (files are written either way)");
  app.add_flag("--list", list, "list the model's coordinates, aliases, known conditions and QSFA structure (JSON) and exit");

  auto* slice = app.add_subcommand("slice", "N x N grid of sigma_rel(D°) over two coordinates; HDF5 + heat-map PNG");
  domain::SliceOptions so;
  std::string xr, yr;
  std::vector<std::string> sets;
  bool no_plot = false;
  slice->add_option("--x", so.x, "x coordinate (default: the model's, sls phi, car theta)");
  slice->add_option("--y", so.y, "y coordinate (default: sls alpha, car delta1)");
  slice->add_option("--x-range", xr, "x range LO:HI (default: the model's for its default axes, else value ± 1)");
  slice->add_option("--y-range", yr, "y range LO:HI");
  slice->add_option("--resolution", so.resolution, "N: the grid has N x N points (2 ... 2000)")
      ->check(core::cli::count_in(2, domain::SliceOptions::kMaxResolution))
      ->capture_default_str();
  slice->add_option("--set", sets, "fix a coordinate NAME=VALUE (repeatable; default: the reference state)");
  slice->add_option("--near", so.near, "sigma_rel below this counts as near-singular, in (0, 1]")
      ->check(core::cli::finite_in(0.0, 1.0))
      ->capture_default_str();
  slice->add_flag("--no-plot", no_plot, "no PNG");

  auto* check = app.add_subcommand("check", "soundness of the known conditions and an NLopt search for unlisted singularities");
  domain::CheckOptions co;
  std::vector<std::string> box, csets;
  std::string conditions = "all";
  bool no_sound = false, no_search = false;
  check->add_option("--samples", co.samples, "soundness: random states on each condition")
      ->check(core::cli::count_in(1, 100000))
      ->capture_default_str();
  check->add_option("--starts", co.starts, "completeness: independent starts")
      ->check(core::cli::count_in(1, 10000))
      ->capture_default_str();
  check->add_option("--global-evals", co.global_evals, "GN_ISRES evaluations per start")
      ->check(core::cli::count_in(1, 10000000))
      ->capture_default_str();
  check->add_option("--local-evals", co.local_evals, "LN_COBYLA evaluations per start")
      ->check(core::cli::count_in(1, 10000000))
      ->capture_default_str();
  check->add_option("--population", co.population, "GN_ISRES population")
      ->check(core::cli::count_in(2, 100000))
      ->capture_default_str();
  check->add_option("--eps-scale", co.eps_scale, "multiplies every condition's eps (constraint |indicator| >= eps)")
      ->check(core::cli::finite_in(0.0, 1e3))
      ->capture_default_str();
  check->add_option("--tol", co.tol, "feasible sigma_rel <= tol is an unlisted singularity, in (0, 1]")
      ->check(core::cli::finite_in(0.0, 1.0))
      ->capture_default_str();
  check->add_option("--on-tol", co.on_tol, "soundness: sigma_rel on a rank condition must be <= this, in (0, 1]")
      ->check(core::cli::finite_in(0.0, 1.0))
      ->capture_default_str();
  check->add_option("--box", box, "search range NAME=LO:HI (repeatable; replaces the model's range for NAME)");
  check->add_option("--set", csets, "fix a coordinate NAME=VALUE (not searched)");
  check->add_option("--conditions", conditions,
                    "known list: all (thesis + charts + conditions found by this analysis) | thesis")
      ->check(CLI::IsMember({"all", "thesis"}))
      ->capture_default_str();
  check->add_flag("--no-soundness", no_sound, "skip the soundness part");
  check->add_flag("--no-search", no_search, "skip the completeness search");

  auto* traj = app.add_subcommand("trajectory", "margins of a verify run (qsfv-run/2 or /1) against every indicator");
  std::string run_file;
  traj->add_option("file", run_file, "FILE.h5 written by verify")->required();
  traj->add_flag("--no-plot", no_plot, "no PNG");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  core::install_signal_cleanup();

  try {
#ifdef _OPENMP
    if (threads > 0) omp_set_num_threads(threads);
#endif
    if (!*traj && mo.model.empty())
      throw InputError("--model is required (known: " + registry::known_models() + ")");
    if (!list && !*slice && !*check && !*traj)
      throw InputError("give a subcommand: slice, check or trajectory (domain --help, domain slice --help)");
    // An option the subcommand would ignore is an error, not a silent no-op.
    if (*traj)
      for (const auto* o : {model_opt, output_opt, param_opt, seed_opt, threads_opt})
        if (o->count() > 0)
          throw InputError(o->get_name() + ": trajectory takes the model, output and parameters from the run file (drop " +
                           o->get_name() + ")");
    if (*slice && seed_opt->count() > 0) throw InputError("--seed: only check draws random states; slice is a grid (drop --seed)");
    for (const auto& p : params) mo.params.push_back(domain::parse_assignment(p, "--param"));
    if (list) {
      std::cout << domain::describe_model(mo).dump(2) << "\n";
      return 0;
    }
    const bool progress = !quiet;
    // --out is proven writable before any work; a failed invocation removes what it wrote.
    core::OutputDir out(out_dir);
    if (*traj) {
      const auto r = domain::analyse_trajectory(run_file);
      // The stem comes from the input's name: reduced to a safe file-name component.
      const std::string stem = domain::file_token(std::filesystem::path(run_file).stem().string()) + "-margins";
      out.expect_stem(stem);
      const auto j = domain::write_trajectory(r, out_dir, stem, !no_plot);
      if (quiet)
        std::cout << j.dump(2) << "\n";
      else
        std::cout << domain::trajectory_table(r) << "\nwrote " << out_dir << "/" << stem << ".{h5,json"
                  << (j.contains("png") ? ",png" : "") << "}\n";
      if (j.contains("plot_error")) std::cerr << "domain: warning: " << j["plot_error"].get<std::string>() << "\n";
      out.commit();
      next_step(out_dir, stem, quiet);
      return r.pass ? 0 : 1;
    }
    if (*check) {
      co.seed = seed;
      co.progress = progress;
      co.thesis_only = conditions == "thesis";
      co.soundness = !no_sound;
      co.completeness = !no_search;
      for (const auto& b : box) co.box.push_back(domain::parse_box_entry(b, "--box"));
      for (const auto& s : csets) co.set.push_back(domain::parse_assignment(s, "--set"));
      const auto r = domain::check_model(mo, co);
      const std::string stem = domain::model_stem(mo) + "-check" + (co.thesis_only ? "-thesis" : "");
      out.expect_stem(stem);
      auto j = domain::write_check(r, out_dir, stem);
      if (quiet)
        std::cout << j.dump(2) << "\n";
      else
        std::cout << domain::check_table(r) << "\nwrote " << out_dir << "/" << stem << ".{h5,json}\n";
      out.commit();
      next_step(out_dir, stem, quiet);
      return r.pass ? 0 : 1;
    }
    // slice
    if (!xr.empty()) so.xr = domain::parse_range(xr, "--x-range");
    if (!yr.empty()) so.yr = domain::parse_range(yr, "--y-range");
    for (const auto& s : sets) so.set.push_back(domain::parse_assignment(s, "--set"));
    so.progress = progress;
    const auto r = domain::slice_model(mo, so);
    const std::string stem = domain::model_stem(mo) + "-slice-" + domain::file_token(r.x) + "-" + domain::file_token(r.y);
    out.expect_stem(stem);
    const auto j = domain::write_slice(r, out_dir, stem, !no_plot);
    if (quiet) {
      std::cout << j.dump(2) << "\n";
    } else {
      std::cout << r.header.model << " (output " << r.header.output << ") slice " << r.x << " x " << r.y << ": " << r.nx
                << " x " << r.ny << " points in " << j["wall_s"].get<double>() << " s on " << r.threads << " threads ("
                << j["points_per_s_per_core"].get<double>() << " points/s/core); min sigma_rel "
                << (j.contains("sigma_rel_min") ? j["sigma_rel_min"].get<double>() : 0.0) << "; near-singular "
                << j["near_singular"].get<long>() << " (unexplained " << j["unexplained_near_singular"].get<long>()
                << ")\nwrote " << out_dir << "/" << stem << ".{h5,json" << (j.contains("png") ? ",png" : "") << "}\n";
    }
    if (j.contains("plot_error")) std::cerr << "domain: warning: " << j["plot_error"].get<std::string>() << "\n";
    out.commit();
    next_step(out_dir, stem, quiet);
    return 0;
  } catch (const InputError& e) {
    std::cerr << "domain: error: " << e.what() << "\n";
    return 2;
  } catch (const core::IoError& e) {
    std::cerr << "domain: error: " << e.what() << " (no result file of this invocation was kept)\n";
    return core::kExitIo;
  } catch (const std::exception& e) {
    std::cerr << "domain: internal error: " << e.what() << "\n";
    return 3;
  }
}
