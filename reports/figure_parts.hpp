// reports/figure_parts.hpp — the building blocks the figure modules share (reports/figures.cpp,
// reports/path_figures.cpp): data columns, enhanced-text escaping, line styles, y ranges.
// Internal to reports/; the figure list and rendering are reports/figures.hpp.
#pragma once

#include "reports/figures.hpp"

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace reports::parts {

/// Escapes gnuplot enhanced-text markup characters so that `s` prints literally.
std::string esc(std::string_view s);

/// Column j of a matrix.
std::vector<double> column(const RowMatrix& m, Eigen::Index j);

/// Adds a data column to the figure's table and returns its index.
std::size_t add_column(Figure& f, std::string header, std::vector<double> values);

/// A figure over the run's time axis (column 0 = /t).
Figure time_figure(const RunFile& r, std::string name, std::string title, std::string caption);

/// "model/scenario" for titles.
std::string run_label(const RunFile& r);

/// The style of the k-th curve of a panel of `samples` points: its own dash type and, from the
/// second curve on, sparse markers of its own shape, so that coinciding curves (α = β,
/// τ1 = τ2) stay distinguishable.
std::string channel_style(std::size_t k, std::size_t samples);

/// Sets the panel's y range to its finite data and reference lines with `pad` of room (a
/// fraction of the span; of the decades on a log axis), so that every threshold is inside the
/// frame. Leaves the range alone when there is nothing finite.
void fit_yrange(const Figure& f, Panel& p, double pad = 0.08);

/// prefix followed by the number i ("y3"). Appended rather than `"y" + std::to_string(i)`, in
/// which GCC 12 sees a false -Wrestrict once inlined.
std::string numbered(std::string prefix, long long i);

/// "label [unit]" ("label" when the unit is empty).
std::string with_unit(const std::string& label, const std::string& unit);

}  // namespace reports::parts

namespace reports::parts {

/// y and y_d overlaid per output (`outputs`), the horizontal path (`path`, when y1, y2 are in
/// metres) and the bodies' 3-D path (`path3d`, when the run has bodies) — reports/path_figures.cpp.
Figure outputs_figure(const RunFile& r);
std::optional<Figure> path_figure(const RunFile& r);
std::optional<Figure> path3d_figure(const RunFile& r);

/// The instants (sample indices) at which the 3-D path draws the rod: the middles of `count`
/// equal parts of the run (fewer when there are fewer samples).
std::vector<std::size_t> rod_instants(std::size_t samples, std::size_t count);
/// A replayed log (/u_qsf present): `replay_inputs` (u_log and u_QSF per input) and
/// `replay_difference` (u_log − u_QSF) — reports/replay_figures.cpp. Empty otherwise.
std::vector<Figure> replay_figures(const RunFile& r);

}  // namespace reports::parts
