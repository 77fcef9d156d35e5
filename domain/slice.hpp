// domain/slice.hpp — `domain slice`: D° on an N×N grid over two coordinates of the generalized
// state, with every known indicator, the condition that explains each near-singular point, and
// the known singular curves (zero sets of the indicators) traced over the grid.
//
// Grids are row-major (ny × nx): value(iy, ix) at (axis_x[ix], axis_y[iy]). OpenMP over rows;
// every point is independent, so results do not depend on the thread count.
#pragma once

#include "domain/output.hpp"
#include "domain/probe.hpp"
#include "core/progress.hpp"

#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace domain {

/// Which known condition explains a near-singular point (σ_rel < near)? With the indicators
/// relative to their values at the reference state, ρ_c = |ind_c| / |ind_c(ref)| (D° is normalized
/// there too): the condition with the smallest ρ when ρ < 2√near (a simple zero gives σ_rel ≈ ρ,
/// a double one σ_rel ≈ ρ², like the car's δ1), or the two smallest jointly when ρ1 ρ2 < 4 near
/// (D° can vanish like a product, e.g. the SLS's B ∝ ū (g − P̈3)).
inline double explain_single(double near) { return 2.0 * std::sqrt(near); }
inline double explain_joint(double near) { return 4.0 * near; }

struct SliceOptions {
  std::string x, y;                 ///< coordinate names (default: the model's default slice)
  std::optional<Range> xr, yr;      ///< ranges (default: the model's, or ±1 around the base value)
  static constexpr int kMaxResolution = 2000;  ///< 4·10⁶ points: bounded memory (≈ 0.4 GB)
  int resolution = 200;             ///< N: the grid is N × N (2 … kMaxResolution)
  std::vector<std::pair<std::string, double>> set;  ///< fixed coordinates (over the reference)
  double near = 1e-2;               ///< σ_rel below this is "near-singular"
  bool trace_curves = true;
  bool progress = false;
};

/// A straight piece of a known singular curve.
struct Segment {
  double x0, y0, x1, y1;
};

struct SliceResult {
  Header header;
  std::string x, y;                       ///< coordinate names as given
  std::string x_canonical, y_canonical;   ///< after alias resolution
  std::string x_unit, y_unit;             ///< the registry's unit of each axis ("" when unknown: v1 entries)
  std::vector<double> axis_x, axis_y;
  std::size_t nx = 0, ny = 0;
  std::vector<double> sigma, cond, sigma_raw, cond_raw;  ///< ny × nx
  std::vector<double> status;     ///< 0 regular, 1 singular to working precision, 2 outside the chart, 3 QSF error
  std::vector<double> explained;  ///< −1 not near-singular; −2 near-singular and unexplained; else condition index
  std::vector<double> explained_with;  ///< second condition when two explain a point jointly, else −1
  std::vector<std::vector<double>> indicators;  ///< per condition, ny × nx (signed)
  std::vector<std::vector<Segment>> curves;     ///< per condition: its zero set on the grid
  std::vector<std::pair<std::string, double>> fixed;  ///< every coordinate at the base state
  std::vector<double> row_scale;
  std::vector<double> indicator_scale;  ///< |indicator| at the reference, per condition
  double sigma_ref = 1, near = 1e-2;
  double wall_s = 0;
  int threads = 1;
};

/// Evaluate a slice. Throws InputError for bad options (unknown coordinate, empty range,
/// resolution < 2, x = y, conflicting pins).
template <typename Model, int N>
SliceResult run_slice(const Probe<Model, N>& P, const SliceOptions& opt);

