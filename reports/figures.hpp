// reports/figures.hpp — the report's figures: what is drawn (a Figure of panels over one data
// table), which figures each input gets, and rendering them with gnuplot.
//
// Each figure becomes three files in the input's directory: NAME.dat (the data table, one
// column per series, '#' header), NAME.gp (a standalone gnuplot script reading NAME.dat) and
// NAME.png (pngcairo; with SVG requested also NAME.svg). The script can be re-run by hand in
// that directory (`gnuplot NAME.gp` writes NAME.png; `gnuplot -e "fmt='svg'" NAME.gp` the SVG).
// When the report runs it, gnuplot writes NAME.png.tmp which is renamed when gnuplot succeeded.
//
// Figures of a run (`qsfv-run/1` and `/2`; thesis figure numbers in the captions):
//   tracking  y − y_d per output (Fig. 5.2 / 7.4)
//   outputs   y and y_d overlaid, one panel per output
//   path      the horizontal path y against y_d (when y1, y2 are in metres): NED frames east
//             across and north up, other frames y1 across and y2 up; equal axes
//   path3d    the bodies' 3-D paths with the rod at 6 instants (when /bodies exists, or the
//             registry computes it from /x), NED drawn with up = −down; y_d when y1..y3 are in m
//   states    car: y1, y2, θ, φ (Fig. 5.3); SLS: p_L, α, β, η = (φ, θ, ψ) (Fig. 7.2 / 7.5)
//   inputs    car: v, γ_φ (Fig. 5.4); SLS: ū, τ (Fig. 7.3 / 7.6); rotor models: the collective
//             thrust at full rotor commands on the ū panel
//   rotor     SLS (when /rotor exists): normalized rotor commands with the [0, 1] band
//   margins   one panel per /margins/NAME with its threshold inside the frame
//   decay     ‖z̃‖ against the designed response ‖e^{A_cl t} z̃(0)‖ (from /controller/Acl: what
//             the decay check compares with) and ‖z̃ − z_lin‖, on a log axis clipped a decade
//             below the integrator's error floor rtol·‖z̃(0)‖ + atol (marked)
// Curves of one panel get distinct dash and point types (α = β stays visible).
// A model other than the registered ones gets the same figures with generic labels (x_i, u_i, e_i).
// A domain slice gets `heatmap` (with its singular curves), a check `approach` (σ_rel against
// the distance to each condition), a trajectory `margins` (indicator / threshold along the
// run); a gain_opt file gets `convergence`.
#pragma once

