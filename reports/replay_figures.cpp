// reports/replay_figures.cpp — the figures of a replayed log (verify --replay LOG): what the
// logged controller applied against what the exact QSF gives at the same logged states, per
// input, and their difference. The agreement check's value is the largest relative difference.
#include "reports/figure_parts.hpp"

#include <cmath>

namespace reports::parts {

namespace {

/// Input i's name and unit ("u_{i}" and "" when the file does not say).
std::pair<std::string, std::string> input_label(const RunFile& r, Eigen::Index i) {
  const auto it = r.columns.find("/u");
  const auto k = static_cast<std::size_t>(i);
  std::string name = it != r.columns.end() && k < it->second.names.size() && !it->second.names[k].empty() ? it->second.names[k]
                                                                                                          : numbered("u", i + 1);
  std::string unit = it != r.columns.end() && k < it->second.units.size() ? it->second.units[k] : "";
  return {name, unit};
}

}  // namespace

std::vector<Figure> replay_figures(const RunFile& r) {
  if (r.u_qsf.rows() == 0 || r.u_qsf.rows() != r.u.rows() || r.u_qsf.cols() != r.u.cols()) return {};
  Figure both = time_figure(r, "replay_inputs", "Logged input against the exact QSF — " + run_label(r), "");
  Figure diff = time_figure(r, "replay_difference", "Logged input − exact QSF input — " + run_label(r), "");
  const std::size_t N = r.t.size();
  for (Eigen::Index i = 0; i < r.u.cols(); ++i) {
    const auto [name, unit] = input_label(r, i);
    Panel p;
    p.title = esc(name), p.ylabel = esc(with_unit(name, unit));
    p.series.push_back({add_column(both, name + "_log", column(r.u, i)), "u_{log}", channel_style(0, N)});
    p.series.push_back({add_column(both, name + "_qsf", column(r.u_qsf, i)), "u_{QSF}", channel_style(1, N)});
    fit_yrange(both, p);
    both.panels.push_back(p);
    std::vector<double> d(N);
    for (std::size_t k = 0; k < N; ++k) d[k] = r.u(static_cast<Eigen::Index>(k), i) - r.u_qsf(static_cast<Eigen::Index>(k), i);
    Panel q;
    q.title = esc(name), q.ylabel = esc(with_unit("Δ" + name, unit));
    q.series.push_back({add_column(diff, name + "_log_minus_qsf", std::move(d)), "u_{log} − u_{QSF}", channel_style(0, N)});
    q.refs.push_back({0.0, "", "lines dt 3 lw 1 lc rgb '#808080'"});
    fit_yrange(diff, q);
    diff.panels.push_back(q);
  }
  both.layout_cols = diff.layout_cols = r.u.cols() > 2 ? 2 : 1;
  both.height = diff.height = 260 * static_cast<int>((r.u.cols() + both.layout_cols - 1) / both.layout_cols) + 120;
  both.caption = "Per input: what the logged controller applied (solid) and the exact QSF of the scenario's design evaluated "
                 "at the same logged state (dashed; 0 where the QSF is not evaluable). An exact implementation draws one curve.";
  diff.caption = "Per input: logged input minus the exact QSF's at the same state, in the input's unit. The agreement check "
                 "divides its largest value by max(|u_QSF|, 1e-6 × the input's range).";
  return {both, diff};
}

}  // namespace reports::parts
