// domain — map the QSF's singular domain, prove the known singular sets, search for unknown ones
// (domain/README.md).
//
//   domain --model MODEL [--output OUTPUT] [--param K=V] [--out DIR] slice|check|trajectory …  (models: --help)
// Exit 0: done / all checks hold; 1: a check failed (check: a known condition is not singular or
// an unlisted singularity was found; trajectory: a margin fell below its threshold); 2: bad input;
// 4: the results could not be written.
#include "domain/domain.hpp"
#include "registry/registry.hpp"

#include "core/process.hpp"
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
  if (!quiet)
    std::cout << "next: " << core::job_command("report") << " " << core::shell_word(out_dir + "/" + stem + ".h5") << " --out "
              << core::shell_word(out_dir + "/report") << "   (Markdown/HTML with figures)\n";
}

/// Every option as given, and the subcommands (parsed by CLI11).
struct DomainArgs {
  domain::ModelOptions mo;
  std::vector<std::string> params;
  std::string out_dir = "qsfv-out";
  unsigned long seed = 1;
  int threads = 0;
  bool quiet = false, list = false, no_plot = false;
  CLI::Option *model_opt = nullptr, *output_opt = nullptr, *param_opt = nullptr, *seed_opt = nullptr, *threads_opt = nullptr;
  CLI::App *slice = nullptr, *check = nullptr, *traj = nullptr;
  domain::SliceOptions so;
  std::string xr, yr;
  std::vector<std::string> sets;
  domain::CheckOptions co;
  std::vector<std::string> box, csets;
  std::string conditions = "all";
  bool no_sound = false, no_search = false;
  std::string run_file;
};

void add_global_options(CLI::App& app, DomainArgs& a) {
  a.model_opt =
      app.add_option("--model", a.mo.model, registry::model_choices() + " (required for slice and check; trajectory takes it from the run file)")
          ->check(CLI::IsMember(registry::model_names()));
  a.output_opt = app.add_option("--output", a.mo.output, "the model's output (default: its first; see --list)");
  a.param_opt = app.add_option("--param", a.params, "model parameter NAME=VALUE (repeatable), e.g. --param m_C=0");
  app.add_option("--out", a.out_dir, "output directory")->capture_default_str();
  a.seed_opt =
      app.add_option("--seed", a.seed, "random seed (check only); results do not depend on the thread count")->capture_default_str();
  a.threads_opt = app.add_option("--threads", a.threads, "OpenMP threads for slice and check (default: OMP_NUM_THREADS or all cores)")
                      ->check(core::cli::count_in(1, 1024));
  app.add_flag("--quiet", a.quiet, "print the JSON summary on stdout instead of the table and the progress line (files are written either way)");
  app.add_flag("--list", a.list, "list the model's coordinates, aliases, known conditions and QSFA structure (JSON) and exit");
}

void add_slice_command(CLI::App& app, DomainArgs& a) {
  a.slice = app.add_subcommand("slice", "N x N grid of sigma_rel(D°) over two coordinates; HDF5 + heat-map PNG");
  a.slice->add_option("--x", a.so.x, "x coordinate (default: the model's, sls phi, car theta)");
  a.slice->add_option("--y", a.so.y, "y coordinate (default: sls alpha, car delta1)");
  a.slice->add_option("--x-range", a.xr, "x range LO:HI (default: the model's for its default axes, else value ± 1)");
  a.slice->add_option("--y-range", a.yr, "y range LO:HI");
  a.slice->add_option("--resolution", a.so.resolution, "N: the grid has N x N points (2 ... 2000)")
      ->check(core::cli::count_in(2, domain::SliceOptions::kMaxResolution))
      ->capture_default_str();
  a.slice->add_option("--set", a.sets, "fix a coordinate NAME=VALUE (repeatable; default: the reference state)");
  a.slice->add_option("--near", a.so.near, "sigma_rel below this counts as near-singular, in (0, 1]")
      ->check(core::cli::finite_in(0.0, 1.0))
      ->capture_default_str();
  a.slice->add_flag("--no-plot", a.no_plot, "no PNG");
}