#include "reports/inputs.hpp"

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace reports {

/// One plotted series: column `column` of the figure's data table against column `xcolumn`
/// (3-D panels: against `xcolumn` and `ycolumn`, `column` is the height).
struct Series {
  std::size_t column = 1;
  std::string title;  ///< legend entry, gnuplot enhanced text (e.g. "e_{1}")
  std::string style = "lines lw 1.5";
  std::size_t xcolumn = 0;
  std::size_t ycolumn = 0;  ///< 3-D panels only
};

/// A horizontal reference line (threshold, limit).
struct RefLine {
  double y = 0;
  std::string title;  ///< legend entry (enhanced text)
  std::string style = "lines dt 2 lw 1.5 lc rgb '#c00000'";
};

struct Panel {
  std::string title;   ///< enhanced text
  std::string ylabel;  ///< enhanced text, with units, e.g. "α, β [rad]"
  bool logy = false;
  std::vector<Series> series;
  std::vector<RefLine> refs;
  bool band01 = false;  ///< shade the admissible range [0, 1] (rotor commands)
  bool has_yrange = false;
  double ymin = 0, ymax = 0;
  bool logx = false;
  bool equal_axes = false;  ///< one unit is as long on x as on y (paths in metres)
  bool three_d = false;     ///< splot of (xcolumn, ycolumn, column) per series
  std::string xlabel, zlabel;  ///< "" = the figure's xlabel; zlabel for 3-D panels (enhanced text)
  double tic_step = 0;  ///< 3-D panels: one tic spacing on every axis (equal scales), 0 = gnuplot's
};

/// A singular curve drawn over a heat map: straight pieces (x0, y0, x1, y1).
struct Overlay {
  std::string title;  ///< legend (enhanced text)
  std::vector<std::array<double, 4>> segments;
};

/// A figure: panels stacked (layout_cols = 1) or in a grid, over one data table.
struct Figure {
  std::string name;     ///< file stem, e.g. "tracking"
  std::string title;    ///< plain text (escaped for gnuplot)
  std::string caption;  ///< plain text, for the report
  std::string xlabel = "t [s]";
  int layout_cols = 1;
  std::string key;  ///< gnuplot `set key` arguments; "" = legend to the right of the panels
  int width = 1000, height = 700;
  std::vector<std::string> headers;        ///< column names for the .dat header
  std::vector<std::vector<double>> data;   ///< columns; data[0] is the abscissa
  std::vector<Panel> panels;

  // Heat map (domain files): drawn instead of the panels when `heatmap` is set.
  bool heatmap = false;
  RowMatrix z;                      ///< ny × nx
  std::vector<double> hx, hy;
  std::string ylabel, zlabel;       ///< heat map axis labels (plain text)
  std::vector<Overlay> overlays;    ///< heat map: singular curves drawn over it
  std::vector<std::string> xticks, yticks;  ///< heat map over a grid: a label per cell column / row (hx, hy = 0, 1, …)
  bool cell_values = false;         ///< heat map: print each cell's value in it
  std::vector<std::string> cell_text;  ///< heat map with cell_values: the text per cell (row-major), "" = the value
  /// Heat map colours diverging around `cb_centre` (green below, yellow at, red above; log axis
  /// symmetric about it) when > 0: a verdict map with its limit in the middle of the scale.
  double cb_centre = 0;
  /// Room around the data in graph fractions (left, right, top, bottom), so that markers at the
  /// extremes do not sit on the frame; 0 = none.
  double offsets = 0;
  /// Discrete abscissa (evaluations): half a step of room at both ends.
  bool points = false;
};

/// The figures of one input (see the file comment).
std::vector<Figure> figures_for(const Input& in);
std::vector<Figure> run_figures(const RunFile& run);
Figure domain_figure(const DomainFile& d);
Figure trajectory_figure(const DomainFile& d);
std::optional<Figure> approach_figure(const DomainFile& d);
Figure gainopt_figure(const GainoptFile& g);

/// The data table as text (header line, then one row per sample; NaN as "NaN").
std::string figure_data_text(const Figure& f);
/// The gnuplot script (reads NAME.dat from its own directory; variables fmt, outfile).
std::string figure_script(const Figure& f, const std::string& source_file);

/// A figure written to disk, paths relative to the report directory.
struct RenderedFigure {
  std::string name, title, caption;
  std::string png, svg, script, data;  ///< svg empty unless requested
};

/// One figure to render: the figure, its directory (absolute or relative to the cwd) and
/// the same directory relative to the report directory.
struct FigureJob {
  Figure figure;
  std::filesystem::path dir;
  std::string rel_dir;
  std::string source_file;
};

/// Writes NAME.dat and NAME.gp of every job, then runs gnuplot on them (several at once),
/// PNG and optionally SVG, each to a temporary name renamed on success.
/// @param gnuplot  the gnuplot executable (looked up in PATH when it has no '/')
/// @param progress print "figures k/n" on stderr as they finish
/// @throws std::runtime_error naming the script and its log when gnuplot fails.
std::vector<RenderedFigure> render_figures(const std::vector<FigureJob>& jobs, const std::string& gnuplot, bool svg,
                                           bool progress);

/// The gnuplot executable to use: `requested` if it names an executable (path, or name in
/// PATH), else "" (figures are then skipped with a note).
std::string find_executable(const std::string& requested);

}  // namespace reports
