#include "reports/report.hpp"

#include "core/clock.hpp"
#include "core/errors.hpp"
#include "core/json.hpp"
#include "core/h5io.hpp"

#include "reports/document.hpp"
#include "reports/figures.hpp"
#include "reports/util.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <map>
#include <set>

#ifndef QSFV_SOURCE_DIR
#define QSFV_SOURCE_DIR "."
#endif
#ifndef QSFV_VERSION
#define QSFV_VERSION "unknown"
#endif

namespace reports {

namespace fs = std::filesystem;

std::string default_baseline_path() { return std::string(QSFV_SOURCE_DIR) + "/tests/regression-baseline.json"; }

namespace {

std::vector<double> tracking_rms(const RunFile& r) {
  std::vector<double> out;
  const Eigen::Index N = r.y.rows();
  for (Eigen::Index i = 0; i < r.y.cols(); ++i) {
    double s = 0;
    for (Eigen::Index k = 0; k < N; ++k) s += std::pow(r.y(k, i) - r.yd(k, i), 2);
    out.push_back(std::sqrt(s / static_cast<double>(N)));
  }
  return out;
}

void add_metric(Metrics& m, const std::string& name, double value, double rtol, const std::string& source,
                bool exact = false, double limit = 0) {
  m[name] = Measured{value, rtol, source, exact, limit};
}

void add_checks(Metrics& m, const std::string& id, const std::vector<CheckRow>& checks, double rtol,
                const std::string& source) {
  for (const auto& c : checks) {
    add_metric(m, id + "." + c.name, c.value, rtol, source, false, c.has_limit ? c.limit : 0.0);
    if (c.has_pass) add_metric(m, id + "." + c.name + ".pass", c.pass ? 1.0 : 0.0, 0, source, true);
  }
}

std::string iso_now() { return core::iso8601_now(); }

/// "−1.5 (×14), −2 (×2)" — consecutive equal poles grouped.
std::string poles_text(const RunFile& r) {
  std::string out;
  std::size_t i = 0;
  while (i < r.poles_re.size()) {
    const double re = r.poles_re[i], im = i < r.poles_im.size() ? r.poles_im[i] : 0.0;
    std::size_t j = i + 1;
    while (j < r.poles_re.size() && r.poles_re[j] == re && (j < r.poles_im.size() ? r.poles_im[j] : 0.0) == im) ++j;
    std::string p = fmt_g(re, 6);
    if (im != 0) p += (im > 0 ? " + " : " − ") + fmt_g(std::abs(im), 6) + "i";
    if (j - i > 1) p += " (×" + std::to_string(j - i) + ")";
    out += (out.empty() ? "" : ", ") + p;
    i = j;
  }
  return out;
}

std::string pass_text(const CheckRow& c) { return c.has_pass ? (c.pass ? "pass" : "FAIL") : "-"; }

Table checks_table(const std::vector<CheckRow>& checks) {
  Table t;
  t.header = {"check", "value", "limit", "unit", "pass", "detail"};
  t.align = "lrrlcl";
  for (const auto& c : checks) {
    std::vector<Text> row;
    row.push_back({code(c.name)});
    row.push_back(plain(fmt_g(c.value, 6)));
    row.push_back(plain(c.has_limit ? fmt_g(c.limit, 6) : "-"));
    row.push_back(plain(c.unit.empty() ? "-" : c.unit));
    row.push_back(c.has_pass && !c.pass ? Text{bold("FAIL")} : plain(pass_text(c)));
    row.push_back(plain(c.detail));
    t.rows.push_back(std::move(row));
  }
  return t;
}

/// "--only-given: 7 baseline runs not given were skipped (…)".
std::string skipped_text(const std::vector<std::string>& skipped) {
  std::string s = "--only-given: " + std::to_string(skipped.size()) + " baseline run" + (skipped.size() == 1 ? "" : "s") +
                  " not given " + (skipped.size() == 1 ? "was" : "were") + " skipped";
  if (skipped.empty()) return s;
  s += " (";
  for (std::size_t i = 0; i < skipped.size(); ++i) s += (i ? ", " : "") + skipped[i];
  return s + ")";
}

Table soundness_table(const std::vector<SoundnessRow>& rows) {
  Table t;
  t.header = {"condition", "kind", "verdict", "samples", "on singular", "off regular", "exponent", "statement"};
  t.align = "llcrrrrl";
  for (const auto& s : rows)
    t.rows.push_back({{code(s.name)}, plain(s.kind), s.pass ? plain("sound") : Text{bold("NOT sound")},
                      plain(std::to_string(s.samples)), plain(std::to_string(s.on_singular)),
                      plain(std::to_string(s.off_regular)), plain(fmt_g(s.exponent, 4)),
                      plain(s.statement.empty() ? s.detail : s.statement)});
  return t;
}

std::string verdict_of(const std::vector<CheckRow>& checks) {
  std::vector<std::string> failed;
  for (const auto& c : checks)
    if (c.has_pass && !c.pass) failed.push_back(c.name);
  if (checks.empty()) return "no checks";
  if (failed.empty()) return "PASS (" + std::to_string(checks.size()) + " checks)";
  std::string s = "FAIL: ";
  for (std::size_t i = 0; i < failed.size(); ++i) s += (i ? ", " : "") + failed[i];
  return s;
}

Table attrs_table(const std::vector<AttrText>& attrs) {
  Table t;
  t.header = {"attribute", "value"};
  t.align = "ll";
  for (const auto& a : attrs) t.rows.push_back({{code(a.name)}, plain(a.text)});
  return t;
}

void add_figures(Document& doc, const std::vector<RenderedFigure>& figs, bool rendered) {
  for (const auto& f : figs) doc.figure(f, rendered);
}

void run_section(Document& doc, const RunFile& r, const std::vector<RenderedFigure>& figs, bool rendered) {
  doc.heading(2, "Run " + r.model + "/" + r.scenario + " — " + verdict_of(r.checks));
  std::vector<Text> info;
  info.push_back({Span{"file: ", false, false, {}}, code(r.path)});
  {
    Text t{Span{"model ", false, false, {}}, code(r.model), Span{", scenario ", false, false, {}}, code(r.scenario)};
    if (!r.output.empty()) t.push_back(Span{", output ", false, false, {}}), t.push_back(code(r.output));
    if (!r.created.empty()) t.push_back(Span{"; created " + r.created, false, false, {}});
    if (!r.qsfv_version.empty()) t.push_back(Span{" by qsfv " + r.qsfv_version, false, false, {}});
    info.push_back(t);
  }
  {
    std::string s = "samples: " + std::to_string(r.t.size()) + ", t = " + fmt_g(r.t.front(), 6) + " … " +
                    fmt_g(r.t.back(), 6) + " s";
    if (r.has_completed) s += r.completed ? "; completed" : "; stopped early";
    if (!r.stop_reason.empty()) s += ": " + r.stop_reason;
    info.push_back(plain(s));
  }
  if (!r.orders.empty() || !r.poles_re.empty()) {
    std::string s = "controller: chain orders";
    for (std::size_t i = 0; i < r.orders.size(); ++i) s += (i ? ", " : " ") + std::to_string(r.orders[i]);
    if (!r.poles_re.empty()) s += "; poles " + poles_text(r);
    if (!r.integral_poles.empty()) {
      s += "; integral action ξ = ∫(y − y_d) dt on every chain, integral poles";
      for (std::size_t i = 0; i < r.integral_poles.size(); ++i) s += (i ? ", " : " ") + fmt_g(r.integral_poles[i], 6);
    }
    if (r.has_designed_rate) s += "; designed decay rate λ = " + fmt_g(r.designed_rate, 6) + " 1/s";
    info.push_back(plain(s));
    long covered = 0;
    for (int o : r.orders) covered += o;
    if (!r.orders.empty() && r.x.cols() > covered)
      info.push_back(plain("WARNING: output " + r.output + " is NOT a full linearization: zero dynamics of dimension " +
                           std::to_string(r.x.cols() - covered) + " of the " + std::to_string(r.x.cols()) +
                           " states — the checks judge the linearized coordinates z̃ only; the internal dynamics "
                           "are neither linearized nor checked."));
  }
  if (!r.solver_method.empty()) {
    std::string s = "solver: " + r.solver_method + ", rtol " + fmt_g(r.rtol, 3) + ", atol " + fmt_g(r.atol, 3);
    if (r.steps >= 0) s += ", " + std::to_string(r.steps) + " steps";
    if (r.rhs_evals >= 0) s += ", " + std::to_string(r.rhs_evals) + " RHS evaluations";
    if (r.wall_s >= 0) s += ", " + fmt_g(r.wall_s, 3) + " s wall";
    s += " (machine-dependent, not compared with the baseline)";
    info.push_back(plain(s));
  }
  if (!r.params.empty()) {
    std::string s = "parameters: ";
    for (std::size_t i = 0; i < r.params.size(); ++i)
      s += (i ? ", " : "") + r.params[i].first + " = " + fmt_g(r.params[i].second, 8);
    info.push_back(plain(s));
  }
  doc.list(info);

  doc.heading(3, "Checks");
  if (r.checks.empty())
    doc.paragraph(plain("The file has no /checks."));
  else
    doc.add_table(checks_table(r.checks));

  doc.heading(3, "Tracking");
  {
    Table t;
    t.header = {"output", "RMS |y − y_d|", "max |y − y_d|", "final |y − y_d|"};
    t.align = "lrrr";
    const std::vector<double> rms = tracking_rms(r);
    for (Eigen::Index i = 0; i < r.y.cols(); ++i) {
      double mx = 0;
      for (Eigen::Index k = 0; k < r.y.rows(); ++k) mx = std::max(mx, std::abs(r.y(k, i) - r.yd(k, i)));
      const double fin = std::abs(r.y(r.y.rows() - 1, i) - r.yd(r.y.rows() - 1, i));
      t.rows.push_back({plain("y" + std::to_string(i + 1)), plain(fmt_g(rms[static_cast<std::size_t>(i)], 6)),
                        plain(fmt_g(mx, 6)), plain(fmt_g(fin, 6))});
    }
    doc.add_table(t);
  }
  doc.heading(3, "Figures");
  add_figures(doc, figs, rendered);
}

/// Why a domain file has no heat map, in the user's terms: what the file holds and which command draws a map.
Text no_map_reason(const DomainFile& d) {
  const std::string what = d.mode == "check"        ? "a domain check (soundness per condition, search for unlisted singularities)"
                           : d.mode == "trajectory" ? "a domain trajectory (the margins along one run, drawn below)"
                                                    : "a domain file without a map";
  const std::string model = d.model.empty() ? "MODEL" : d.model;
  return {Span{what + "; a map of σ_rel over two coordinates is drawn from the file of ", false, false, {}},
          code("domain --model " + model + " slice")};
}

void domain_section(Document& doc, const DomainFile& d, const std::vector<RenderedFigure>& figs, bool rendered) {
  const std::string what = d.mode == "check" ? "Domain check " : d.mode == "trajectory" ? "Domain trajectory " : "Domain map ";
  doc.heading(2, what + d.id + (d.checks.empty() ? "" : " — " + verdict_of(d.checks)));
  if (d.heatmap.empty())
    doc.list({{Span{"file: ", false, false, {}}, code(d.path)},
              no_map_reason(d)});
  else
    doc.list({{Span{"file: ", false, false, {}}, code(d.path)},
              {Span{"heat map: ", false, false, {}}, code(d.heatmap),
               Span{" (" + std::to_string(d.map.rows()) + " × " + std::to_string(d.map.cols()) + "; x: " + d.xlabel +
                        ", y: " + d.ylabel + ")",
                    false, false, {}}}});
  if (!d.attrs.empty()) doc.add_table(attrs_table(d.attrs));
  if (!d.soundness.empty()) {
    doc.heading(3, "Soundness per condition");
    doc.add_table(soundness_table(d.soundness));
  }
  if (!d.checks.empty()) {
    doc.heading(3, "Checks");
    doc.add_table(checks_table(d.checks));
  }
  if (!figs.empty()) {
    doc.heading(3, "Figures");
    add_figures(doc, figs, rendered);
  }
}

void gainopt_section(Document& doc, const GainoptFile& g, const std::vector<RenderedFigure>& figs, bool rendered) {
  doc.heading(2, "Gain optimization " + g.id + (g.checks.empty() ? "" : " — " + verdict_of(g.checks)));
  const bool have_feas = !g.feasible.empty();
  double best = HUGE_VAL;
  std::size_t at = 0, nfeas = 0;
  for (std::size_t i = 0; i < g.objective.size(); ++i) {
    const bool ok = !have_feas || g.feasible[i] != 0;
    nfeas += ok ? 1 : 0;
    if (ok && std::isfinite(g.objective[i]) && g.objective[i] < best) best = g.objective[i], at = i + 1;
  }
  const std::string what = have_feas ? "best feasible objective " : "best objective ";
  std::vector<Text> info{
      {Span{"file: ", false, false, {}}, code(g.path)},
      plain(std::to_string(g.objective.size()) + " evaluations" +
            (have_feas ? " (" + std::to_string(nfeas) + " feasible)" : std::string()) +
            (std::isfinite(best) ? "; " + what + fmt_g(best, 8) + " at evaluation " + std::to_string(at)
                                 : "; no finite " + std::string(have_feas ? "feasible " : "") + "objective"))};
  doc.list(info);
  if (!g.attrs.empty()) doc.add_table(attrs_table(g.attrs));
  if (!g.checks.empty()) {
    doc.heading(3, "Checks");
    doc.add_table(checks_table(g.checks));
  }
  doc.heading(3, "Figures");
  add_figures(doc, figs, rendered);
}

/// Mean, median, 95th percentile and worst value of the campaign's main metrics, from its statistics.
Table campaign_metrics_table(const nlohmann::json& st) {
  Table t;
  t.header = {"metric", "mean", "p05", "p50", "p95", "max", "run of max", "missing"};
  t.align = "lrrrrrrr";
  if (!st.contains("metrics")) return t;
  for (const char* name :
       {"degradation", "tracking_rms", "tracking_final", "completed", "inputs", "saturation", "min_margin.cos_phi"}) {
    if (!st["metrics"].contains(name)) continue;
    const auto& m = st["metrics"][name];
    auto num = [&](const char* k) { return m.contains(k) && m[k].is_number() ? fmt_g(m[k].get<double>(), 4) : std::string("-"); };
    t.rows.push_back({{code(name)}, plain(num("mean")), plain(num("p05")), plain(num("p50")), plain(num("p95")),
                      plain(num("max")), plain(num("argmax")), plain(num("missing"))});
  }
  return t;
}

void campaign_section(Document& doc, const CampaignFile& c, const std::vector<RenderedFigure>& figs, bool rendered) {
  doc.heading(2, "Campaign " + c.name + " — " + c.model + "/" + c.scenario);
  nlohmann::json st = nlohmann::json::object();
  try {
    st = core::parse_json(c.statistics_json, c.path + ": statistics_json");
  } catch (const std::exception&) {
  }
  std::vector<Text> info{{Span{"file: ", false, false, {}}, code(c.path)}};
  if (st.contains("failing_fraction"))
    info.push_back(plain(std::to_string(c.pass.size()) + " runs, " + fmt_g(100 * st["failing_fraction"].get<double>(), 4) +
                         " % failing (" + std::to_string(st.value("failing_count", 0L)) + "), " +
                         std::to_string(st.value("not_completed", 0L)) + " stopped before the final time"));
  if (st.contains("worst_run")) {
    const auto& w = st["worst_run"];
    std::string draws;
    if (w.contains("draws"))  // types checked when the file was read (reports/inputs.cpp check_statistics)
      for (auto it = w["draws"].begin(); it != w["draws"].end(); ++it)
        draws += (draws.empty() ? "" : ", ") + it.key() + " = " + fmt_g(it.value().get<double>(), 4);
    info.push_back(plain("worst run " + std::to_string(w.value("index", -1L)) + " (" + draws + ")" +
                         (w.value("stop_reason", std::string()).empty() ? "" : ": " + w["stop_reason"].get<std::string>()) +
                         " — its figures: the report of " + c.name + "-run" + std::to_string(w.value("index", -1L)) +
                         ".h5 (written beside the campaign file)"));
  }
  doc.list(info);
  doc.heading(3, "Metrics over the runs");
  doc.add_table(campaign_metrics_table(st));
  doc.heading(3, "Checks: fraction of runs failing each");
  doc.add_table(checks_table(c.checks));
  if (!c.attrs.empty()) doc.add_table(attrs_table(c.attrs));
  if (!figs.empty()) {
    doc.heading(3, "Figures");
    add_figures(doc, figs, rendered);
  }
}

Table regression_table(const std::vector<Comparison>& cmp) {
  Table t;
  t.header = {"metric", "baseline", "now", "difference", "tolerance", "verdict"};
  t.align = "lrrrrl";
  for (const auto& c : cmp) {
    const bool bad = c.verdict == Verdict::regression || c.verdict == Verdict::missing;
    t.rows.push_back({{code(c.metric)},
                      plain(c.baseline ? fmt_g(*c.baseline, 10) : "-"),
                      plain(c.now ? fmt_g(*c.now, 10) : "-"),
                      plain(c.baseline && c.now ? fmt_g(c.difference, 3) : "-"),
                      plain(c.baseline ? fmt_g(c.tolerance, 3) : "-"),
                      bad ? Text{bold(to_string(c.verdict))} : plain(to_string(c.verdict))});
  }
  return t;
}

}  // namespace

Metrics collect_metrics(const std::vector<Input>& inputs) {
  Metrics m;
  std::map<std::string, std::string> seen;  // id -> file
  for (const auto& in : inputs) {
    const std::string id = input_id(in);
    if (auto it = seen.find(id); it != seen.end())
      throw InputError(input_path(in) + ": has the same id '" + id + "' as " + it->second +
                       " — their metrics would collide; compare or baseline one of them at a time");
    seen[id] = input_path(in);
    if (const auto* r = std::get_if<RunFile>(&in)) {
      add_checks(m, id, r->checks, r->rtol, r->path);
      const std::vector<double> rms = tracking_rms(*r);
      for (std::size_t i = 0; i < rms.size(); ++i)
        add_metric(m, id + ".tracking_rms." + std::to_string(i + 1), rms[i], r->rtol, r->path);
    } else if (const auto* d = std::get_if<DomainFile>(&in)) {
      add_checks(m, id, d->checks, 0, d->path);
    } else if (const auto* c = std::get_if<CampaignFile>(&in)) {
      add_checks(m, id, c->checks, 0, c->path);
    } else {
      const auto& g = std::get<GainoptFile>(in);
      add_checks(m, id, g.checks, 0, g.path);
    }
  }
  return m;
}

namespace {

/// --check: the baseline (restricted to the inputs with --only-given) against the metrics.
struct Regression {
  std::vector<Comparison> cmp;
  std::vector<std::string> skipped;  ///< --only-given: baseline ids not among the inputs
};
Regression regression_of(const Options& o, const std::vector<Input>& inputs, const Metrics& metrics) {
  Regression r;
  std::error_code ec;
  if (!fs::exists(o.baseline, ec))
    throw InputError(o.baseline + ": baseline not found (create it with --update-baseline, or pass --baseline FILE)");
  Baseline baseline = load_baseline(o.baseline);
  if (o.only_given) {
    std::vector<std::string> ids;
    for (const auto& in : inputs) ids.push_back(input_id(in));
    baseline = restrict_to(baseline, ids, &r.skipped);
  }
  r.cmp = compare(baseline, metrics);
  return r;
}

/// Removes the files of rendered figures and their folders when empty again.
void discard_rendered(const std::vector<RenderedFigure>& figs, const fs::path& dir) {
  std::error_code ec;
  std::set<fs::path> folders;
  for (const auto& f : figs)
    for (const std::string& rel : {f.script, f.data, f.png, f.svg})
      if (!rel.empty()) {
        fs::remove(dir / rel, ec);
        folders.insert((dir / rel).parent_path());
      }
  for (const auto& d : folders)
    if (d != dir && fs::is_empty(d, ec)) fs::remove(d, ec);
}

/// Every input's figures, each input in a folder of its own (distinct safe names); `ranges`
/// gets each input's [begin, end) in the result.
std::vector<RenderedFigure> render_all(const std::vector<Input>& inputs, const fs::path& dir, const std::string& gnuplot,
                                       const Options& o, std::vector<std::pair<std::size_t, std::size_t>>& ranges) {
  std::vector<FigureJob> jobs;
  std::set<std::string> dirs;
  for (const auto& in : inputs) {
    std::string name = safe_name(input_id(in));
    for (int k = 2; dirs.count(name); ++k) name = safe_name(input_id(in)) + "-" + std::to_string(k);
    dirs.insert(name);
    const std::size_t begin = jobs.size();
    for (auto& f : figures_for(in)) jobs.push_back({std::move(f), dir / name, name, input_path(in)});
    ranges.emplace_back(begin, jobs.size());
  }
  return render_figures(jobs, gnuplot, o.svg, o.progress);
}

/// The report: the inputs table, the regression, then one section per input with its figures.
Document report_document(const Options& o, const std::vector<Input>& inputs, const std::vector<RenderedFigure>& figs,
                         const std::vector<std::pair<std::size_t, std::size_t>>& ranges, bool rendered,
                         const Regression& reg) {
  Document doc;
  doc.title = "qsfv report";
  doc.paragraph(plain("Generated " + iso_now() + " by qsfv report " + QSFV_VERSION + " from " +
                      std::to_string(inputs.size()) + " file(s)."));
  Table t;
  t.header = {"input", "kind", "file", "result"};
  t.align = "llll";
  for (const auto& in : inputs)
    t.rows.push_back({plain(input_id(in)), plain(input_kind(in)), {code(input_path(in))},
                      plain(std::visit([](const auto& f) { return verdict_of(f.checks); }, in))});
  doc.add_table(t);
  if (!rendered)
    doc.paragraph(plain("Figures were not rendered: gnuplot was not found. The data and gnuplot scripts are written; "
                        "install gnuplot-nox and run the report again."));
  if (o.check) {
    doc.heading(2, "Regression against the baseline");
    doc.paragraph({Span{"baseline: ", false, false, {}}, code(o.baseline), Span{". " + regression_summary(reg.cmp) +
                       ". A metric holds when |now − baseline| ≤ abs_tol + rel_tol·|baseline|.", false, false, {}}});
    if (o.only_given) doc.paragraph(plain(skipped_text(reg.skipped)));
    doc.add_table(regression_table(reg.cmp));
  }
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    const std::vector<RenderedFigure> mine(figs.begin() + static_cast<std::ptrdiff_t>(ranges[i].first),
                                           figs.begin() + static_cast<std::ptrdiff_t>(ranges[i].second));
    if (const auto* r = std::get_if<RunFile>(&inputs[i]))
      run_section(doc, *r, mine, rendered);
    else if (const auto* d = std::get_if<DomainFile>(&inputs[i]))
      domain_section(doc, *d, mine, rendered);
    else if (const auto* c = std::get_if<CampaignFile>(&inputs[i]))
      campaign_section(doc, *c, mine, rendered);
    else
      gainopt_section(doc, std::get<GainoptFile>(inputs[i]), mine, rendered);
  }
  return doc;
}

/// The steps of run(); exceptions go to run()'s exit codes.
int run_report(const Options& o, std::ostream& out, std::ostream& err) {
  if (o.inputs.empty()) throw InputError("report: no input files (give one or more FILE.h5)");
  if (o.check && o.update_baseline)
    throw InputError("report: --check and --update-baseline exclude each other (update, review the diff, then check)");
  // 1. Read everything first: a bad input leaves nothing behind.
  std::vector<Input> inputs;
  for (const auto& p : o.inputs) inputs.push_back(load_input(p));
  Metrics metrics;
  if (o.check || o.update_baseline) metrics = collect_metrics(inputs);
  const Regression reg = o.check ? regression_of(o, inputs, metrics) : Regression{};
  // 2. Figures.
  const fs::path dir = o.out_dir.empty() ? fs::path(".") : fs::path(o.out_dir);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw InputError(o.out_dir + ": cannot create the output directory: " + ec.message());
  const std::string gnuplot = find_executable(o.gnuplot);
  // A path that is there but not a program is an error, not "gnuplot is not installed".
  if (gnuplot.empty() && o.gnuplot.find('/') != std::string::npos && fs::exists(o.gnuplot, ec))
    throw InputError("--gnuplot '" + o.gnuplot.substr(0, 200) + "': not an executable program" +
                     (fs::is_directory(o.gnuplot, ec) ? " (a directory)" : ""));
  fs::remove(dir / "index.md", ec);
  fs::remove(dir / "index.html", ec);
  const bool rendered = !gnuplot.empty();
  if (!rendered)
    err << "report: warning: gnuplot '" << o.gnuplot
        << "' not found — the report has no figures (install gnuplot-nox or pass --gnuplot PATH)\n";
  std::vector<std::pair<std::size_t, std::size_t>> ranges;
  const std::vector<RenderedFigure> figs = render_all(inputs, dir, gnuplot, o, ranges);
  // 3. The document.
  try {
    const Document doc = report_document(o, inputs, figs, ranges, rendered, reg);
    write_file_atomic(dir / "index.html", doc.html(dir));
    write_file_atomic(dir / "index.md", doc.markdown());
  } catch (...) {  // no figure folder without its report
    discard_rendered(figs, dir);
    fs::remove(dir / "index.html", ec);
    throw;
  }
  out << "report: wrote " << (dir / "index.md").string() << " and " << (dir / "index.html").string() << " ("
      << inputs.size() << " input(s), " << figs.size() << " figure(s)" << (rendered ? "" : ", not rendered") << ")\n";
  // 4. Baseline.
  if (o.update_baseline) {
    save_baseline(make_baseline(metrics), o.baseline);
    out << "report: wrote baseline " << o.baseline << " (" << metrics.size() << " metrics)\n";
  }
  if (!o.check) return 0;
  out << "\nregression against " << o.baseline << ":\n" << regression_table_text(reg.cmp, o.quiet);
  if (o.only_given) out << skipped_text(reg.skipped) << "\n";
  return fails(reg.cmp) ? 1 : 0;
}

}  // namespace

int run(const Options& o, std::ostream& out, std::ostream& err) {
  try {
    return run_report(o, out, err);
  } catch (const core::h5::Error& e) {  // a file report cannot read as HDF5: bad input
    return core::exit_code_of("report", std::make_exception_ptr(InputError(e.what())), true, &err);
  } catch (...) {
    return core::exit_code_of("report", std::current_exception(), true, &err);
  }
}

}  // namespace reports
