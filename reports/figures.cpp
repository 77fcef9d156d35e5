#include "reports/figures.hpp"

#include "reports/figure_parts.hpp"
#include "reports/util.hpp"

#include "core/errors.hpp"
#include "core/files.hpp"
#include "core/process.hpp"
#include "registry/registry.hpp"
#include "core/progress.hpp"

#include <unsupported/Eigen/MatrixFunctions>

#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <optional>
#include <cmath>
#include <cstdio>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <type_traits>

extern char** environ;

namespace reports {

namespace fs = std::filesystem;

namespace parts {

std::string esc(std::string_view s) {
  std::string out;
  for (const char c : s) {
    if (c == '^' || c == '_' || c == '@' || c == '&' || c == '~' || c == '{' || c == '}') out += '\\';
    out += c;
  }
  return out;
}

std::vector<double> column(const RowMatrix& m, Eigen::Index j) {
  std::vector<double> c(static_cast<std::size_t>(m.rows()));
  for (Eigen::Index k = 0; k < m.rows(); ++k) c[static_cast<std::size_t>(k)] = m(k, j);
  return c;
}

std::size_t add_column(Figure& f, std::string header, std::vector<double> values) {
  f.headers.push_back(std::move(header));
  f.data.push_back(std::move(values));
  return f.data.size() - 1;
}

Figure time_figure(const RunFile& r, std::string name, std::string title, std::string caption) {
  Figure f;
  f.name = std::move(name);
  f.title = std::move(title);
  f.caption = std::move(caption);
  add_column(f, "t", r.t);
  return f;
}



std::string run_label(const RunFile& r) { return r.model + "/" + r.scenario; }

std::string channel_style(std::size_t k, std::size_t samples) {
  static const int dash[] = {1, 2, 4, 5, 3, 6};
  static const int point[] = {0, 6, 4, 8, 2, 12};
  const std::size_t i = k % 6;
  std::string s = "lines lw 1.5 dt " + std::to_string(dash[i]);
  if (i == 0) return s;
  // Markers every ~1/12 of the run, shifted per curve so that coinciding curves show all shapes.
  const std::size_t every = std::max<std::size_t>(1, samples / 12);
  return "linespoints lw 1.5 dt " + std::to_string(dash[i]) + " pt " + std::to_string(point[i]) + " ps 0.9 pi " +
         std::to_string(every);
}

void fit_yrange(const Figure& f, Panel& p, double pad) {
  double lo = HUGE_VAL, hi = -HUGE_VAL;
  auto take = [&](double v) {
    if (std::isfinite(v) && (!p.logy || v > 0)) lo = std::min(lo, v), hi = std::max(hi, v);
  };
  for (const auto& se : p.series)
    if (se.column < f.data.size())
      for (const double v : f.data[se.column]) take(v);
  for (const auto& r : p.refs) take(r.y);
  if (!(hi >= lo)) return;
  p.has_yrange = true;
  if (p.logy) {
    const double decades = std::max(std::log10(hi / lo), 1.0);
    const double k = std::pow(10.0, pad * decades);
    p.ymin = lo / k, p.ymax = hi * k;
    return;
  }
  const double span = hi > lo ? hi - lo : std::max(std::abs(hi), 1.0);
  p.ymin = lo - pad * span, p.ymax = hi + pad * span;
}

std::string numbered(std::string prefix, long long i) {
  prefix += std::to_string(i);
  return prefix;
}

std::string with_unit(const std::string& label, const std::string& unit) {
  return unit.empty() ? label : label + " [" + unit + "]";
}

}  // namespace parts

namespace {

using namespace parts;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// A gnuplot string literal (core::gnuplot_quote).
std::string gp_quote(std::string_view s) { return core::gnuplot_quote(s); }

struct Chan {
  Eigen::Index col;
  std::string title;   ///< enhanced text
  std::string header;  ///< .dat header (plain)
};

/// A panel of the given channels of `src`.
Panel channel_panel(Figure& f, const RowMatrix& src, const std::vector<Chan>& chans, std::string title, std::string ylabel) {
  Panel p;
  p.title = std::move(title);
  p.ylabel = std::move(ylabel);
  for (const auto& c : chans)
    p.series.push_back({add_column(f, c.header, column(src, c.col)), c.title,
                        channel_style(p.series.size(), static_cast<std::size_t>(src.rows()))});
  return p;
}

enum class Plot { tracking, states, inputs };

/// The registered model's layout of this plot, when the file is a run of a registered model
/// with its dimensions (else the generic one-panel plot).
std::optional<registry::PlotLayout> model_layout(const RunFile& r, Plot which) {
  if (!registry::is_model(r.model)) return std::nullopt;
  return registry::visit_model(r.model, [&]<typename M>(std::type_identity<M>) -> std::optional<registry::PlotLayout> {
    using Trait = registry::ModelTrait<M>;
    if (r.x.cols() != M::n || r.u.cols() != M::m || r.y.cols() != M::m) return std::nullopt;
    switch (which) {
      case Plot::tracking: return Trait::tracking_plot(r.output);
      case Plot::states: return Trait::states_plot();
      case Plot::inputs: return Trait::inputs_plot();
    }
    return std::nullopt;
  });
}

const CheckRow* find_check(const RunFile& r, const std::string& name) {
  for (const auto& c : r.checks)
    if (c.name == name) return &c;
  return nullptr;
}

/// For a rotor model (its trait has rotors()): the collective thrust ū when every rotor command
/// Ω̃² is at its maximum 1 (R × a rotor's full thrust), the wrench W·1 of models/rotor_set.hpp —
/// what the `inputs` check's [0, 1] range allows at most.
std::optional<double> max_collective_thrust(const std::string& model) {
  if (!registry::is_model(model)) return std::nullopt;
  return registry::visit_model(model, []<typename M>(std::type_identity<M>) -> std::optional<double> {
    using T = registry::ModelTrait<M>;
    if constexpr (registry::RotorTrait<T>) {
      using Commands = typename std::remove_cvref_t<decltype(T::rotors())>::Commands;
      return T::rotors().delivered(Commands::Ones())(0);
    } else {
      return std::nullopt;
    }
  });
}

/// The finite range [lo, hi] of a series (lo > hi when it has none).
std::pair<double, double> series_range(const Figure& f, const Series& se) {
  double lo = HUGE_VAL, hi = -HUGE_VAL;
  if (se.column < f.data.size())
    for (const double v : f.data[se.column])
      if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
  return {lo, hi};
}

/// A panel whose curves lie on scales apart (north/east within ±3 m, down at −10 m) as one panel
/// per group of curves that share a scale, so that each group's variation is readable. Two
/// groups share a scale when their ranges overlap or the gap between them is at most half the
/// larger range.
std::vector<Panel> split_by_scale(const Figure& f, const Panel& p) {
  struct Group {
    double lo, hi;
    std::vector<std::size_t> series;
  };
  std::vector<Group> g;
  for (std::size_t i = 0; i < p.series.size(); ++i) {
    const auto [lo, hi] = series_range(f, p.series[i]);
    if (hi >= lo) g.push_back({lo, hi, {i}});
  }
  for (bool merged = true; merged;) {
    merged = false;
    for (std::size_t a = 0; a < g.size() && !merged; ++a)
      for (std::size_t b = a + 1; b < g.size() && !merged; ++b) {
        const double gap = std::max(g[a].lo, g[b].lo) - std::min(g[a].hi, g[b].hi);
        if (gap > 0.5 * std::max(g[a].hi - g[a].lo, g[b].hi - g[b].lo)) continue;
        g[a].lo = std::min(g[a].lo, g[b].lo), g[a].hi = std::max(g[a].hi, g[b].hi);
        g[a].series.insert(g[a].series.end(), g[b].series.begin(), g[b].series.end());
        g.erase(g.begin() + static_cast<std::ptrdiff_t>(b));
        merged = true;
      }
  }
  if (g.size() < 2) return {p};
  std::vector<Panel> out;
  for (auto& grp : g) {
    std::sort(grp.series.begin(), grp.series.end());
    Panel q = p;
    q.series.clear();
    std::string names;
    for (const std::size_t i : grp.series) q.series.push_back(p.series[i]), names += (names.empty() ? "" : ", ") + p.series[i].title;
    q.title = p.title + ": " + names;
    out.push_back(std::move(q));
  }
  return out;
}

/// The figure of `src` in the model's layout, or one panel of all its columns named `sym`_i.
Figure layout_figure(const RunFile& r, const RowMatrix& src, Plot which, Figure f, const std::string& sym,
                     const std::string& generic_title, const std::string& generic_ylabel, const std::string& generic_caption) {
  if (const auto L = model_layout(r, which)) {
    const CheckRow* inputs = find_check(r, "inputs");
    const std::optional<double> max_thrust = max_collective_thrust(r.model);
    f.height = L->height;  // grows by a panel's share for each panel split by scale
    bool split = false;
    for (const auto& pp : L->panels) {
      std::vector<Chan> ch;
      for (const auto& c : pp.channels) ch.push_back({c.index, c.label, c.key});
      Panel p = channel_panel(f, src, ch, pp.title, pp.ylabel);
      if (pp.input_limit && inputs != nullptr && inputs->has_limit && inputs->limit > 0) {
        p.refs.push_back({inputs->limit, "± limit = ±" + fmt_g(inputs->limit, 4), "lines dt 2 lw 1.5 lc rgb '#c00000'"});
        p.refs.push_back({-inputs->limit, "", "lines dt 2 lw 1.5 lc rgb '#c00000'"});
      }
      const bool thrust_panel = which == Plot::inputs && max_thrust &&
                                std::any_of(pp.channels.begin(), pp.channels.end(), [](const auto& c) { return c.index == 0; });
      if (thrust_panel)
        p.refs.push_back({*max_thrust, "max thrust " + esc(fmt_g(*max_thrust, 4)) + " N (all rotors at 1)",
                          "lines dt 2 lw 1.5 lc rgb '#c00000'"});
      if (!p.refs.empty()) fit_yrange(f, p);
      const std::vector<Panel> parts = p.refs.empty() ? split_by_scale(f, p) : std::vector<Panel>{p};
      f.panels.insert(f.panels.end(), parts.begin(), parts.end());
      f.height += static_cast<int>(parts.size() - 1) * L->height / static_cast<int>(L->panels.size());
      split = split || parts.size() > 1;
    }
    f.caption = L->caption;
    if (split) f.caption += " Curves on scales far apart (e.g. north/east against down) have panels of their own.";
    if (which == Plot::inputs && max_thrust)
      f.caption += " Dashed: the largest collective thrust the " + core::fmt_g(registry::rotor_count_of(r.model)) +
                   " rotors give (every PX4 command at 1, " +
                   fmt_g(*max_thrust, 4) + " N); above it a rotor saturates.";
    return f;
  }
  std::vector<Chan> ch;
  for (Eigen::Index i = 0; i < src.cols(); ++i)
    ch.push_back({i, sym + "_{" + std::to_string(i + 1) + "}", sym + std::to_string(i + 1)});
  f.panels.push_back(channel_panel(f, src, ch, generic_title, generic_ylabel));
  f.caption = generic_caption;
  f.height = which == Plot::states ? 600 : 500;
  return f;
}

Figure tracking_figure(const RunFile& r) {
  return layout_figure(r, r.y - r.yd, Plot::tracking, time_figure(r, "tracking", "Tracking error y − y_d — " + run_label(r), ""),
                       "e", "tracking error e_i = y_i − y_{d,i}", "tracking error [output units]",
                       "Tracking error y − y_d per output.");
}

Figure states_figure(const RunFile& r) {
  return layout_figure(r, r.x, Plot::states, time_figure(r, "states", "States — " + run_label(r), ""), "x", "states x_i",
                       "state [state units]", "States x_i.");
}

Figure inputs_figure(const RunFile& r) {
  return layout_figure(r, r.u, Plot::inputs, time_figure(r, "inputs", "Inputs — " + run_label(r), ""), "u", "inputs u_i",
                       "input [input units]", "Inputs u_i.");
}

/// The rotor panel's y range: the commands' own range, widened to a saturation limit (0, 1) only
/// when the limit is within the data's span of them, so that the headroom to 1 of commands in
/// 0.76…0.98 is visible instead of squeezed into the top of a fixed [0, 1]. The limits in range
/// are drawn as lines.
void set_rotor_range(const RowMatrix& rotor, Panel& p) {
  double lo = HUGE_VAL, hi = -HUGE_VAL;
  for (Eigen::Index k = 0; k < rotor.rows(); ++k)
    for (Eigen::Index j = 0; j < rotor.cols(); ++j)
      if (std::isfinite(rotor(k, j))) lo = std::min(lo, rotor(k, j)), hi = std::max(hi, rotor(k, j));
  if (!(hi >= lo)) lo = 0, hi = 1;
  const double span = std::max(hi - lo, 0.02);
  double a = lo, b = hi;
  for (const double limit : {0.0, 1.0})
    if (limit >= lo - span && limit <= hi + span) a = std::min(a, limit), b = std::max(b, limit);
  const double pad = 0.06 * (b - a);
  p.has_yrange = true, p.ymin = a - pad, p.ymax = b + pad;
  for (const double limit : {0.0, 1.0})
    if (limit >= p.ymin && limit <= p.ymax)
      p.refs.push_back({limit, p.refs.empty() ? "saturation limit" : "", "lines dt 2 lw 1.5 lc rgb '#c00000'"});
}

Figure rotor_figure(const RunFile& r) {
  Figure f = time_figure(r, "rotor", "Rotor commands — " + run_label(r), "");
  std::vector<Chan> ch;
  for (Eigen::Index i = 0; i < r.rotor.cols(); ++i)
    ch.push_back({i, "rotor " + std::to_string(i + 1), "rotor" + std::to_string(i + 1)});
  Panel p = channel_panel(f, r.rotor, ch, "normalized rotor commands (PX4 Ω̃^2); shaded: admissible range [0, 1]",
                          "command [-]");
  p.band01 = true;
  set_rotor_range(r.rotor, p);
  f.panels.push_back(p);
  const CheckRow* c = find_check(r, "inputs");
  if (c == nullptr) c = find_check(r, "saturation");  // rotor actuators (clip, px4): saturating is their job
  f.caption = "Normalized rotor commands the controller asks for; a command outside [0, 1] saturates" +
              (c != nullptr ? " (" + c->name + " check: " + (c->has_pass && !c->pass ? "FAIL" : "pass") + ")" : "") +
              " (cf. thesis Fig. 7.3 / 7.6).";
  f.height = 500;
  return f;
}

std::vector<double> column_norms(const RowMatrix& m) {
  std::vector<double> out(static_cast<std::size_t>(m.rows()));
  for (Eigen::Index k = 0; k < m.rows(); ++k) out[static_cast<std::size_t>(k)] = m.row(k).norm();
  return out;
}

/// A short human label for an indicator from its description: the text before the first ": "
/// without a trailing parenthesis — "|cos φ| (roll chart …)" → "|cos φ|", "q·R n3: rod …" →
/// "q·R n3", "ū [N]: zero thrust …" → "ū [N]". The name when there is no description.
std::string indicator_label(const MarginSeries& m) {
  std::string s = m.description.substr(0, m.description.find(": "));
  if (const auto open = s.find(" ("); open != std::string::npos && open > 0) s = s.substr(0, open);
  while (!s.empty() && s.back() == ' ') s.pop_back();
  if (s.empty()) s = m.name;
  if (!m.unit.empty() && m.unit != "-" && s.find('[') == std::string::npos) s += " [" + m.unit + "]";
  return s;
}

/// The registry's description of indicator `name` of `model` ("" when unknown): for files
/// written without description_NAME.
std::string registry_description(const std::string& model, const std::string& name) {
  if (!registry::is_model(model)) return {};
  return registry::visit_model(model, [&]<typename M>(std::type_identity<M>) {
    for (const auto& s : registry::ModelTrait<M>::indicators())
      if (s.name == name) return s.description;
    return std::string();
  });
}

/// One panel per indicator: the series, its threshold dashed, both inside the frame.
Panel margin_panel(Figure& f, MarginSeries m, const std::string& model) {
  if (m.description.empty()) m.description = registry_description(model, m.name);
  const std::string label = indicator_label(m);
  Panel p;
  p.title = esc(m.description.empty() ? m.name : m.description);
  p.ylabel = esc(label);
  p.series.push_back({add_column(f, m.name, m.values), esc(label), "lines lw 1.5"});
  bool positive = true;
  double lo = HUGE_VAL, hi = 0;
  for (const double v : m.values) {
    if (!std::isfinite(v)) continue;
    if (v <= 0) positive = false;
    lo = std::min(lo, v), hi = std::max(hi, v);
  }
  if (m.has_threshold) {
    p.refs.push_back({m.threshold, "threshold " + esc(fmt_g(m.threshold, 4)), "lines dt 2 lw 1.5 lc rgb '#c00000'"});
    if (m.threshold <= 0) positive = false;
    else lo = std::min(lo, m.threshold), hi = std::max(hi, m.threshold);
  }
  p.logy = positive && lo > 0 && hi / lo > 100;
  fit_yrange(f, p);
  return p;
}

Figure margins_figure(const RunFile& r) {
  Figure f = time_figure(r, "margins", "Domain margins — " + run_label(r), "");
  for (const auto& m : r.margins) f.panels.push_back(margin_panel(f, m, r.model));
  f.layout_cols = f.panels.size() > 3 ? 2 : 1;
  const int rows = static_cast<int>((f.panels.size() + static_cast<std::size_t>(f.layout_cols) - 1) /
                                    static_cast<std::size_t>(f.layout_cols));
  f.width = f.layout_cols == 2 ? 1200 : 1000;
  f.height = std::max(450, 270 * rows);
  f.key = f.layout_cols == 2 ? "" : "inside top right opaque box";
  f.caption = "Domain indicators along the run, one panel each, with their thresholds (dashed, always inside the "
              "frame); the run leaves the QSF domain when an indicator falls below its threshold.";
  return f;
}

/// ‖e^{A_cl (t_k − t_0)} z̃(t_0)‖ per sample: the designed closed loop from the logged initial
/// error — the response whose poles the `decay` check identifies in z̃ and compares with the
/// design (verify/checks/decay.hpp). A matrix exponential per sample (no recurrence), so that the
/// curve is exact to rounding even where it has decayed by many decades.
std::vector<double> designed_response(const RunFile& r) {
  const Eigen::MatrixXd A = r.Acl;
  const Eigen::VectorXd z0 = r.z.row(0).transpose();
  std::vector<double> out(r.t.size());
  for (std::size_t k = 0; k < r.t.size(); ++k) out[k] = ((A * (r.t[k] - r.t[0])).exp() * z0).norm();
  return out;
}

/// Where ‖z̃‖ stops being the dynamics: CVODE keeps each component's local error below
/// rtol·|value| + atol, and z̃ is made of such values near ‖z̃(0)‖ at the start, so below
/// rtol·‖z̃(0)‖ + atol the curve is integration error (the decay check's fit window ends
/// above it, verify/checks/decay.hpp).
double error_floor(const RunFile& r) {
  const double z0 = r.z.rows() > 0 ? r.z.row(0).norm() : 0.0;
  return r.rtol * z0 + r.atol;
}

Figure decay_figure(const RunFile& r) {
  Figure f = time_figure(r, "decay", "Exponential decay of the error coordinates — " + run_label(r), "");
  const auto N = static_cast<std::size_t>(r.z.rows());
  auto pos = [](double v) { return std::isfinite(v) && v > 0 ? v : kNaN; };
  const bool have_acl = r.Acl.rows() == r.z.cols() && r.Acl.cols() == r.z.cols() && r.z.cols() > 0 && N > 0;
  const bool have_lin = r.z_lin.rows() == r.z.rows() && r.z_lin.cols() == r.z.cols() && r.z.cols() > 0;
  std::vector<double> nz(N), ndes = have_acl ? designed_response(r) : std::vector<double>{}, ndiff(N, kNaN);
  double lin_mismatch = 0;  // how far /z_lin is from the recomputed design (caption)
  for (std::size_t k = 0; k < N; ++k) {
    const auto kk = static_cast<Eigen::Index>(k);
    nz[k] = pos(r.z.row(kk).norm());
    if (have_lin) ndiff[k] = pos((r.z.row(kk) - r.z_lin.row(kk)).norm());
    if (have_lin && have_acl)
      lin_mismatch = std::max(lin_mismatch, std::abs(r.z_lin.row(kk).norm() - ndes[k]) / std::max(ndes[k], 1e-300));
  }
  for (auto& v : ndes) v = pos(v);
  Panel p;
  p.title = "error coordinates z̃ of the linearized closed loop (2-norm)";
  p.ylabel = "‖·‖_2 [-]";
  p.logy = true;
  p.series.push_back({add_column(f, "norm_z", nz), "‖z̃(t)‖ (closed loop)", "lines lw 2"});
  if (have_acl)
    p.series.push_back({add_column(f, "designed", ndes), "designed ‖e^{A_{cl} t} z̃(0)‖ (what the decay check compares with)",
                        "lines lw 1.5 dt 2 lc rgb 'black'"});
  else if (have_lin)
    p.series.push_back({add_column(f, "norm_z_lin", column_norms(r.z_lin)), "‖z_{lin}(t)‖ (/z\\_lin)",
                        "lines lw 1.5 dt 2 lc rgb 'black'"});
  if (have_lin)
    p.series.push_back({add_column(f, "norm_z_minus_z_lin", ndiff), "‖z̃ − z_{lin}‖ (linearization error)",
                        "lines lw 1 lc rgb '#808080'"});
  const double floor = error_floor(r);
  const bool have_floor = floor > 0 && std::isfinite(floor);
  if (have_floor) {
    p.refs.push_back({floor, "integrator error floor rtol·‖z̃(0)‖ + atol = " + esc(fmt_g(floor, 3)),
                      "lines dt 3 lw 1.5 lc rgb '#c00000'"});
    fit_yrange(f, p, 0.03);
    p.ymin = floor / 10;  // clip a decade below the floor: what lies further down is noise
  }
  f.panels.push_back(p);
  f.height = 600;
  // Below the frame: inside, the legend covered the deviation curve and the floor at the bottom.
  f.key = "outside below center vertical Left reverse box";
  std::string cap = "‖z̃‖ on a log axis against the designed response ‖e^{A_cl t} z̃(0)‖";
  cap += have_acl ? " computed from /controller/Acl and the logged z̃(0) (for repeated poles it decays like "
                    "t^{r−1} e^{−λt}, not e^{−λt})"
                  : " (/z_lin; the file has no /controller/Acl)";
  if (have_acl && have_lin) cap += "; /z_lin agrees with it to " + fmt_g(lin_mismatch, 2) + " (relative)";
  cap += "; grey: the deviation from the linear closed loop";
  if (have_floor)
    cap += "; dashed red: the integrator's error floor rtol·‖z̃(0)‖ + atol (rtol " + fmt_g(r.rtol, 3) + ", atol " +
           fmt_g(r.atol, 3) + "), the axis ends a decade below it";
  f.caption = cap + ".";
  return f;
}

}  // namespace

/// Integral action: the controller states ξ_i = ∫ (y_i − y_d,i) dt, the columns of /z named xi_* (the
/// first of each chain). In an exact loop they settle at 0; against an unknown constant force at
/// the value that cancels it.
std::optional<Figure> integral_figure(const RunFile& r) {
  std::vector<Chan> ch;
  for (Eigen::Index c = 0; c < r.z.cols(); ++c) {
    const std::string name = r.name("/z", static_cast<std::size_t>(c), "");
    if (name.rfind("xi_", 0) == 0) ch.push_back({c, esc(name), name});
  }
  if (ch.empty() || r.z.rows() == 0) return std::nullopt;
  Figure f = time_figure(r, "integral", "Integral states ξ = ∫(y − y_d) dt — " + run_label(r), "");
  f.panels.push_back(channel_panel(f, r.z, ch, "integral action ξ_i", "ξ_i [unit of y_i · s]"));
  f.caption = "Integral states ξ_i of the controller (integral action), one per output chain: they settle at 0 in an "
              "exact loop and at the value that cancels a constant unknown force (wind, unmodelled drag) otherwise.";
  f.height = 500;
  return f;
}

std::vector<Figure> run_figures(const RunFile& r) {
  std::vector<Figure> out;
  out.push_back(tracking_figure(r));
  out.push_back(outputs_figure(r));
  if (auto f = path_figure(r)) out.push_back(std::move(*f));
  if (auto f = path3d_figure(r)) out.push_back(std::move(*f));
  out.push_back(states_figure(r));
  out.push_back(inputs_figure(r));
  for (auto& f : replay_figures(r)) out.push_back(std::move(f));
  if (r.rotor.rows() > 0 && r.rotor.cols() > 0) out.push_back(rotor_figure(r));
  if (!r.margins.empty()) out.push_back(margins_figure(r));
  if (r.z.rows() > 0 && r.z.cols() > 0) out.push_back(decay_figure(r));
  if (auto f = integral_figure(r)) out.push_back(std::move(*f));
  return out;
}

Figure domain_figure(const DomainFile& d) {
  Figure f;
  f.name = "heatmap";
  std::string title;
  for (const auto& a : d.attrs)
    if (a.name == "title" || a.name == "description") title = a.text;
  f.title = "Domain map " + d.heatmap + (title.empty() ? "" : " — " + title);
  f.caption = "Heat map of " + d.heatmap + " (" + std::to_string(d.map.rows()) + " × " + std::to_string(d.map.cols()) +
              "); blank cells are undefined (NaN).";
  f.heatmap = true;
  f.z = d.map;
  f.hx = d.axis_x;
  f.hy = d.axis_y;
  f.xlabel = d.xlabel;
  f.ylabel = d.ylabel;
  f.zlabel = d.zlabel;
  for (const auto& c : d.curves) {
    Overlay o{esc(c.name) + " = 0", {}};
    for (Eigen::Index k = 0; k < c.segments.rows(); ++k)
      o.segments.push_back({c.segments(k, 0), c.segments(k, 1), c.segments(k, 2), c.segments(k, 3)});
    f.overlays.push_back(std::move(o));
  }
  if (!f.overlays.empty()) f.caption += " Lines: the singular curves (zero sets of the indicators, /curves).";
  f.width = 1000;
  f.height = 750;
  return f;
}

/// A `domain trajectory` file: every indicator / its threshold along the run, 1 = threshold.
Figure trajectory_figure(const DomainFile& d) {
  Figure f;
  f.name = "margins";
  f.title = "Domain margins along the trajectory — " + d.id;
  add_column(f, "t", d.t);
  // One panel per indicator: several cosines at ~10 × their thresholds coincide on one axis.
  for (const auto& m : d.margins_rel) {
    std::vector<double> v = m.values;
    for (double& x : v) x = std::isfinite(x) && x > 0 ? x : kNaN;
    Panel p;
    p.title = esc(m.name);
    p.ylabel = "margin / threshold [-]";
    p.logy = true;
    p.series.push_back({add_column(f, m.name, v), "", "lines lw 1.5"});
    p.refs.push_back({1.0, "", "lines dt 2 lw 2 lc rgb '#c00000'"});
    fit_yrange(f, p);
    f.panels.push_back(p);
  }
  f.layout_cols = f.panels.size() > 3 ? 2 : 1;
  const int rows = static_cast<int>((f.panels.size() + static_cast<std::size_t>(f.layout_cols) - 1) /
                                    static_cast<std::size_t>(f.layout_cols));
  f.width = f.layout_cols == 2 ? 1200 : 1000;
  f.height = std::max(450, 230 * rows);
  f.key = "off";  // the panel title names the indicator; the caption the threshold line
  f.caption = "The margins of the trajectory (/margins_rel: each indicator divided by its threshold), one panel per "
              "indicator; the dashed red line is the threshold (ratio 1): below it the run is inside the threshold "
              "band of a singular condition.";
  return f;
}

/// A `domain check` file: σ_rel against the distance d to each condition along the measured
/// approaches (log–log: the slope is the vanishing exponent the soundness verdict uses).
std::optional<Figure> approach_figure(const DomainFile& d) {
  Figure f;
  f.name = "approach";
  f.title = "Soundness: σ_rel on the approach to each condition — " + d.id;
  f.xlabel = "distance d to the condition";
  add_column(f, "index", {});
  for (const auto& s : d.soundness) {
    if (s.distance.empty() || s.sigma_rel.rows() == 0) continue;
    Panel p;
    p.title = esc(s.name) + " (" + (s.pass ? "sound" : "NOT sound") + ", exponent " + esc(fmt_g(s.exponent, 3)) + ")";
    p.ylabel = "σ_{rel}";
    p.logy = p.logx = true;
    const std::size_t dc = add_column(f, s.name + "_d", s.distance);
    const Eigen::Index shown = std::min<Eigen::Index>(s.sigma_rel.rows(), 6);
    for (Eigen::Index k = 0; k < shown; ++k) {
      const auto row = s.sigma_rel.row(k);
      std::vector<double> v(row.data(), row.data() + row.size());
      for (double& x : v) x = std::isfinite(x) && x > 0 ? x : kNaN;
      p.series.push_back({add_column(f, s.name + "_sample" + std::to_string(k + 1), v), "",
                          channel_style(static_cast<std::size_t>(k), s.distance.size()), dc});
    }
    f.panels.push_back(p);
  }
  if (f.panels.empty()) return std::nullopt;
  f.layout_cols = f.panels.size() > 3 ? 2 : 1;
  f.width = f.layout_cols == 2 ? 1200 : 1000;
  f.height = std::max(450, 260 * static_cast<int>((f.panels.size() + 1) / static_cast<std::size_t>(f.layout_cols)));
  // No legends: "sample k" above every panel said nothing the caption does not, and crowded the x labels.
  f.key = "off";
  f.caption = "σ_rel along the first samples' approaches to each condition (log–log; one curve, dash and marker per "
              "sample, up to 6): a rank condition is sound when σ_rel "
              "vanishes like d^k with k ≥ the exponent threshold; the soundness table gives the fitted exponents.";
  return f;
}

Figure gainopt_figure(const GainoptFile& g) {
  Figure f;
  f.name = "convergence";
  f.title = "Gain optimization convergence — " + g.id;
  f.xlabel = "evaluation";
  f.points = true;
  const bool have_feas = g.feasible.size() == g.objective.size() && !g.feasible.empty();
  const std::size_t E = g.objective.size();
  std::vector<double> idx(E), best(E), feas(E, kNaN), infeas(E, kNaN);
  double b = HUGE_VAL;
  bool positive = true;
  double lo = HUGE_VAL, hi = 0;
  for (std::size_t i = 0; i < E; ++i) {
    idx[i] = static_cast<double>(i + 1);
    const double v = g.objective[i];
    const bool ok = !have_feas || g.feasible[i] != 0;
    (ok ? feas : infeas)[i] = v;
    if (std::isfinite(v)) {
      if (ok) b = std::min(b, v);
      if (v <= 0) positive = false;
      lo = std::min(lo, v), hi = std::max(hi, v);
    }
    best[i] = std::isfinite(b) ? b : kNaN;
  }
  add_column(f, "evaluation", idx);
  Panel p;
  p.title = have_feas ? "objective per evaluation and best feasible so far" : "objective per evaluation and best so far";
  p.ylabel = esc(g.ylabel);
  p.logy = positive && lo > 0 && hi / lo > 100;
  p.series.push_back({add_column(f, have_feas ? "objective_feasible" : "objective", feas),
                      have_feas ? "feasible evaluation" : "objective", "points pt 7 ps 0.6"});
  if (have_feas)
    p.series.push_back({add_column(f, "objective_infeasible", infeas), "infeasible evaluation",
                        "points pt 2 ps 0.8 lc rgb '#a0a0a0'"});
  p.series.push_back({add_column(f, "best", best), have_feas ? "best feasible so far" : "best so far", "steps lw 2"});
  f.panels.push_back(p);
  f.height = 550;
  f.caption = "Objective of every evaluation (/history/objective, " + std::to_string(E) + " evaluations" +
              (have_feas ? ", feasibility from /history/feasible" : "") + ") and the best " +
              (have_feas ? "feasible " : "") + "value so far" + (p.logy ? " (log axis)." : ".");
  return f;
}

namespace {

/// Row `name` of a campaign's metrics (empty when absent).
std::vector<double> campaign_metric(const CampaignFile& c, const std::string& name) {
  for (std::size_t k = 0; k < c.metrics.size(); ++k)
    if (c.metrics[k] == name) {
      const auto row = c.values.row(static_cast<Eigen::Index>(k));
      return std::vector<double>(row.data(), row.data() + row.size());
    }
  return {};
}

/// The metrics a campaign page plots, with their axis labels.
const std::vector<std::pair<std::string, std::string>>& campaign_plot_metrics() {
  static const std::vector<std::pair<std::string, std::string>> m = {
      {"degradation", "max |y − y_{ideal}| [m]"},
      {"tracking_rms", "RMS tracking error [m]"},
      {"tracking_final", "final |y − y_d| [m]"},
      {"completed", "time reached [s]"}};
  return m;
}

bool all_positive(const std::vector<double>& v) {
  for (double x : v)
    if (std::isfinite(x) && !(x > 0)) return false;
  return true;
}

/// The campaign spec's limit of check `name`, if it sets one.
std::optional<double> campaign_limit(const CampaignFile& c, const std::string& name) {
  for (const auto& [k, v] : c.limits)
    if (k == name) return v;
  return std::nullopt;
}

/// The line a metric's runs are judged against: the spec's limit of that check, or for
/// `completed` the final time (the longest time reached: a run that stops earlier fails).
void add_metric_limit(const Figure& f, const CampaignFile& c, const std::string& name, const std::vector<double>& v,
                      Panel& p) {
  const std::string style = "lines dt 2 lw 1.5 lc rgb '#c00000'";
  if (name == "completed") {
    double t = -HUGE_VAL;
    for (const double x : v)
      if (std::isfinite(x)) t = std::max(t, x);
    if (std::isfinite(t)) p.refs.push_back({t, "final time " + esc(fmt_g(t, 4)) + " s", style});
  } else if (const auto limit = campaign_limit(c, name); limit && (!p.logy || *limit > 0)) {
    p.refs.push_back({*limit, "limit " + esc(fmt_g(*limit, 4)), style});
  }
  if (!p.refs.empty()) fit_yrange(f, p);  // the limit and every marker inside the frame, with room
}

/// Sorted values against the fraction of runs: the inverse of each metric's empirical CDF.
Figure campaign_quantiles(const CampaignFile& c) {
  Figure f;
  f.name = "quantiles";
  f.title = "Campaign " + c.name + " — metrics over the runs";
  f.xlabel = "fraction of runs";
  const std::size_t N = c.pass.size();
  std::vector<double> frac(N);
  for (std::size_t k = 0; k < N; ++k) frac[k] = (static_cast<double>(k) + 0.5) / static_cast<double>(N);
  add_column(f, "fraction", frac);
  for (const auto& [name, label] : campaign_plot_metrics()) {
    std::vector<double> v = campaign_metric(c, name);
    if (v.empty()) continue;
    std::sort(v.begin(), v.end(), [](double a, double b) { return std::isnan(b) ? !std::isnan(a) : a < b; });
    Panel p;
    p.title = esc(name) + " (sorted: the inverse of its CDF)";
    p.ylabel = label;
    p.logy = all_positive(v) && name != "completed";
    p.series.push_back({add_column(f, name, v), esc(name), "linespoints pt 7 ps 0.4"});
    add_metric_limit(f, c, name, v, p);
    f.panels.push_back(p);
  }
  f.layout_cols = f.panels.size() > 2 ? 2 : 1;
  f.height = f.panels.size() > 2 ? 800 : 500;
  f.caption = "Each metric's values over the " + std::to_string(N) +
              " runs, sorted (x: the fraction of runs at or below the value — the empirical CDF turned on its side).";
  return f;
}

/// A drawn variable as an axis label with its unit: "control.rate [Hz]", "plant.m_L (relative:
/// ×(1 + d))", "plant.rotor_drag [kg/s]" (the model's parameter table), "x0.3 (alpha) [rad]".
std::string variable_label(const CampaignFile& c, std::size_t var) {
  const std::string& v = c.variables[var];
  if (var < c.relative.size() && c.relative[var]) return v + " (relative draw d: value × (1 + d))";
  static const std::map<std::string, std::string> fixed = {
      {"control.rate", "Hz"}, {"control.delay", "periods"}, {"rotor_lag", "s"}, {"disturbance.wind_speed", "m/s"},
      {"disturbance.wind_direction", "deg"}, {"disturbance.gust_w20", "m/s"}, {"disturbance.gust_altitude", "m"},
      {"disturbance.drag_drone", "kg/m"}, {"disturbance.drag_load", "kg/m"}};  // (verify/robust/disturbance.cpp's units)
  if (const auto it = fixed.find(v); it != fixed.end()) return v + " [" + it->second + "]";
  std::string unit;
  try {
    registry::visit_model(c.model, [&]<typename M>(std::type_identity<M>) {
      if (v.rfind("plant.", 0) == 0)
        for (const auto& p : M::param_specs)
          if (v.substr(6) == p.name) unit = p.unit;
      if (v.rfind("x0.", 0) == 0) {
        const auto states = registry::ModelTrait<M>::states();
        const std::size_t i = static_cast<std::size_t>(std::strtoul(v.c_str() + 3, nullptr, 10));
        if (i < states.size()) unit = states[i].unit + "] (" + states[i].name;
      }
    });
  } catch (const std::exception&) {
    // a model this build does not know: the bare name
  }
  if (unit.find("] (") != std::string::npos) return v + " [" + unit + ")";
  return unit.empty() ? v : v + " [" + unit + "]";
}

/// One metric against one drawn variable, passing and failing runs apart.
Figure campaign_scatter(const CampaignFile& c, std::size_t var) {
  Figure f;
  f.name = "scatter-" + std::to_string(var + 1);
  f.title = "Campaign " + c.name + " — metrics against " + c.variables[var];
  f.xlabel = variable_label(c, var);  // escaped by the script writer
  const std::size_t N = c.pass.size();
  std::vector<double> x(N);
  for (std::size_t k = 0; k < N; ++k) x[k] = c.draws(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(var));
  add_column(f, c.variables[var], x);
  for (const auto& [name, label] : campaign_plot_metrics()) {
    const std::vector<double> v = campaign_metric(c, name);
    if (v.empty() || (name != "degradation" && name != "completed")) continue;
    std::vector<double> ok(N, kNaN), bad(N, kNaN);
    for (std::size_t k = 0; k < N; ++k) (c.pass[k] != 0 ? ok : bad)[k] = v[k];
    Panel p;
    p.title = esc(name);
    p.ylabel = label;
    p.logy = all_positive(v) && name != "completed";
    p.series.push_back({add_column(f, name + "_pass", ok), "passing run", "points pt 7 ps 0.6 lc rgb '#1a7f37'"});
    p.series.push_back({add_column(f, name + "_fail", bad), "failing run", "points pt 2 ps 0.7 lc rgb '#c00000'"});
    add_metric_limit(f, c, name, v, p);
    f.panels.push_back(p);
  }
  f.offsets = 0.04;  // markers at the extremes stay off the frame
  f.height = 650;
  f.caption = "Each run's departure from the ideal loop and the time it reached, against its drawn " + c.variables[var] +
              " (green: passed, red: failed).";
  return f;
}

/// The distinct values of drawn variable `var`, sorted.
std::vector<double> distinct_draws(const CampaignFile& c, std::size_t var) {
  std::vector<double> v;
  for (Eigen::Index k = 0; k < c.draws.rows(); ++k) v.push_back(c.draws(k, static_cast<Eigen::Index>(var)));
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
  return v;
}

/// A campaign whose varying draws are two variables on a few values each, every combination
/// run once (a `grid` spec): x, y and the run of each cell (row-major ny × nx).
struct CampaignGrid {
  std::size_t vx = 0, vy = 0;
  std::vector<double> xs, ys;
  std::vector<std::size_t> run;
};

std::optional<CampaignGrid> campaign_grid(const CampaignFile& c) {
  std::vector<std::size_t> varying;
  for (std::size_t v = 0; v < c.variables.size(); ++v)
    if (distinct_draws(c, v).size() > 1) varying.push_back(v);
  if (varying.size() != 2) return std::nullopt;
  CampaignGrid g{varying[0], varying[1], distinct_draws(c, varying[0]), distinct_draws(c, varying[1]), {}};
  const std::size_t N = c.pass.size(), none = N;
  if (g.xs.size() > 16 || g.ys.size() > 16 || g.xs.size() * g.ys.size() != N) return std::nullopt;
  g.run.assign(N, none);
  auto at = [](const std::vector<double>& vals, double x) {
    return static_cast<std::size_t>(std::lower_bound(vals.begin(), vals.end(), x) - vals.begin());
  };
  for (std::size_t k = 0; k < N; ++k) {
    const auto kk = static_cast<Eigen::Index>(k);
    std::size_t& cell = g.run[at(g.ys, c.draws(kk, static_cast<Eigen::Index>(g.vy))) * g.xs.size() +
                              at(g.xs, c.draws(kk, static_cast<Eigen::Index>(g.vx)))];
    if (cell != none) return std::nullopt;  // a combination run twice: not a grid
    cell = k;
  }
  return g;
}

/// A heat map of per-run `values` over the grid, coloured about `centre` (the pass/fail line).
Figure grid_heatmap(const CampaignFile& c, const CampaignGrid& g, const std::vector<double>& values, std::string name,
                    const std::string& what, double centre) {
  Figure f;
  f.name = std::move(name);
  f.title = "Campaign " + c.name + " — " + what.substr(0, what.find(" (")) + " over " + c.variables[g.vx] + " × " +
            c.variables[g.vy];
  f.heatmap = f.cell_values = true;
  f.cb_centre = centre;
  f.xlabel = variable_label(c, g.vx);
  f.ylabel = variable_label(c, g.vy);
  f.zlabel = what;
  f.z = RowMatrix(static_cast<Eigen::Index>(g.ys.size()), static_cast<Eigen::Index>(g.xs.size()));
  for (std::size_t i = 0; i < g.ys.size(); ++i)
    for (std::size_t j = 0; j < g.xs.size(); ++j) {
      const double v = values[g.run[i * g.xs.size() + j]];
      f.z(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = std::isfinite(v) && v > 0 ? v : kNaN;
    }
  for (std::size_t j = 0; j < g.xs.size(); ++j) f.hx.push_back(static_cast<double>(j)), f.xticks.push_back(fmt_g(g.xs[j], 4));
  for (std::size_t i = 0; i < g.ys.size(); ++i) f.hy.push_back(static_cast<double>(i)), f.yticks.push_back(fmt_g(g.ys[i], 4));
  f.width = 900, f.height = 650;
  return f;
}

/// The grid's heat maps: each run's severity (worst check value / limit; above 1 it failed) and
/// its departure from the ideal loop against the spec's limit.
std::vector<Figure> grid_figures(const CampaignFile& c, const CampaignGrid& g) {
  std::vector<Figure> figs;
  std::vector<double> sev = c.severity;
  if (sev.empty())  // older files: the verdict alone, 0.5 passed and 2 failed
    for (const double p : c.pass) sev.push_back(p != 0 ? 0.5 : 2.0);
  figs.push_back(grid_heatmap(c, g, sev, "grid-severity", "severity (worst check value / limit; 1 = limit)", 1.0));
  for (const std::size_t k : g.run) figs.back().cell_text.push_back(fmt_g(sev[k], 3) + (c.pass[k] != 0 ? " pass" : " FAIL"));
  figs.back().caption = "Each run of the grid in its cell: its severity (the largest ratio of a check's value to its "
                        "limit) and verdict; above 1 (red) the run failed, at or below 1 it passed.";
  const std::vector<double> deg = campaign_metric(c, "degradation");
  const auto limit = campaign_limit(c, "degradation");
  if (!deg.empty() && limit && *limit > 0) {
    figs.push_back(grid_heatmap(c, g, deg, "grid-degradation", "max |y − y_ideal| [m] (limit " + fmt_g(*limit, 3) + ": yellow)",
                                *limit));
    figs.back().caption = "Each run's departure from the ideal loop (max |y − y_ideal|), coloured about the limit " +
                          fmt_g(*limit, 4) + " (yellow): red cells exceed it.";
  }
  return figs;
}

std::vector<Figure> campaign_figures(const CampaignFile& c) {
  std::vector<Figure> figs;
  if (c.pass.empty() || c.metrics.empty()) return figs;
  figs.push_back(campaign_quantiles(c));
  const std::optional<CampaignGrid> grid = campaign_grid(c);
  if (grid) {  // a grid reads as a map of the combinations, not as two 1-D scatters
    for (auto& f : grid_figures(c, *grid)) figs.push_back(std::move(f));
    return figs;
  }
  for (std::size_t v = 0; v < c.variables.size() && v < 8; ++v)
    if (distinct_draws(c, v).size() > 1) figs.push_back(campaign_scatter(c, v));  // a fixed value has nothing to scatter
  return figs;
}

}  // namespace

std::vector<Figure> figures_for(const Input& in) {
  if (const auto* r = std::get_if<RunFile>(&in)) return run_figures(*r);
  if (const auto* d = std::get_if<DomainFile>(&in)) {
    std::vector<Figure> figs;
    if (!d->heatmap.empty()) figs.push_back(domain_figure(*d));
    if (!d->margins_rel.empty()) figs.push_back(trajectory_figure(*d));
    if (auto a = approach_figure(*d)) figs.push_back(std::move(*a));
    return figs;
  }
  if (const auto* c = std::get_if<CampaignFile>(&in)) return campaign_figures(*c);
  return {gainopt_figure(std::get<GainoptFile>(in))};
}

std::string figure_data_text(const Figure& f) {
  std::string out;
  char buf[64];
  auto put = [&](double v) {
    if (std::isfinite(v)) {
      std::snprintf(buf, sizeof buf, "%.10g", v);
      out += buf;
    } else {
      out += "NaN";
    }
  };
  if (f.heatmap) {
    out += "# x y z (one block per row of the map)\n";
    for (Eigen::Index i = 0; i < f.z.rows(); ++i) {
      for (Eigen::Index j = 0; j < f.z.cols(); ++j) {
        put(f.hx[static_cast<std::size_t>(j)]);
        out += ' ';
        put(f.hy[static_cast<std::size_t>(i)]);
        out += ' ';
        put(f.z(i, j));
        const std::size_t cell = static_cast<std::size_t>(i * f.z.cols() + j);
        if (cell < f.cell_text.size()) out += ' ', out += core::gnuplot_quote(f.cell_text[cell]);  // a `with labels` column
        out += '\n';
      }
      out += '\n';
    }
    // Each singular curve is its own data set (`index k`), one block per straight piece.
    for (const auto& o : f.overlays) {
      out += "\n# " + o.title + "\n";
      for (const auto& sg : o.segments) {
        put(sg[0]), out += ' ', put(sg[1]), out += '\n';
        put(sg[2]), out += ' ', put(sg[3]), out += "\n\n";
      }
      if (o.segments.empty()) out += "NaN NaN\n\n";
    }
    return out;
  }
  out += "#";
  for (const auto& h : f.headers) out += " " + h;
  out += "\n";
  std::size_t N = 0;  // columns may differ in length (e.g. per-condition approaches): NaN-padded
  for (const auto& c : f.data) N = std::max(N, c.size());
  for (std::size_t k = 0; k < N; ++k) {
    for (std::size_t c = 0; c < f.data.size(); ++c) {
      if (c) out += ' ';
      put(k < f.data[c].size() ? f.data[c][k] : kNaN);
    }
    out += '\n';
  }
  return out;
}

namespace {

/// Equally spaced (within 1e-6 of the step), as `with image` needs.
bool uniform(const std::vector<double>& v) {
  if (v.size() < 3) return true;
  const double h = (v.back() - v.front()) / static_cast<double>(v.size() - 1);
  if (!(std::abs(h) > 0)) return false;
  for (std::size_t i = 1; i < v.size(); ++i)
    if (std::abs((v[i] - v[i - 1]) - h) > 1e-6 * std::abs(h)) return false;
  return true;
}

bool drawable(const std::vector<double>& v, bool logy) {
  return std::any_of(v.begin(), v.end(), [&](double x) { return std::isfinite(x) && (!logy || x > 0); });
}

std::string preamble(const Figure& f, const std::string& source_file) {
  std::ostringstream s;
  s << "# " << f.title << "\n"
    << "# generated by qsfv report from " << source_file << "\n"
    << "# re-render in this directory: gnuplot " << f.name << ".gp  (SVG: gnuplot -e \"fmt='svg'\" " << f.name << ".gp)\n"
    << "set encoding utf8\n"
    << "if (!exists(\"fmt\")) fmt = 'png'\n"
    << "if (!exists(\"outfile\")) outfile = '" << f.name << ".'.fmt\n"
    << "if (fmt eq 'svg') {\n"
    << "  set terminal svg size " << f.width << "," << f.height
    << " dynamic enhanced font 'DejaVu Sans,12' background rgb 'white'\n"
    << "} else {\n"
    << "  set terminal pngcairo size " << f.width << "," << f.height << " enhanced font 'DejaVu Sans,10'\n"
    << "}\n"
    << "set output outfile\n"
    << "data = '" << f.name << ".dat'\n";
  return s.str();
}

}  // namespace

namespace {

const char* const kOverlayStyles[] = {"lc rgb '#ff2020' dt 1", "lc rgb 'white' dt 2", "lc rgb '#ff9900' dt 4",
                                      "lc rgb 'black' dt 1", "lc rgb '#ff66ff' dt 5", "lc rgb '#00e0ff' dt 3"};

/// The colour axis: viridis (log when the values span > 3 decades), or diverging about cb_centre.
std::string heatmap_colours(const Figure& f, double zlo, double zhi) {
  std::ostringstream s;
  if (f.cb_centre > 0 && zlo > 0) {
    // Symmetric in decades about the centre, so that the centre is the palette's middle.
    const double c = f.cb_centre, k = std::max({zhi / c, c / zlo, 2.0});
    s << "set palette defined (0 '#1a7f37', 0.45 '#b7e0a5', 0.5 '#fff3b0', 0.55 '#f6b3a0', 1 '#b00020')\n"
      << "set logscale cb\nset cbrange [" << core::fmt_g(c / k, 6) << ":" << core::fmt_g(c * k, 6) << "]\n";
    return s.str();
  }
  s << "set palette defined (0 '#440154', 0.25 '#3b528b', 0.5 '#21908d', 0.75 '#5dc963', 1 '#fde725')\n";
  if (zlo > 0 && zhi / zlo > 1e3) s << "set logscale cb\nset format cb '10^{%L}'\n";
  return s.str();
}

/// A grid's tick labels: the drawn values at the cell indices.
std::string grid_ticks(const Figure& f) {
  std::string s;
  auto tics = [&](const char* axis, const std::vector<std::string>& labels) {
    if (labels.empty()) return;
    s += std::string("set ") + axis + "tics (";
    for (std::size_t i = 0; i < labels.size(); ++i) s += (i ? ", " : "") + gp_quote(labels[i]) + " " + std::to_string(i);
    s += ")\n";
  };
  tics("x", f.xticks);
  tics("y", f.yticks);
  if (f.cell_values) s += "set style textbox opaque fillcolor rgb 'white' noborder\n";
  return s;
}

/// The heat map's plot command: the map (image, pm3d or points) and its singular curves.
std::string heatmap_plot(const Figure& f, double xlo, double xhi, double ylo, double yhi) {
  std::ostringstream s;
  std::string curves;
  for (std::size_t k = 0; k < f.overlays.size(); ++k)
    curves += ", \\\n     data index " + std::to_string(k + 1) + " using 1:2" + (uniform(f.hx) && uniform(f.hy) ? "" : ":(0)") +
              " with lines lw 2 " + kOverlayStyles[k % 6] + " title " + gp_quote(f.overlays[k].title);
  // Above the frame (below it the legend covered the x label), on grey so that a white curve shows.
  if (!f.overlays.empty()) s << "set key outside top center horizontal box opaque fillcolor rgb '#b8b8b8'\n";
  if (uniform(f.hx) && uniform(f.hy)) {
    // cell-centred image: one pixel per sample, NaN cells blank
    const double dx = f.hx.size() > 1 ? (xhi - xlo) / static_cast<double>(f.hx.size() - 1) : 1.0;
    const double dy = f.hy.size() > 1 ? (yhi - ylo) / static_cast<double>(f.hy.size() - 1) : 1.0;
    s << "set xrange [" << core::fmt_g(xlo - dx / 2, 10) << ":" << core::fmt_g(xhi + dx / 2, 10) << "]\n"
      << "set yrange [" << core::fmt_g(ylo - dy / 2, 10) << ":" << core::fmt_g(yhi + dy / 2, 10) << "]\n"
      << "plot data index 0 using 1:2:3 with image notitle" << curves
      << (f.cell_values ? std::string(", \\\n     data index 0 using 1:2:") +
                              (f.cell_text.empty() ? "(sprintf('%.3g', $3))" : "4") + " with labels boxed notitle"
                        : "")
      << "\n";
  } else if (f.z.rows() >= 2 && f.z.cols() >= 2) {
    s << "set view map\n"
      << "set pm3d map corners2color c1\n"
      << "splot data index 0 using 1:2:3 with pm3d notitle" << curves << "\n";
  } else {
    s << "plot data index 0 using 1:2:3 with points pt 5 ps 3 lc palette notitle\n";
  }
  return s.str();
}

std::string heatmap_script(const Figure& f) {
  std::ostringstream s;
  double xlo = HUGE_VAL, xhi = -HUGE_VAL, ylo = HUGE_VAL, yhi = -HUGE_VAL;
  for (const double v : f.hx) xlo = std::min(xlo, v), xhi = std::max(xhi, v);
  for (const double v : f.hy) ylo = std::min(ylo, v), yhi = std::max(yhi, v);
  bool any = false;
  for (Eigen::Index i = 0; i < f.z.rows(); ++i)
    for (Eigen::Index j = 0; j < f.z.cols(); ++j) any = any || std::isfinite(f.z(i, j));
  s << "set title " << gp_quote(esc(f.title)) << "\n"
    << "set xlabel " << gp_quote(esc(f.xlabel)) << "\n"
    << "set ylabel " << gp_quote(esc(f.ylabel)) << "\n"
    << "set cblabel " << gp_quote(esc(f.zlabel)) << "\n"
    << "set tics out\n";
  double zlo = HUGE_VAL, zhi = -HUGE_VAL;
  for (Eigen::Index i = 0; i < f.z.rows(); ++i)
    for (Eigen::Index j = 0; j < f.z.cols(); ++j)
      if (std::isfinite(f.z(i, j))) zlo = std::min(zlo, f.z(i, j)), zhi = std::max(zhi, f.z(i, j));
  s << heatmap_colours(f, zlo, zhi) << grid_ticks(f);
  if (xhi > xlo) s << "set xrange [" << core::fmt_g(xlo, 10) << ":" << core::fmt_g(xhi, 10) << "]\n";
  if (yhi > ylo) s << "set yrange [" << core::fmt_g(ylo, 10) << ":" << core::fmt_g(yhi, 10) << "]\n";
  if (!any)
    s << "set label 1 'no finite values' at graph 0.5, graph 0.5 center\n"
      << "plot 1 with lines lt -2 notitle\n";
  else
    s << heatmap_plot(f, xlo, xhi, ylo, yhi);
  s << "unset output\n";
  return s.str();
}

/// "data using X:Y" (3-D: "X:Y:Z") of a series.
std::string series_using(const Panel& p, const Series& se) {
  std::string u = "data using " + std::to_string(se.xcolumn + 1) + ":";
  if (p.three_d) u += std::to_string(se.ycolumn + 1) + ":";
  return u + std::to_string(se.column + 1);
}

/// Settings of a panel before its plot command, and what undoes them after it.
std::pair<std::string, std::string> panel_settings(const Figure& f, const Panel& p) {
  std::ostringstream on, off;
  on << "set title " << gp_quote(p.title) << "\n"
     << "set ylabel " << gp_quote(p.ylabel) << "\n";
  if (!p.xlabel.empty()) on << "set xlabel " << gp_quote(p.xlabel) << "\n", off << "set xlabel " << gp_quote(esc(f.xlabel)) << "\n";
  if (p.logy) on << "set logscale y\nset format y '10^{%L}'\n", off << "unset logscale y\nset format y '% h'\n";
  if (p.logx) on << "set logscale x\nset format x '10^{%L}'\n", off << "unset logscale x\nset format x '% h'\n";
  if (p.has_yrange) on << "set yrange [" << core::fmt_g(p.ymin, 10) << ":" << core::fmt_g(p.ymax, 10) << "]\n", off << "set autoscale y\n";
  if (p.equal_axes) on << "set size ratio -1\n", off << "set size noratio\n";
  if (p.three_d)
    on << "set zlabel " << gp_quote(p.zlabel) << " rotate parallel\nset view 60, 30, 1.3\nset view equal xyz\nset xyplane 0\n"
       << "set ticslevel 0\n"
       << (p.tic_step > 0 ? "set xtics " + core::fmt_g(p.tic_step, 6) + "\nset ytics " + core::fmt_g(p.tic_step, 6) +
                                "\nset ztics " + core::fmt_g(p.tic_step, 6) + "\n"
                          : ""),
        off << "unset zlabel\nset view 60, 30\nset xtics autofreq\nset ytics autofreq\nset ztics autofreq\n";
  if (p.band01)
    on << "set object 1 rectangle from graph 0, first 0 to graph 1, first 1 behind fillcolor rgb '#e3f1e3' "
          "fillstyle solid 1.0 noborder\n",
        off << "unset object 1\n";
  return {on.str(), off.str()};
}

/// Characters of a legend entry as printed: UTF-8 code points without enhanced-text markup.
std::size_t printed_length(const std::string& s) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    if ((c & 0xC0) == 0x80 || c == '{' || c == '}' || c == '^' || c == '_' || c == '\\') continue;
    ++n;
  }
  return n;
}

/// Where the panels end on the right (screen fraction) so that the legend beside them fits: the
/// longest entry at ~7 px a character (DejaVu Sans 10) plus the sample line; at most 0.76 (the
/// usual), at least 0.5. A fixed 0.76 clipped long entries ("max thrust 20 N …") at the edge.
double legend_margin(const Figure& f) {
  std::size_t longest = 0;
  for (const auto& p : f.panels) {
    for (const auto& se : p.series) longest = std::max(longest, printed_length(se.title));
    for (const auto& r : p.refs) longest = std::max(longest, printed_length(r.title));
  }
  const double room = (7.0 * static_cast<double>(longest) + 60.0) / static_cast<double>(std::max(f.width, 1));
  return std::clamp(1.0 - room, 0.5, 0.76);
}

std::string panel_script(const Figure& f, const Panel& p) {
  std::ostringstream s;
  const auto [on, off] = panel_settings(f, p);
  s << on;
  std::vector<std::string> items;
  for (const auto& se : p.series) {
    if (se.column >= f.data.size() || !drawable(f.data[se.column], p.logy)) continue;
    items.push_back(series_using(p, se) + " with " + se.style + " title " + gp_quote(se.title));
  }
  const bool have_data = !items.empty();
  for (const auto& r : p.refs) {
    if ((p.logy && !(r.y > 0)) || p.three_d) continue;
    items.push_back(core::fmt_g(r.y, 10) + " with " + r.style + (r.title.empty() ? " notitle" : " title " + gp_quote(r.title)));
  }
  if (!have_data) {
    s << "set label 1 'no finite data' at graph 0.5, graph 0.5 center\n";
    if (p.logy) s << "unset logscale y\nset format y '% h'\n";
    items.clear();
    items.push_back("1 with lines lt -2 notitle");
  }
  s << (p.three_d && have_data ? "splot " : "plot ");
  for (std::size_t k = 0; k < items.size(); ++k) s << (k ? ", \\\n     " : "") << items[k];
  s << "\n";
  if (!have_data) s << "unset label 1\n";
  s << off;
  return s.str();
}

}  // namespace