void add_check_command(CLI::App& app, DomainArgs& a) {
  CLI::App* c = a.check = app.add_subcommand("check", "soundness of the known conditions and an NLopt search for unlisted singularities");
  domain::CheckOptions& co = a.co;
  c->add_option("--samples", co.samples, "soundness: random states on each condition")->check(core::cli::count_in(1, 100000))->capture_default_str();
  c->add_option("--starts", co.starts, "completeness: independent starts")->check(core::cli::count_in(1, 10000))->capture_default_str();
  c->add_option("--global-evals", co.global_evals, "GN_ISRES evaluations per start")
      ->check(core::cli::count_in(1, 10000000))
      ->capture_default_str();
  c->add_option("--local-evals", co.local_evals, "LN_COBYLA evaluations per start")
      ->check(core::cli::count_in(1, 10000000))
      ->capture_default_str();
  c->add_option("--population", co.population, "GN_ISRES population")->check(core::cli::count_in(2, 100000))->capture_default_str();
  c->add_option("--eps-scale", co.eps_scale, "multiplies every condition's eps (constraint |indicator| >= eps)")
      ->check(core::cli::finite_in(0.0, 1e3))
      ->capture_default_str();
  c->add_option("--tol", co.tol, "feasible sigma_rel <= tol is an unlisted singularity, in (0, 1]")
      ->check(core::cli::finite_in(0.0, 1.0))
      ->capture_default_str();
  c->add_option("--on-tol", co.on_tol, "soundness: sigma_rel on a rank condition must be <= this, in (0, 1]")
      ->check(core::cli::finite_in(0.0, 1.0))
      ->capture_default_str();
  c->add_option("--box", a.box, "search range NAME=LO:HI (repeatable; replaces the model's range for NAME)");
  c->add_option("--set", a.csets, "fix a coordinate NAME=VALUE (not searched)");
  c->add_option("--conditions", a.conditions, "known list: all (thesis + charts + conditions found by this analysis) | thesis")
      ->check(CLI::IsMember({"all", "thesis"}))
      ->capture_default_str();
  c->add_flag("--no-soundness", a.no_sound, "skip the soundness part");
  c->add_flag("--no-search", a.no_search, "skip the completeness search");
}

void add_trajectory_command(CLI::App& app, DomainArgs& a) {
  a.traj = app.add_subcommand("trajectory", "margins of a verify run (qsfv-run/2 or /1) against every indicator");
  a.traj->add_option("file", a.run_file, "FILE.h5 written by verify")->required();
  a.traj->add_flag("--no-plot", a.no_plot, "no PNG");
}

/// A subcommand is required, and an option it would ignore is an error, not a silent no-op.
void check_usage(const DomainArgs& a) {
  if (!*a.traj && a.mo.model.empty()) throw InputError("--model is required (known: " + registry::known_models() + ")");
  if (!a.list && !*a.slice && !*a.check && !*a.traj)
    throw InputError("give a subcommand: slice, check or trajectory (domain --help, domain slice --help)");
  if (*a.traj)
    for (const auto* o : {a.model_opt, a.output_opt, a.param_opt, a.seed_opt, a.threads_opt})
      if (o->count() > 0)
        throw InputError(o->get_name() + ": trajectory takes the model, output and parameters from the run file (drop " +
                         o->get_name() + ")");
  if (*a.slice && a.seed_opt->count() > 0) throw InputError("--seed: only check draws random states; slice is a grid (drop --seed)");
}

int trajectory_job(const DomainArgs& a, core::OutputDir& out) {
  const auto r = domain::analyse_trajectory(a.run_file);
  // The stem comes from the input's name: reduced to a safe file-name component.
  const std::string stem = domain::file_token(std::filesystem::path(a.run_file).stem().string()) + "-margins";
  out.expect_stem(stem);
  const auto j = domain::write_trajectory(r, a.out_dir, stem, !a.no_plot);
  if (a.quiet)
    std::cout << j.dump(2) << "\n";
  else
    std::cout << domain::trajectory_table(r) << "\nwrote " << a.out_dir << "/" << stem << ".{h5,json"
              << (j.contains("png") ? ",png" : "") << "}\n";
  if (j.contains("plot_error")) std::cerr << "domain: warning: " << j["plot_error"].get<std::string>() << "\n";
  out.commit();
  next_step(a.out_dir, stem, a.quiet);
  return r.pass ? 0 : 1;
}

