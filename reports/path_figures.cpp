// reports/path_figures.cpp — the figures of where a run went: the outputs against their
// references, the horizontal path and the bodies' 3-D path (reports/figures.hpp lists them).
#include "reports/figure_parts.hpp"
#include "reports/util.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace reports::parts {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const char* const kBodyColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd"};

/// NED frames are drawn as (east, north, up): a map with north up and height up.
bool is_ned(const RunFile& r) { return r.frame.rfind("NED", 0) == 0; }

bool in_metres(const RunFile& r, const char* ds, std::size_t first, std::size_t count) {
  for (std::size_t i = first; i < first + count; ++i)
    if (r.unit(ds, i) != "m") return false;
  return true;
}

/// Three columns of `m` from column c0 as plotted: (east, north, −down) for NED, else as stored.
std::array<std::vector<double>, 3> plotted_xyz(const RowMatrix& m, Eigen::Index c0, bool ned) {
  std::array<std::vector<double>, 3> p{column(m, ned ? c0 + 1 : c0), column(m, ned ? c0 : c0 + 1), column(m, c0 + 2)};
  if (ned)
    for (double& v : p[2]) v = -v;
  return p;
}

/// Adds the three plotted coordinates as columns; returns their indices.
std::array<std::size_t, 3> add_xyz(Figure& f, const std::string& stem, std::array<std::vector<double>, 3> xyz) {
  return {add_column(f, stem + "_x", std::move(xyz[0])), add_column(f, stem + "_y", std::move(xyz[1])),
          add_column(f, stem + "_z", std::move(xyz[2]))};
}

/// The rods: at each instant the polyline through the bodies, one row per body and a NaN row
/// after it (gnuplot lifts the pen at an undefined point), in columns of their own.
void add_rods(Figure& f, Panel& p, const RunFile& r, bool ned) {
  const auto B = static_cast<std::size_t>(r.bodies.cols() / 3);
  const std::vector<std::size_t> inst = rod_instants(r.t.size(), std::min<std::size_t>(6, r.t.size() / (B + 1)));
  std::array<std::vector<double>, 3> rod;
  for (auto& c : rod) c.assign(r.t.size(), kNaN);
  std::string when;
  for (std::size_t j = 0; j < inst.size(); ++j) {
    for (std::size_t b = 0; b < B; ++b) {
      const RowMatrix row = r.bodies.row(static_cast<Eigen::Index>(inst[j]));
      const auto xyz = plotted_xyz(row, static_cast<Eigen::Index>(3 * b), ned);
      for (int c = 0; c < 3; ++c) rod[static_cast<std::size_t>(c)][(B + 1) * j + b] = xyz[static_cast<std::size_t>(c)][0];
    }
    when += (j ? ", " : "") + fmt_g(r.t[inst[j]], 3);
  }
  if (inst.empty()) return;
  const auto cols = add_xyz(f, "rod", rod);
  p.series.push_back({cols[2], (B > 1 ? "rod and bodies at t = " : "body at t = ") + esc(when) + " s",
                      "linespoints lw 2.5 lc rgb '#303030' pt 7 ps 1.2", cols[0], cols[1]});
}

/// One tic spacing for the three equal axes of a 3-D path: a 1-2-5 step giving ~8 tics over the
/// widest range, so that a short axis (the height) is not crowded with gnuplot's finer tics.
double equal_tic_step(const Figure& f, const Panel& p) {
  double span = 0;
  auto widen = [&](std::size_t col) {
    double lo = HUGE_VAL, hi = -HUGE_VAL;
    if (col < f.data.size())
      for (const double v : f.data[col])
        if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
    if (hi > lo) span = std::max(span, hi - lo);
  };
  for (const auto& se : p.series) widen(se.xcolumn), widen(se.ycolumn), widen(se.column);
  if (!(span > 0)) return 0;
  const double raw = span / 8, decade = std::pow(10.0, std::floor(std::log10(raw)));
  for (const double m : {1.0, 2.0, 5.0})
    if (m * decade >= raw) return m * decade;
  return 10 * decade;
}

}  // namespace

std::vector<std::size_t> rod_instants(std::size_t samples, std::size_t count) {
  std::vector<std::size_t> out;
  if (samples == 0 || count == 0) return out;
  count = std::min(count, samples);
  // Mid-points of `count` equal parts, not the ends: a periodic reference (figure-eight) has
  // the same pose at 0, T, 2T, …, and rods drawn there would coincide.
  for (std::size_t j = 0; j < count; ++j) out.push_back(((2 * j + 1) * (samples - 1) + count) / (2 * count));
  return out;
}