std::string figure_script(const Figure& f, const std::string& source_file) {
  std::ostringstream s;
  s << preamble(f, source_file);
  if (f.heatmap) return s.str() + heatmap_script(f);
  const std::size_t np = f.panels.size();
  const int cols = std::max(1, f.layout_cols);
  const int rows = static_cast<int>((np + static_cast<std::size_t>(cols) - 1) / static_cast<std::size_t>(cols));
  s << "set grid\n"
    << "set autoscale xfix\n"
    << (f.points ? "set offsets 0.5, 0.5, 0, 0\n" : "")
    << (f.offsets > 0 ? "set offsets graph " + core::fmt_g(f.offsets, 3) + ", graph " + core::fmt_g(f.offsets, 3) +
                            ", graph " + core::fmt_g(f.offsets, 3) + ", graph " + core::fmt_g(f.offsets, 3) + "\n"
                      : "")
    << "set xlabel " << gp_quote(esc(f.xlabel)) << "\n";
  if (cols == 1 && !f.key.empty())
    s << "set key " << f.key << "\n"
      << "set lmargin at screen 0.09\n"
      << "set rmargin at screen 0.96\n";
  else if (cols == 1) {
    const double right = legend_margin(f);
    s << "set key at screen " << core::fmt_g(right + 0.015, 4) << ", graph 1 left top Left reverse noautotitle\n"
      << "set lmargin at screen 0.09\n"
      << "set rmargin at screen " << core::fmt_g(right, 4) << "\n";
  }
  else if (!f.key.empty())
    s << "set key " << f.key << "\n";
  else
    s << "set key outside top right horizontal Left reverse font ',9'\n";
  s << "set multiplot layout " << rows << "," << cols << " title " << gp_quote(esc(f.title)) << " font ',13'\n";
  for (std::size_t i = 0; i < np; ++i) s << "# panel " << i + 1 << "\n" << panel_script(f, f.panels[i]);
  s << "unset multiplot\n"
    << "unset output\n";
  return s.str();
}