/// Files: DIR/<stem>.h5 (qsfv-domain/1, mode slice) and DIR/<stem>.png; returns the JSON summary
/// (also written as DIR/<stem>.json). A failed plot is reported in the summary ("plot_error").
nlohmann::json write_slice(const SliceResult& r, const std::string& dir, const std::string& stem, bool plot = true);
void write_slice_h5(const SliceResult& r, const std::string& path);
/// An axis label: "phi [rad]", or the bare name when the unit is unknown or dimensionless ("-").
std::string axis_label(const std::string& name, const std::string& unit);
/// The gnuplot script of the slice's PNG over its data files `heat` (matrix) and `curves` (one
/// block per drawn condition, `drawn`); the variable outfile names the PNG.
std::string slice_script(const SliceResult& r, const std::string& heat, const std::string& curves,
                         const std::vector<std::size_t>& drawn);

nlohmann::json slice_summary(const SliceResult& r);
/// gnuplot heat map of log10 σ_rel with the known curves; empty string on success.
std::string plot_slice(const SliceResult& r, const std::string& png);

// ---- implementation ---------------------------------------------------------------------------

namespace detail {

inline std::vector<double> linspace(Range r, int n) {
  std::vector<double> v(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) v[static_cast<std::size_t>(i)] = r.lo + (r.hi - r.lo) * i / (n - 1);
  return v;
}

/// Zero crossings of f on the cell edges (marching squares), kept only where the exact indicator
/// at the interpolated point is small, |f(p)| ≤ ¼ min(|a|, |b|): for a smooth zero the
/// interpolation error is O(h f''/f') relative to that, for a pole 1/x it is at least 1, so sign
/// changes through poles (e.g. ū across q₃ = 0) are not drawn. (Plus a floor of 1e−9 × the grid's
/// median |f| for zeros that sit on a grid point.)
template <typename Exact>
std::vector<Segment> trace_zero_set(const std::vector<double>& f, const std::vector<double>& ax,
                                    const std::vector<double>& ay, Exact exact) {
  const std::size_t nx = ax.size(), ny = ay.size();
  std::vector<Segment> segs;
  auto val = [&](std::size_t ix, std::size_t iy) { return f[iy * nx + ix]; };
  // Absolute floor for crossings next to a grid point where f is zero to rounding: 1e−9 × the
  // median |f| of the grid.
  std::vector<double> mags;
  for (double v : f)
    if (std::isfinite(v)) mags.push_back(std::abs(v));
  double floor = 0;
  if (!mags.empty()) {
    std::nth_element(mags.begin(), mags.begin() + static_cast<long>(mags.size() / 2), mags.end());
    floor = 1e-9 * mags[mags.size() / 2];
  }
  auto crossing = [&](double xa, double ya, double a, double xb, double yb, double b, double& px, double& py) {
    if (!std::isfinite(a) || !std::isfinite(b) || (a >= 0) == (b >= 0)) return false;
    const double t = a / (a - b);
    px = xa + t * (xb - xa);
    py = ya + t * (yb - ya);
    const double e = exact(px, py);
    return std::isfinite(e) && std::abs(e) <= 0.25 * std::min(std::abs(a), std::abs(b)) + floor;
  };
  for (std::size_t iy = 0; iy + 1 < ny; ++iy)
    for (std::size_t ix = 0; ix + 1 < nx; ++ix) {
      const double x0 = ax[ix], x1 = ax[ix + 1], y0 = ay[iy], y1 = ay[iy + 1];
      const double f00 = val(ix, iy), f10 = val(ix + 1, iy), f11 = val(ix + 1, iy + 1), f01 = val(ix, iy + 1);
      double px[4], py[4];
      int k = 0;
      if (crossing(x0, y0, f00, x1, y0, f10, px[k], py[k])) ++k;
      if (crossing(x1, y0, f10, x1, y1, f11, px[k], py[k])) ++k;
      if (crossing(x1, y1, f11, x0, y1, f01, px[k], py[k])) ++k;
      if (crossing(x0, y1, f01, x0, y0, f00, px[k], py[k])) ++k;
      if (k >= 2) segs.push_back({px[0], py[0], px[1], py[1]});
      if (k == 4) segs.push_back({px[2], py[2], px[3], py[3]});
    }
  return segs;
}

}  // namespace detail