int check_job(DomainArgs& a, core::OutputDir& out) {
  domain::CheckOptions& co = a.co;
  co.seed = a.seed;
  co.progress = !a.quiet;
  co.thesis_only = a.conditions == "thesis";
  co.soundness = !a.no_sound;
  co.completeness = !a.no_search;
  for (const auto& b : a.box) co.box.push_back(domain::parse_box_entry(b, "--box"));
  for (const auto& s : a.csets) co.set.push_back(domain::parse_assignment(s, "--set"));
  const auto r = domain::check_model(a.mo, co);
  const std::string stem = domain::model_stem(a.mo) + "-check" + (co.thesis_only ? "-thesis" : "");
  out.expect_stem(stem);
  auto j = domain::write_check(r, a.out_dir, stem);
  if (a.quiet)
    std::cout << j.dump(2) << "\n";
  else
    std::cout << domain::check_table(r) << "\nwrote " << a.out_dir << "/" << stem << ".{h5,json}\n";
  out.commit();
  next_step(a.out_dir, stem, a.quiet);
  return r.pass ? 0 : 1;
}

int slice_job(DomainArgs& a, core::OutputDir& out) {
  domain::SliceOptions& so = a.so;
  if (!a.xr.empty()) so.xr = domain::parse_range(a.xr, "--x-range");
  if (!a.yr.empty()) so.yr = domain::parse_range(a.yr, "--y-range");
  for (const auto& s : a.sets) so.set.push_back(domain::parse_assignment(s, "--set"));
  so.progress = !a.quiet;
  const auto r = domain::slice_model(a.mo, so);
  const std::string stem = domain::model_stem(a.mo) + "-slice-" + domain::file_token(r.x) + "-" + domain::file_token(r.y);
  out.expect_stem(stem);
  const auto j = domain::write_slice(r, a.out_dir, stem, !a.no_plot);
  if (a.quiet) {
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << r.header.model << " (output " << r.header.output << ") slice " << r.x << " x " << r.y << ": " << r.nx
              << " x " << r.ny << " points in " << j["wall_s"].get<double>() << " s on " << r.threads << " threads ("
              << j["points_per_s_per_core"].get<double>() << " points/s/core); min sigma_rel "
              << (j.contains("sigma_rel_min") ? j["sigma_rel_min"].get<double>() : 0.0) << "; near-singular "
              << j["near_singular"].get<long>() << " (unexplained " << j["unexplained_near_singular"].get<long>()
              << ")\nwrote " << a.out_dir << "/" << stem << ".{h5,json" << (j.contains("png") ? ",png" : "") << "}\n";
  }
  if (j.contains("plot_error")) std::cerr << "domain: warning: " << j["plot_error"].get<std::string>() << "\n";
  out.commit();
  next_step(a.out_dir, stem, a.quiet);
  return 0;
}

int dispatch(DomainArgs& a) {
#ifdef _OPENMP
  if (a.threads > 0) omp_set_num_threads(a.threads);
#endif
  check_usage(a);
  for (const auto& p : a.params) a.mo.params.push_back(domain::parse_assignment(p, "--param"));
  if (a.list) {
    std::cout << domain::describe_model(a.mo).dump(2) << "\n";
    return 0;
  }
  // --out is proven writable before any work; a failed invocation removes what it wrote.
  core::OutputDir out(a.out_dir);
  if (*a.traj) return trajectory_job(a, out);
  if (*a.check) return check_job(a, out);
  return slice_job(a, out);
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
  DomainArgs a;
  add_global_options(app, a);
  add_slice_command(app, a);
  add_check_command(app, a);
  add_trajectory_command(app, a);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  core::install_signal_cleanup();
  try {
    return dispatch(a);
  } catch (...) {
    return core::exit_code_of("domain", std::current_exception());
  }
}