std::string find_executable(const std::string& requested) { return core::find_executable(requested); }

namespace {

struct Task {
  std::size_t job;
  std::string fmt;  ///< "png" or "svg"
  fs::path dir, script, tmp_out, final_out, log;
};

/// gnuplot runs in the figure's folder (set by the spawn, not by a shell or a gnuplot `cd`).
pid_t spawn_gnuplot(const std::string& gnuplot, const Task& t) {
  const std::string setup = "fmt = '" + t.fmt + "'; outfile = " + gp_quote(t.tmp_out.filename().string());
  try {
    return core::spawn_process({gnuplot, "-e", setup, t.script.filename().string()}, t.dir, t.log);
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("report: ") + e.what());
  }
}

/// Removes every file the figure jobs wrote (data, script, log, outputs) and their folders when
/// empty again.
void discard_figures(const std::vector<Task>& tasks, const std::vector<FigureJob>& jobs) {
  std::error_code ec;
  for (const Task& t : tasks)
    for (const fs::path& p : {t.final_out, t.tmp_out, t.log, t.script}) fs::remove(p, ec);
  for (const FigureJob& j : jobs) {
    const fs::path dir = fs::absolute(j.dir);
    fs::remove(dir / (j.figure.name + ".dat"), ec);
    fs::remove(dir / (j.figure.name + ".gp"), ec);
    if (fs::is_empty(dir, ec)) fs::remove(dir, ec);
  }
}