namespace detail {

/// Which known condition explains a near-singular point: (c, −1) when one indicator is small
/// enough on its own, (c1, c2) when the two smallest are jointly (explain_single / explain_joint),
/// (−2, −1) when none does.
inline std::pair<int, int> explain_point(const double* ind, const std::vector<double>& scale, double near) {
  double r1 = std::numeric_limits<double>::infinity(), r2 = r1;
  int c1 = -1, c2 = -1;
  for (std::size_t c = 0; c < scale.size(); ++c) {
    const double ratio = std::abs(ind[c]) / scale[c];
    if (!std::isfinite(ratio)) continue;
    if (ratio < r1) {
      r2 = r1, c2 = c1;
      r1 = ratio, c1 = static_cast<int>(c);
    } else if (ratio < r2) {
      r2 = ratio, c2 = static_cast<int>(c);
    }
  }
  if (r1 < explain_single(near)) return {c1, -1};
  if (c2 >= 0 && r1 * r2 < explain_joint(near)) return {c1, c2};
  return {-2, -1};
}

/// The states of the slice: the base (reference + --set pins) with the two axis coordinates set.
template <typename Model, int N>
struct SlicePlane {
  using State = typename Probe<Model, N>::State;
  const Probe<Model, N>* P = nullptr;
  State base;
  std::vector<Pin> fixed, pins;  ///< --set pins; those plus the axes, in application order
  int ix_pin = -1, iy_pin = -1;

  SlicePlane(const Probe<Model, N>& probe, const SliceOptions& opt, const Coordinate& cx, const Coordinate& cy) : P(&probe) {
    std::vector<std::string> what;
    for (const auto& [name, v] : opt.set) fixed.push_back({&P->find(name), v}), what.push_back("--set");
    std::vector<Pin> all = fixed;
    all.push_back({&cx, 0});
    all.push_back({&cy, 0});
    what.push_back("--x");
    what.push_back("--y");
    P->validate_pins(all, what);
    base = P->reference();
    P->apply(base, Probe<Model, N>::order_pins(fixed));
    pins = Probe<Model, N>::order_pins(all);
    for (std::size_t k = 0; k < pins.size(); ++k) {
      if (pins[k].coord == &cx) ix_pin = static_cast<int>(k);
      if (pins[k].coord == &cy) iy_pin = static_cast<int>(k);
    }
  }
  State at(double xv, double yv) const {
    std::vector<Pin> p = pins;
    p[static_cast<std::size_t>(ix_pin)].value = xv;
    p[static_cast<std::size_t>(iy_pin)].value = yv;
    State s = base;
    P->apply(s, p);
    return s;
  }
};

/// Evaluates every grid point (rows in parallel) into res, with progress per row.
template <typename Model, int N>
void fill_grid(const SlicePlane<Model, N>& plane, const SliceOptions& opt, SliceResult& res) {
  const auto& P = *plane.P;
  const std::size_t nc = P.conditions().size();
  core::Progress progress(opt.progress, std::string("domain slice ") + Model::name, static_cast<double>(res.ny));
  long rows_done = 0;
  res.threads = 1;
#pragma omp parallel
  {
#ifdef _OPENMP
#pragma omp single
    res.threads = omp_get_num_threads();
#endif
#pragma omp for schedule(dynamic, 1)
    for (long iy = 0; iy < static_cast<long>(res.ny); ++iy) {
      for (std::size_t ix = 0; ix < res.nx; ++ix) {
        const std::size_t k = static_cast<std::size_t>(iy) * res.nx + ix;
        const auto smp = P.evaluate(plane.at(res.axis_x[ix], res.axis_y[static_cast<std::size_t>(iy)]));
        res.sigma[k] = smp.sigma;
        res.cond[k] = smp.cond;
        res.sigma_raw[k] = smp.sigma_raw;
        res.cond_raw[k] = smp.cond_raw;
        res.status[k] = smp.status;
        for (std::size_t c = 0; c < nc; ++c) res.indicators[c][k] = smp.ind[c];
        const bool near = smp.status != kRegular || !(smp.sigma >= opt.near);
        const auto [expl, with] = near ? explain_point(smp.ind.data(), P.indicator_scale(), opt.near) : std::pair{-1, -1};
        res.explained[k] = expl;
        res.explained_with[k] = with;
      }
#pragma omp atomic
      ++rows_done;
#ifdef _OPENMP
      if (omp_get_thread_num() == 0)
#endif
      {
        long done;
#pragma omp atomic read
        done = rows_done;
        progress.update(static_cast<double>(done));
      }
    }
  }
  progress.finish();
}

}  // namespace detail