Figure outputs_figure(const RunFile& r) {
  Figure f = time_figure(r, "outputs", "Outputs y and their references y_d — " + run_label(r), "");
  for (Eigen::Index i = 0; i < r.y.cols(); ++i) {
    const auto c = static_cast<std::size_t>(i);
    const std::string name = r.name("/y", c, numbered("y", i + 1));
    Panel p;
    p.title = esc(name) + " and its reference";
    p.ylabel = esc(with_unit(name, r.unit("/y", c)));
    p.series.push_back({add_column(f, numbered("y", i + 1), column(r.y, i)), esc(name), "lines lw 2"});
    p.series.push_back({add_column(f, numbered("yd", i + 1), column(r.yd, i)), "reference " + esc(name) + "_d",
                        "lines lw 1.5 dt 2 lc rgb 'black'"});
    f.panels.push_back(p);
  }
  f.layout_cols = f.panels.size() > 2 ? 2 : 1;
  f.width = f.layout_cols == 2 ? 1200 : 1000;
  f.height = std::max(450, 300 * static_cast<int>((f.panels.size() + 1) / static_cast<std::size_t>(f.layout_cols)));
  f.caption = "Each output y_i (solid) over its reference y_d,i (dashed).";
  return f;
}

std::optional<Figure> path_figure(const RunFile& r) {
  if (r.y.cols() < 2 || !in_metres(r, "/y", 0, 2)) return std::nullopt;
  const bool ned = is_ned(r);
  const Eigen::Index across = ned ? 1 : 0, up = ned ? 0 : 1;
  const auto name = [&](Eigen::Index i) { return r.name("/y", static_cast<std::size_t>(i), numbered("y", i + 1)); };
  Figure f;
  f.name = "path";
  f.title = (ned ? "Horizontal path — " : "Path in the y1–y2 plane — ") + run_label(r);
  f.xlabel = (ned ? "east: " : "") + name(across) + " [m]";
  add_column(f, "y_across", column(r.y, across));
  Panel p;
  p.ylabel = esc((ned ? "north: " : "") + name(up) + " [m]");
  p.title = ned ? "seen from above (north up, east right)" : "the output plane";
  p.equal_axes = true;
  p.series.push_back({add_column(f, "y_up", column(r.y, up)), "y (closed loop)", "lines lw 2"});
  const std::size_t da = add_column(f, "yd_across", column(r.yd, across));
  p.series.push_back({add_column(f, "yd_up", column(r.yd, up)), "y_d (reference)", "lines lw 1.5 dt 2 lc rgb 'black'", da});
  std::vector<double> sx(r.t.size(), kNaN), sy(r.t.size(), kNaN);
  sx[0] = r.y(0, across), sy[0] = r.y(0, up);
  const std::size_t s0 = add_column(f, "start_across", sx);
  p.series.push_back({add_column(f, "start_up", sy), "start", "points pt 7 ps 1.5 lc rgb '#1a7f37'", s0});
  f.panels.push_back(p);
  f.width = 1000, f.height = 800;
  f.caption = std::string(ned ? "The horizontal path of the output, east across and north up"
                              : "The output's path, y1 across and y2 up") +
              ", against the reference path y_d (dashed); equal scales on both axes.";
  return f;
}

std::optional<Figure> path3d_figure(const RunFile& r) {
  if (r.bodies.cols() < 3 || static_cast<std::size_t>(r.bodies.rows()) != r.t.size()) return std::nullopt;
  const bool ned = is_ned(r);
  Figure f = time_figure(r, "path3d", "3-D path — " + run_label(r), "");
  Panel p;
  p.three_d = true;
  f.xlabel = ned ? "east [m]" : "x_1 [m]";
  p.ylabel = ned ? "north [m]" : "x_2 [m]";
  p.zlabel = ned ? "up = −down [m]" : "x_3 [m]";
  // No panel title: the key sits at the top right and a title there ran into it; the height axis
  // label and the caption say that NED is drawn with height up.
  const auto B = static_cast<std::size_t>(r.bodies.cols() / 3);
  for (std::size_t b = 0; b < B; ++b) {
    const std::string name = b < r.body_names.size() ? r.body_names[b] : numbered("body ", b + 1);
    const auto cols = add_xyz(f, safe_name(name), plotted_xyz(r.bodies, static_cast<Eigen::Index>(3 * b), ned));
    p.series.push_back({cols[2], esc(name), "lines lw 1.5 lc rgb '" + std::string(kBodyColours[b % 4]) + "'", cols[0], cols[1]});
  }
  add_rods(f, p, r, ned);
  if (r.yd.cols() >= 3 && in_metres(r, "/yd", 0, 3)) {
    const auto cols = add_xyz(f, "yd", plotted_xyz(r.yd, 0, ned));
    p.series.push_back({cols[2], "reference y_d (output " + esc(r.output) + ")", "lines lw 1.5 dt 2 lc rgb 'black'",
                        cols[0], cols[1]});
  }
  p.tic_step = equal_tic_step(f, p);
  f.panels.push_back(p);
  f.width = 1000, f.height = 800;
  f.key = "at screen 0.98, screen 0.95 right top opaque box";
  f.caption = numbered("The paths of ", B) + " bod" + (B == 1 ? "y" : "ies") +
              (r.bodies_from_file ? " (/bodies)" : " (computed from /x with the model's body positions)") +
              (B > 1 ? ", the segment joining them (the rod) and markers" : " with markers") + " at 6 instants" +
              (ned ? "; NED coordinates drawn as east, north and height −down" : "") + ".";
  return f;
}

}  // namespace reports::parts