std::string log_excerpt(const fs::path& log) {
  std::string text;
  try {
    text = read_file(log);
  } catch (const std::exception&) {
    return "(no log)";
  }
  if (text.find_first_not_of(" \n") == std::string::npos) return "(gnuplot printed nothing)";
  if (text.size() > 1500) text = text.substr(0, 1500) + "…";
  return text;
}

}  // namespace

namespace {

/// Writes every job's data and script; returns the figures as the document links them and, in
/// `tasks`, one gnuplot run per figure and format. A failed write leaves none of them.
std::vector<RenderedFigure> write_figure_sources(const std::vector<FigureJob>& jobs, bool svg, std::vector<Task>& tasks) {
  std::vector<RenderedFigure> out;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    const FigureJob& j = jobs[i];
    const fs::path dir = fs::absolute(j.dir);
    fs::create_directories(dir);
    const std::string& n = j.figure.name;
    try {
      write_file_atomic(dir / (n + ".dat"), figure_data_text(j.figure));
      write_file_atomic(dir / (n + ".gp"), figure_script(j.figure, j.source_file));
    } catch (...) {  // e.g. the disk filled up: nothing of this report's figures stays
      discard_figures(tasks, jobs);
      throw;
    }
    const std::string rel = j.rel_dir.empty() ? "" : j.rel_dir + "/";
    RenderedFigure r{.name = n, .title = j.figure.title, .caption = j.figure.caption, .png = rel + n + ".png", .svg = "",
                     .script = rel + n + ".gp", .data = rel + n + ".dat"};
    if (svg) r.svg = rel + n + ".svg";
    out.push_back(r);
    for (const char* fmt : {"png", "svg"}) {
      if (std::string_view(fmt) == "svg" && !svg) continue;
      const fs::path final_out = dir / (n + "." + fmt);
      tasks.push_back({i, fmt, dir, dir / (n + ".gp"), core::unique_temp_path(final_out), final_out, dir / (n + "." + fmt + ".log")});
    }
  }
  return out;
}