/// `domain slice`: σ_rel, conditioning and indicators on a grid of two coordinates, each
/// near-singular point explained by a known condition or not, and the known curves traced.
template <typename Model, int N>
SliceResult run_slice(const Probe<Model, N>& P, const SliceOptions& opt) {
  const SliceSpec def = ModelTraits<Model>::default_slice();
  SliceResult res;
  res.x = opt.x.empty() ? def.x : opt.x;
  res.y = opt.y.empty() ? def.y : opt.y;
  if (opt.resolution < 2 || opt.resolution > SliceOptions::kMaxResolution)
    throw InputError("--resolution " + std::to_string(opt.resolution) + ": need 2 <= N <= " + std::to_string(SliceOptions::kMaxResolution));
  const Coordinate& cx = P.find(res.x);
  const Coordinate& cy = P.find(res.y);
  res.x_canonical = cx.name;
  res.y_canonical = cy.name;
  const detail::SlicePlane<Model, N> plane(P, opt, cx, cy);

  // Ranges: given, the model's default for its default axes, else base ± 1.
  auto range_for = [&](const Coordinate& c, const std::optional<Range>& given, const std::string& dname, Range dr) {
    if (given) return *given;
    if (P.find(dname).name == c.name) return dr;
    const double v = P.get(plane.base, c);
    return Range{v - 1, v + 1};
  };
  const Range xr = range_for(cx, opt.xr, def.x, def.xr);
  const Range yr = range_for(cy, opt.yr, def.y, def.yr);
  if (!(xr.lo < xr.hi) || !(yr.lo < yr.hi)) throw InputError("slice: empty range (need LO < HI)");

  res.axis_x = detail::linspace(xr, opt.resolution);
  res.axis_y = detail::linspace(yr, opt.resolution);
  res.nx = res.ny = static_cast<std::size_t>(opt.resolution);
  const std::size_t npts = res.nx * res.ny, nc = P.conditions().size();
  res.sigma.assign(npts, 0);
  res.cond = res.sigma_raw = res.cond_raw = res.status = res.explained = res.explained_with = res.sigma;
  res.indicators.assign(nc, std::vector<double>(npts, 0));
  res.near = opt.near;
  res.sigma_ref = P.sigma_ref();
  for (int i = 0; i < Model::m; ++i) res.row_scale.push_back(P.row_scale()(i));
  res.indicator_scale = P.indicator_scale();
  for (const auto& c : P.coordinates()) res.fixed.push_back({c.name, P.get(plane.base, c)});

  const auto t0 = std::chrono::steady_clock::now();
  detail::fill_grid(plane, opt, res);
  res.curves.assign(nc, {});  // known curves: zero sets of the signed indicators
  if (opt.trace_curves) {
#pragma omp parallel for schedule(dynamic, 1)
    for (long c = 0; c < static_cast<long>(nc); ++c) {
      const std::size_t cc = static_cast<std::size_t>(c);
      res.curves[cc] = detail::trace_zero_set(res.indicators[cc], res.axis_x, res.axis_y, [&](double xv, double yv) {
        double v[Probe<Model, N>::kMaxConditions];
        P.indicators(plane.at(xv, yv), v);
        return v[cc];
      });
    }
  }
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  res.header = make_header(P, "slice");
  return res;
}

}  // namespace domain