/// Runs gnuplot on every task, a few at a time; "" when every figure rendered, else the first
/// failure with gnuplot's output. Rendered figures are renamed into place as they finish.
std::string run_gnuplot_tasks(const std::vector<Task>& tasks, const std::vector<FigureJob>& jobs, const std::string& gnuplot,
                              bool progress) {
  const std::size_t max_parallel = std::min(8u, std::max(4u, std::thread::hardware_concurrency()));
  std::deque<std::pair<pid_t, std::size_t>> running;  // oldest first; we wait for our own children only
  std::size_t next = 0, done = 0;
  std::string failure;
  // A bar on a terminal, else a line every ~5 s (CI logs), after the first ~2 s.
  core::Progress bar(progress, "report: figures", static_cast<double>(tasks.size()));
  auto finish = [&](std::size_t index, int status) {
    const Task& t = tasks[index];
    ++done;
    std::error_code ec;
    const bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0 && fs::exists(t.tmp_out, ec) &&
                    fs::file_size(t.tmp_out, ec) > 0;
    if (!ok) {
      fs::remove(t.tmp_out, ec);
      if (failure.empty())
        failure = "gnuplot failed on " + t.script.string() + " (" + t.fmt + ", " + core::describe_status(status) +
                  "); its output:\n" + log_excerpt(t.log);  // the log goes with the figure folder
      return;
    }
    rename_file(t.tmp_out, t.final_out);
    fs::remove(t.log, ec);
    bar.update(static_cast<double>(done));
  };
  while (next < tasks.size() || !running.empty()) {
    while (next < tasks.size() && running.size() < max_parallel && failure.empty()) {
      pid_t pid = -1;
      try {
        pid = spawn_gnuplot(gnuplot, tasks[next]);
      } catch (...) {
        for (const auto& [p, i] : running) {  // reap what is running, then report
          int st = 0;
          ::waitpid(p, &st, 0);
          std::error_code ec;
          fs::remove(tasks[i].tmp_out, ec);
        }
        discard_figures(tasks, jobs);
        throw;
      }
      running.emplace_back(pid, next);
      ++next;
    }
    if (running.empty()) break;
    int status = 0;
    const auto [pid, index] = running.front();
    if (::waitpid(pid, &status, 0) < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error(std::string("report: waitpid failed: ") + std::strerror(errno));
    }
    running.pop_front();
    finish(index, status);
  }
  bar.finish();
  return failure;
}

}  // namespace

std::vector<RenderedFigure> render_figures(const std::vector<FigureJob>& jobs, const std::string& gnuplot, bool svg,
                                           bool progress) {
  std::vector<Task> tasks;
  std::vector<RenderedFigure> out = write_figure_sources(jobs, svg, tasks);
  if (gnuplot.empty()) return out;
  const std::string failure = run_gnuplot_tasks(tasks, jobs, gnuplot, progress);
  if (failure.empty()) return out;
  discard_figures(tasks, jobs);  // a failed report leaves no half-rendered figure folders
  std::error_code ec;
  const auto space = fs::space(fs::absolute(jobs.front().dir).parent_path(), ec);
  if (!ec && space.available < (std::uintmax_t{1} << 20))  // gnuplot's own writes hit a full disk
    throw core::IoError("report: the disk is full (" + std::to_string(space.available >> 10) + " KiB free) while gnuplot " +
                        "rendered the figures; nothing of the report was kept");
  throw core::InputError(failure);  // the gnuplot given (--gnuplot) cannot render: fix it or use --no-plot
}

}  // namespace reports
