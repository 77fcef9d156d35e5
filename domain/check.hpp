// domain/check.hpp — `domain check`: are the known singular conditions sound (D° really is
// singular on each, regular just off it), and are they complete (no singularity of D° elsewhere)?
//
// Soundness — measured, never assigned. For each known condition: `samples` random generalized
// states, uniform in the search box with every *other* known indicator at least its ε, are moved
// exactly onto the condition (ModelTraits::place_on), then the condition is approached along a
// path: the condition's coordinate (ConditionSpec::perturb; of several, the one the indicator is
// most sensitive to at the sample) is moved by d = 1e−2, 10^−2.5, …, 1e−8
// (CheckOptions::path_*) and σ_rel, κ_rel and |u| are evaluated at every d. Evaluable: the
// evaluator forms D° (also where it calls the unscaled D° singular to working precision); resolved:
// the value is reproduced at d·1.01 to 0.05 decades (sporadic roundoff collapses are not) and σ_rel
// stands above 10× its value measured exactly on the condition (its roundoff floor). Per sample
// the asymptotic exponents of σ_rel ∝ d^p, κ_rel ∝ d^(−q) and |u| ∝ d^(−p_u) are fitted by least
// squares in log–log over the resolved points of the smallest 3 decades (at least 3 points).
// Reported per condition: median and minimum of p and q over the samples, the smallest evaluable,
// resolved and accepted (the QSF would run) distance, and what the approach shows ("rank drop",
// "pole", "regular").
//   rank condition:  sound when, on every sample, p ≥ exponent_min (0.5, see CheckOptions), the
//                    point exactly on the condition is singular (σ_rel ≤ on_tol measured, or the
//                    evaluator refuses it — recorded separately as "refused on the condition",
//                    never as σ_rel = 0), and the point δ off it (1e−3) is regular (σ_rel > off_tol);
//   chart condition: the evaluator refuses the point on it (outside the chart), and D° degenerates
//                    on the approach: p ≥ exponent_min (a rank drop) or p_κ ≥ exponent_min (a pole
//                    of D°: entries blow up, the row-scaled σ_rel may stay finite), and δ off it is
//                    regular. A chart boundary on which D° stays regular is reported as such and
//                    fails: it is a coordinate artifact, not a singularity of the QSF.
// Also kept: the vanishing order log10(σ_rel(δ)/σ_rel(δ/10)) and σ_rel, κ_rel at distance 1e−6.
//
// Completeness. `starts` independent NLopt runs, each GN_ISRES (global, stochastic ranking with
// the nonlinear constraints) followed by LN_COBYLA (local polish from the best feasible point):
//     minimize log10 σ_rel(ξ) over the box  subject to  |indicator_c(ξ)| ≥ ε_c for every known c.
// A feasible point with σ_rel ≤ tol is a witness of an unlisted singularity (it is re-polished
// with a longer COBYLA run and reported). Start s draws its initial point from
// mt19937_64(seed_seq{seed, s}) and seeds NLopt's (thread-local) generator with a hash of
// (seed, s), so the result does not depend on the number of threads.
#pragma once

#include "domain/output.hpp"
#include "domain/probe.hpp"
#include "core/progress.hpp"

#include <nlopt.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace domain {

struct CheckOptions {
  int samples = 100;        ///< soundness samples per condition
  int starts = 32;          ///< completeness: independent starts
  int global_evals = 6000;  ///< GN_ISRES evaluations per start
  int local_evals = 2000;   ///< LN_COBYLA evaluations per start
  int population = 60;      ///< GN_ISRES population
  double eps_scale = 1.0;   ///< multiplies every condition's ε
  /// A feasible σ_rel ≤ tol is a candidate; it is an unlisted singularity when a longer local
  /// polish (still subject to the constraints) drives σ_rel to ≤ on_tol. A minimum that is only a
  /// product of known indicators held at their ε stays on that floor (e.g. SLS with --eps-scale
  /// 0.1: σ_rel = 1.25e−7 with cos β, ū, g − P̈3 at ε) and is reported, not counted.
  double tol = 1e-6;
  /// Soundness: σ_rel on a rank condition. 1e−8 rather than 1e−10: where
  /// D° vanishes only through B (SLS ū = 0, g − P̈₃ = 0), the evaluator forms B as a difference of
  /// P^(6) jet coefficients that can be 10⁵× larger than B at extreme generalized states (|ū| of
  /// 100–400 N, rod rates near 3 rad/s), and the exact zero comes out as roundoff up to ~2e−9.
  /// How many samples also meet 1e−10 is reported (SoundnessRow::on_strict).
  double on_tol = 1e-8;
  static constexpr double kStrictOnTol = 1e-10;
  double off_tol = 1e-8;    ///< soundness: σ_rel just off a condition must exceed this
  double delta = 1e-3;      ///< soundness: step off the condition
  /// Soundness approach path: distances path_max, …, path_min, path_per_decade per decade.
  double path_max = 1e-2, path_min = 1e-8;
  int path_per_decade = 2;
  /// Soundness: fitted exponent a sample needs (σ_rel ∝ d^p, or κ_rel ∝ d^(−p) for a chart
  /// pole). 0.5 lies halfway between "does not vanish" (p = 0: a wrong or shifted condition,
  /// σ_rel tends to a nonzero constant and the fit scatters by ≲ 0.05 around 0) and the smallest
  /// order of a genuine zero of an analytic D° (p = 1 for a simple zero; the car's δ1 = 0 has
  /// p = 2). A fit needs at least 3 distances spanning 2 decades.
  double exponent_min = 0.5;
  static constexpr int kMinFitPoints = 3;
  /// The exponents are asymptotic: fitted over the smallest fit_decades decades of the resolved
  /// distances (a pole can set in only below 1e−4, e.g. SLS cos θ = 0 where κ_rel is flat first).
  double fit_decades = 3;
  /// A value at d is resolved when it agrees with the one at d·(1 + kResolveStep) to kResolveTol decades.
  static constexpr double kResolveStep = 0.01, kResolveTol = 0.05;
  /// Conditions left out of the known list (planted-defect tests; also --conditions thesis).
  std::vector<std::string> omit;
  unsigned long seed = 1;
  std::vector<std::pair<std::string, Range>> box;   ///< overrides / additions to the model's box
  std::vector<std::pair<std::string, double>> set;  ///< fixed coordinates (removed from the box)
  bool thesis_only = false;  ///< known list = the thesis's conditions and the charts only
  bool soundness = true, completeness = true;
  bool progress = false;
};

struct SoundnessRow {
  std::string name, kind, source;
  bool thesis = true;
  int samples = 0;
  int placed = 0;          ///< samples placed on the condition with every other indicator ≥ its ε
  long draws = 0;          ///< random states drawn (rejections included)
  int on_singular = 0;     ///< rank: σ_rel ≤ on_tol *measured* on the condition; chart: refused there
  int on_strict = 0;       ///< rank: … ≤ 1e−10
  int on_measured = 0;     ///< the evaluator formed D° exactly on the condition
  int on_refused = 0;      ///< … refused it (outside the chart, or D̃_p singular): no σ_rel recorded
  int off_regular = 0;     ///< full rank with σ_rel > off_tol at δ
  int off_refused = 0;     ///< … of which the evaluator still calls D° singular to working precision
                           ///< (σ_min/σ_max < 1e−13: ill-conditioned next to a pole, not rank-deficient)
  /// Largest σ_rel measured on the condition (NaN when the evaluator refused every sample there).
  double on_max = std::numeric_limits<double>::quiet_NaN();
  double on_indicator = 0; ///< largest |indicator| after placement (should be ~1e−16)
  double off_min = std::numeric_limits<double>::infinity();  ///< smallest σ_rel at δ
  double order = std::numeric_limits<double>::quiet_NaN();   ///< median vanishing order
  double approach_sigma = std::numeric_limits<double>::quiet_NaN();  ///< median σ_rel at 1e−6
  double approach_cond = std::numeric_limits<double>::quiet_NaN();   ///< median κ_rel at 1e−6
  // The measured approach (path distances d = path_max … path_min).
  std::vector<double> distance;       ///< the path distances
  std::vector<double> path_sigma;     ///< samples × distances, σ_rel (NaN where not evaluable)
  std::vector<double> path_cond;      ///< samples × distances, κ_rel
  std::vector<double> sample_exponent, sample_cond_exponent, sample_input_exponent, sample_min_distance;
  double exponent = std::numeric_limits<double>::quiet_NaN();       ///< median p (σ_rel ∝ d^p)
  double exponent_min = std::numeric_limits<double>::quiet_NaN();   ///< smallest p over samples (NaN: a sample had no fit)
  double cond_exponent = std::numeric_limits<double>::quiet_NaN();  ///< median p_κ (κ_rel ∝ d^−p_κ)
  double cond_exponent_min = std::numeric_limits<double>::quiet_NaN();
  double input_exponent = std::numeric_limits<double>::quiet_NaN();  ///< median p_u (|u| ∝ d^−p_u)
  double fit_rms = std::numeric_limits<double>::quiet_NaN();  ///< median rms residual of the σ fit [decades]
  int fitted = 0;          ///< samples with ≥ kMinFitPoints evaluable distances above the floor
  int sound_samples = 0;   ///< samples meeting the per-sample criterion
  /// Smallest evaluable distance: the largest over samples of each sample's smallest distance
  /// with D° formed and regular (every sample is evaluable down to it; NaN if one never is), and
  /// the smallest over samples.
  double min_distance = std::numeric_limits<double>::quiet_NaN();
  double min_distance_best = std::numeric_limits<double>::quiet_NaN();
  /// The same for the distances where the evaluator *accepts* D° (σ_min/σ_max ≥ 1e−13 unscaled):
  /// the QSF can run there.
  double min_accepted = std::numeric_limits<double>::quiet_NaN();
  /// … where σ_rel is resolved (reproducible under d → d·1.01, above the on-condition roundoff).
  double min_resolved = std::numeric_limits<double>::quiet_NaN();
  std::string statement;   ///< what the approach shows: "rank drop", "pole", "regular" (median exponents)
  bool pass = false;
  std::string detail;
};

struct StartResult {
  double sigma = std::numeric_limits<double>::infinity();  ///< best feasible σ_rel
  std::vector<double> z;                                   ///< where (box coordinates)
  long evals = 0;
  bool feasible = false;
  std::string closest;        ///< the known indicator closest to its ε there
  double closest_ratio = 0;   ///< its |indicator| / ε
  std::vector<std::string> active;  ///< known indicators within 5 % of their ε there
};

struct CheckResult {
  Header header;
  CheckOptions options;
  std::vector<std::string> known;  ///< conditions used (constraints, soundness)
  std::vector<double> eps;         ///< their ε (scaled)
  std::vector<SoundnessRow> soundness;
  std::vector<std::string> box_names;
  std::vector<Range> box;
  std::vector<StartResult> starts;
  int best = -1;
  double best_sigma = std::numeric_limits<double>::infinity();
  std::vector<std::pair<std::string, double>> witness;             ///< every coordinate at the best point
  std::vector<std::pair<std::string, double>> witness_indicators;  ///< known indicators there
  double witness_cond = std::numeric_limits<double>::quiet_NaN();
  bool candidate = false;  ///< best σ_rel ≤ tol
  bool unlisted = false;   ///< … and the polish reached σ_rel ≤ on_tol
  double confirm_sigma = std::numeric_limits<double>::quiet_NaN();  ///< after the longer polish
  long evals = 0;
  double wall_soundness = 0, wall_search = 0;
  int threads = 1;
  std::string algorithm = "GN_ISRES + LN_COBYLA";
  bool soundness_pass = true;
  bool pass = false;
};

template <typename Model, int N>
CheckResult run_check(const Probe<Model, N>& P, const CheckOptions& opt);

/// DIR/<stem>.h5 (qsfv-domain/1, mode check) and DIR/<stem>.json; returns the summary.
nlohmann::json write_check(const CheckResult& r, const std::string& dir, const std::string& stem);
nlohmann::json check_summary(const CheckResult& r);
void write_check_h5(const CheckResult& r, const std::string& path);
/// Human-readable table (stdout).
std::string check_table(const CheckResult& r);

// ---- implementation ---------------------------------------------------------------------------

namespace detail {

inline double median(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double d) { return !std::isfinite(d); }), v.end());
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

inline double min_or_nan(const std::vector<double>& v) {
  double r = std::numeric_limits<double>::infinity();
  for (double d : v) {
    if (!std::isfinite(d)) return std::numeric_limits<double>::quiet_NaN();
    r = std::min(r, d);
  }
  return v.empty() ? std::numeric_limits<double>::quiet_NaN() : r;
}

/// Least-squares slope b of log10 y = a + b log10 d over the points with use[k]; NaN with fewer
/// than `min_points` points. rms: residual in decades.
struct LogLogFit {
  double slope = std::numeric_limits<double>::quiet_NaN();
  double rms = std::numeric_limits<double>::quiet_NaN();
  int points = 0;
};
inline LogLogFit loglog_fit(const std::vector<double>& d, const std::vector<double>& y, const std::vector<char>& use,
                            int min_points) {
  LogLogFit f;
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t k = 0; k < d.size(); ++k) {
    if (!use[k]) continue;
    const double lx = std::log10(d[k]), ly = std::log10(y[k]);
    sx += lx, sy += ly, sxx += lx * lx, sxy += lx * ly;
    ++f.points;
  }
  if (f.points < min_points) return f;
  const double n = f.points, den = n * sxx - sx * sx;
  if (!(den > 0)) return f;
  f.slope = (n * sxy - sx * sy) / den;
  const double a = (sy - f.slope * sx) / n;
  double ss = 0;
  for (std::size_t k = 0; k < d.size(); ++k)
    if (use[k]) {
      const double r = std::log10(y[k]) - a - f.slope * std::log10(d[k]);
      ss += r * r;
    }
  f.rms = std::sqrt(ss / n);
  return f;
}

/// The approach distances path_max, …, path_min (path_per_decade per decade).
inline std::vector<double> path_distances(const CheckOptions& o) {
  const int steps = static_cast<int>(std::lround(std::log10(o.path_max / o.path_min) * o.path_per_decade));
  std::vector<double> d;
  for (int k = 0; k <= steps; ++k) d.push_back(o.path_max * std::pow(10.0, -static_cast<double>(k) / o.path_per_decade));
  return d;
}

/// What one soundness sample measured (check.hpp, run_check).
struct SampleMeasure {
  static constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  long draws = 0;
  bool placed = false, on_measured = false, on_refused = false, on_ok = false, on_tol = false, on_strict = false;
  bool off_ok = false, off_refused = false, sound = false;
  double on_sigma = nan, on_ind = 0, off_sigma = nan, order = nan, ap_sigma = nan, ap_cond = nan;
  double p = nan, p_cond = nan, p_u = nan, rms = nan, dmin = nan, dacc = nan, dres = nan;
};

/// The asymptotic window of a fit: among the usable points (use[k]; distances decreasing), those
/// within `decades` of the smallest usable distance — or the kMinFitPoints smallest, if fewer.
inline std::vector<char> tail_window(const std::vector<double>& d, const std::vector<char>& use, double decades) {
  std::vector<char> w(d.size(), 0);
  double dmin = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < d.size(); ++k)
    if (use[k]) dmin = std::min(dmin, d[k]);
  if (!std::isfinite(dmin)) return w;
  int n = 0;
  for (std::size_t k = 0; k < d.size(); ++k)
    if (use[k] && d[k] <= dmin * std::pow(10.0, decades) * (1 + 1e-9)) w[k] = 1, ++n;
  // Too few in the window: extend it towards larger distances.
  for (std::size_t k = d.size(); k-- > 0 && n < CheckOptions::kMinFitPoints;)
    if (use[k] && !w[k]) w[k] = 1, ++n;
  return w;
}

/// One approach of a condition from the state s on it: the coordinate `pert` moved by each
/// distance d of the path. At each d the evaluator is asked twice, at d and d·(1 + kResolveStep);
/// a value counts as *resolved* when the two agree to kResolveTol decades (a power law with
/// p ≤ 5 changes by < 0.022 decades; roundoff — e.g. the jet cancellations in B next to
/// q·Rn3 = 0, where ū ∝ 1/d — makes σ_min collapse sporadically by many decades and is caught).
/// σ_rel ∝ d^p, κ_rel ∝ d^(−p_cond), |u| ∝ d^(−p_u) are fitted by least squares in log–log over
/// the resolved points of the asymptotic window (the smallest fit_decades decades of them); σ_rel
/// only where it exceeds 10·floor (the σ_rel measured on the condition: its roundoff).
struct Approach {
  static constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> sigma, cond, input;  ///< per distance (NaN: not evaluable)
  std::vector<char> resolved;              ///< per distance: σ_rel resolved (used for the fit if in the window)
  double p = nan, p_cond = nan, p_u = nan, rms = nan;
  int points = 0;             ///< distances in the σ fit
  double min_distance = nan;  ///< smallest evaluable distance (D° formed, σ_rel finite)
  double min_resolved = nan;  ///< smallest distance with σ_rel resolved (and above the floor)
  double min_accepted = nan;  ///< smallest distance where the evaluator accepts D° (status regular)
};
template <typename Model, int N>
Approach approach(const Probe<Model, N>& P, const typename Probe<Model, N>::State& s, const Coordinate& pert,
                  const std::vector<double>& dist, double floor, double fit_decades = CheckOptions{}.fit_decades) {
  const std::size_t K = dist.size();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Approach a;
  a.sigma.assign(K, nan);
  a.cond.assign(K, nan);
  a.input.assign(K, nan);
  a.resolved.assign(K, 0);
  std::vector<char> use_c(K, 0), use_u(K, 0);
  auto at = [&](double d) {
    auto t = s;
    P.set(t, pert, P.get(s, pert) + d);
    return P.evaluate(t);
  };
  auto agree = [](double x, double y) {
    return std::isfinite(x) && std::isfinite(y) && x > 0 && y > 0 &&
           std::abs(std::log10(y / x)) <= CheckOptions::kResolveTol;
  };
  for (std::size_t k = 0; k < K; ++k) {
    const auto smp = at(dist[k]);
    const auto nb = at(dist[k] * (1 + CheckOptions::kResolveStep));
    const double unorm = smp.u.norm();
    if (std::isfinite(unorm) && unorm > 0) a.input[k] = unorm, use_u[k] = agree(unorm, nb.u.norm());
    // Evaluable: the evaluator formed D° and σ_rel is finite — also where it calls D° singular
    // to working precision (σ_min/σ_max of the *unscaled* D° < 1e−13, e.g. next to a pole in
    // another column): such points are ill-conditioned, not unmeasured; whether the value is
    // resolved is tested above. Accepted: the QSF itself would run there.
    if (!smp.formed || !std::isfinite(smp.sigma)) continue;
    a.sigma[k] = smp.sigma;
    a.cond[k] = smp.cond;
    a.min_distance = dist[k];  // distances decrease along the path
    if (smp.status == kRegular) a.min_accepted = dist[k];
    if (nb.formed) {
      a.resolved[k] = agree(smp.sigma, nb.sigma) && smp.sigma > 10 * floor;
      use_c[k] = agree(smp.cond, nb.cond);
    }
    if (a.resolved[k]) a.min_resolved = dist[k];
  }
  const auto fs = loglog_fit(dist, a.sigma, tail_window(dist, a.resolved, fit_decades), CheckOptions::kMinFitPoints);
  a.p = fs.slope;
  a.rms = fs.rms;
  a.points = fs.points;
  a.p_cond = -loglog_fit(dist, a.cond, tail_window(dist, use_c, fit_decades), CheckOptions::kMinFitPoints).slope;
  a.p_u = -loglog_fit(dist, a.input, tail_window(dist, use_u, fit_decades), CheckOptions::kMinFitPoints).slope;
  return a;
}

/// The coordinate of the comma-separated list `names` that moves indicator c most at s (a step of
/// 1e−6): the approach then crosses the condition instead of sliding along it (e.g. φ is tangent to
/// q·Rn3 = 0 where ∂(Rn3)/∂φ ⊥ q; θ is not, there).
template <typename Model, int N>
const Coordinate& choose_perturbation(const Probe<Model, N>& P, const typename Probe<Model, N>::State& s, int c,
                                      const std::string& names) {
  const Coordinate* best = nullptr;
  double best_rate = -1;
  double ind0[Probe<Model, N>::kMaxConditions], ind1[Probe<Model, N>::kMaxConditions];
  P.indicators(s, ind0);
  std::size_t start = 0;
  while (start <= names.size()) {
    const std::size_t comma = std::min(names.find(',', start), names.size());
    const Coordinate& co = P.find(names.substr(start, comma - start));
    auto t = s;
    P.set(t, co, P.get(s, co) + 1e-6);
    P.indicators(t, ind1);
    const double rate = std::abs(ind1[c] - ind0[c]);
    if (!best || (std::isfinite(rate) && rate > best_rate)) best = &co, best_rate = std::isfinite(rate) ? rate : -1;
    start = comma + 1;
  }
  return *best;
}

/// splitmix64 of (seed, stream, index): a well-mixed 64-bit seed per start.
inline std::uint64_t mix_seed(std::uint64_t seed, std::uint64_t stream, std::uint64_t index) {
  std::uint64_t z = seed * 0x9E3779B97F4A7C15ull + stream * 0xBF58476D1CE4E5B9ull + index * 0x94D049BB133111EBull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

/// The search problem shared by soundness sampling and the optimizer.
template <typename Model, int N>
struct Problem {
  using ProbeT = Probe<Model, N>;
  using State = typename ProbeT::State;
  const ProbeT* P = nullptr;
  State base;                   ///< reference + --set pins
  std::vector<Pin> pins;        ///< box coordinates, ordered by kind
  std::vector<int> slot;        ///< pins[k] ← z[slot[k]]
  std::vector<Range> box;       ///< per z component
  std::vector<int> known;       ///< condition indices used
  std::vector<double> eps;      ///< per known condition

  State state(const double* z) const {
    std::vector<Pin> p = pins;
    for (std::size_t k = 0; k < p.size(); ++k) p[k].value = z[slot[k]];
    State s = base;
    P->apply(s, p);
    return s;
  }
  std::vector<double> random_point(std::mt19937_64& rng) const {
    std::vector<double> z(box.size());
    for (std::size_t i = 0; i < box.size(); ++i) z[i] = std::uniform_real_distribution<double>(box[i].lo, box[i].hi)(rng);
    return z;
  }
  /// min over known c ≠ skip of |ind_c| / ε_c (≥ 1: feasible); ind from a sample or indicators().
  double feasibility(const double* ind, int skip = -1) const {
    double r = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < known.size(); ++k) {
      if (known[k] == skip) continue;
      const double v = std::abs(ind[known[k]]);
      r = std::min(r, std::isnan(v) ? 0.0 : v / eps[k]);
    }
    return r;
  }
};

/// Per-start state of the optimizer callbacks.
template <typename Model, int N>
struct StartContext {
  const Problem<Model, N>* pb = nullptr;
  long evals = 0;
  double best = std::numeric_limits<double>::infinity();
  std::vector<double> best_z;
  bool feasible = false;
};

template <typename Model, int N>
double objective(unsigned d, const double* z, double* grad, void* data) {
  (void)grad;
  auto* c = static_cast<StartContext<Model, N>*>(data);
  ++c->evals;
  const auto s = c->pb->state(z);
  const auto smp = c->pb->P->evaluate(s);
  if (smp.status == kChart || smp.status == kError) return 10.0;
  const double sigma = smp.sigma;
  if (c->pb->feasibility(smp.ind.data()) >= 1.0 && sigma < c->best) {
    c->best = sigma;
    c->best_z.assign(z, z + d);
    c->feasible = true;
  }
  return std::log10(std::max(sigma, 1e-300));
}

template <typename Model, int N>
void constraints(unsigned nc, double* result, unsigned d, const double* z, double* grad, void* data) {
  (void)d;
  (void)grad;
  auto* c = static_cast<StartContext<Model, N>*>(data);
  double ind[Probe<Model, N>::kMaxConditions];
  c->pb->P->indicators(c->pb->state(z), ind);
  for (unsigned k = 0; k < nc; ++k) {
    const double v = std::abs(ind[c->pb->known[k]]);
    result[k] = std::isnan(v) ? 1.0 : c->pb->eps[k] - std::min(v, 1e6);
  }
}

template <typename Model, int N>
void run_nlopt(nlopt::algorithm alg, const Problem<Model, N>& pb, StartContext<Model, N>& ctx, std::vector<double>& z,
               int maxeval, int population) {
  const unsigned d = static_cast<unsigned>(pb.box.size());
  nlopt::opt o(alg, d);
  std::vector<double> lo(d), hi(d), step(d);
  for (unsigned i = 0; i < d; ++i) {
    lo[i] = pb.box[i].lo;
    hi[i] = pb.box[i].hi;
    step[i] = 0.02 * (hi[i] - lo[i]);
  }
  o.set_lower_bounds(lo);
  o.set_upper_bounds(hi);
  o.set_min_objective(objective<Model, N>, &ctx);
  o.add_inequality_mconstraint(constraints<Model, N>, &ctx, std::vector<double>(pb.known.size(), 0.0));
  o.set_maxeval(maxeval);
  if (alg == nlopt::GN_ISRES) o.set_population(static_cast<unsigned>(population));
  if (alg == nlopt::LN_COBYLA) {
    o.set_initial_step(step);
    o.set_xtol_rel(1e-12);
  }
  for (unsigned i = 0; i < d; ++i) z[i] = std::clamp(z[i], lo[i], hi[i]);
  double f = 0;
  try {
    o.optimize(z, f);
  } catch (const nlopt::roundoff_limited&) {
  } catch (const nlopt::forced_stop&) {
  } catch (const std::runtime_error&) {  // NLopt "failure" (e.g. a degenerate COBYLA simplex)
  }
}

/// The option values run_check needs (exit 2 naming the option otherwise).
inline void check_options(const CheckOptions& opt) {
  if (opt.samples < 1) throw InputError("--samples must be ≥ 1");
  if (opt.starts < 1) throw InputError("--starts must be ≥ 1");
  if (opt.global_evals < 1 || opt.local_evals < 1) throw InputError("--global-evals and --local-evals must be ≥ 1");
  if (!(opt.eps_scale > 0)) throw InputError("--eps-scale must be positive");
  if (opt.population < 2) throw InputError("--population must be ≥ 2");
  if (!(opt.path_max > opt.path_min && opt.path_min > 0) || opt.path_per_decade < 1 ||
      std::log10(opt.path_max / opt.path_min) * opt.path_per_decade < CheckOptions::kMinFitPoints - 1)
    throw InputError("soundness path: need path_max > path_min > 0 spanning at least " +
                     std::to_string(CheckOptions::kMinFitPoints) + " distances");
}

/// The conditions the check uses (all, or the thesis's, minus --omit), with their ε.
template <typename Model, int N>
void select_conditions(const Probe<Model, N>& P, const CheckOptions& opt, Problem<Model, N>& pb, CheckResult& res) {
  const auto& conds = P.conditions();
  for (const auto& o : opt.omit)
    if (P.condition_index(o) < 0) throw InputError("omit: no known condition '" + o + "'");
  for (std::size_t c = 0; c < conds.size(); ++c) {
    if (opt.thesis_only && !conds[c].thesis) continue;
    if (std::find(opt.omit.begin(), opt.omit.end(), conds[c].name) != opt.omit.end()) continue;
    pb.known.push_back(static_cast<int>(c));
    pb.eps.push_back(conds[c].eps * opt.eps_scale);
    res.known.push_back(conds[c].name);
    res.eps.push_back(conds[c].eps * opt.eps_scale);
  }
}

/// The searched coordinates: the model's default box (coordinates that exist for this
/// structure) with the user's --box entries replacing default ones they clash with; --set
/// coordinates are pinned in pb.base and not searched.
template <typename Model, int N>
std::vector<std::pair<const Coordinate*, Range>> search_box(const Probe<Model, N>& P, const CheckOptions& opt,
                                                            Problem<Model, N>& pb) {
  std::vector<Pin> fixed;
  std::vector<std::string> what;
  for (const auto& [name, v] : opt.set) fixed.push_back({&P.find(name), v}), what.push_back("--set");
  pb.base = P.reference();
  P.apply(pb.base, Probe<Model, N>::order_pins(fixed));
  std::vector<std::pair<const Coordinate*, Range>> user, box;
  for (const auto& [name, r] : opt.box) {
    const Coordinate* c = &P.find(name);
    if (!(r.lo < r.hi)) throw InputError("--box " + name + ": the box has no interior (need LO < HI)");
    for (const auto& p : fixed)
      if (p.coord == c) throw InputError("--box " + name + " and --set " + name + ": give only one of them");
    for (const auto& u : user)
      if (u.first == c) throw InputError("--box " + name + " given twice");
    user.push_back({c, r});
  }
  auto clashes = [&](const Coordinate* a, const Coordinate* b) {
    try {
      P.validate_pins({{a, 0}, {b, 0}}, {"", ""});
      return false;
    } catch (const InputError&) {
      return true;
    }
  };
  for (const auto& [name, r] : ModelTraits<Model>::default_box()) {
    const Coordinate* c = nullptr;
    try {
      c = &P.find(name);
    } catch (const InputError&) {
      continue;  // e.g. v1 derivatives this structure does not have
    }
    bool drop = false;
    for (const auto& u : user) drop = drop || clashes(c, u.first);
    for (const auto& p : fixed) drop = drop || clashes(c, p.coord);
    if (!drop) box.push_back({c, r});
  }
  for (const auto& u : user) box.push_back(u);
  for (const auto& b : box) fixed.push_back({b.first, 0}), what.push_back("--box");
  P.validate_pins(fixed, what);
  if (box.empty()) throw InputError("check: the search box is empty");
  return box;
}

/// pb.box and pb.pins from the box: pins in application order (states, v1, inputs), each
/// remembering its z component.
template <typename Model, int N>
void set_box(Problem<Model, N>& pb, const std::vector<std::pair<const Coordinate*, Range>>& box, CheckResult& res) {
  for (const auto& [c, r] : box) res.box_names.push_back(c->name), res.box.push_back(r), pb.box.push_back(r);
  std::vector<std::size_t> order(box.size());
  for (std::size_t i = 0; i < box.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return box[a].first->kind < box[b].first->kind; });
  for (std::size_t i : order) {
    pb.pins.push_back({box[i].first, 0.0});
    pb.slot.push_back(static_cast<int>(i));
  }
}

/// A random feasible state on condition c (the other known conditions at least ε away), placed
/// by the trait; nullopt after 20 000 draws.
template <typename Model, int N>
std::optional<typename Probe<Model, N>::State> place_sample(const Problem<Model, N>& pb, int c, bool rank,
                                                            std::mt19937_64& rng, long& draws) {
  const auto& P = *pb.P;
  const ConditionSpec& cs = P.conditions()[static_cast<std::size_t>(c)];
  for (int tries = 0; tries < 20000; ++tries) {
    ++draws;
    const auto z = pb.random_point(rng);
    auto s = pb.state(z.data());
    ModelTraits<Model>::place_on(P, cs.name, s, rng);
    double ind[Probe<Model, N>::kMaxConditions];
    P.indicators(s, ind);
    if (pb.feasibility(ind, c) >= 1.0 && !(rank && P.model().chart_violation(s.x))) return s;
  }
  return std::nullopt;
}

/// One soundness sample of condition c: on the condition, δ off it, and the approach path
/// (whose σ_rel and cond are written to path_sigma / path_cond, K values each).
template <typename Model, int N>
SampleMeasure measure_sample(const Problem<Model, N>& pb, int c, const CheckOptions& opt, const std::vector<double>& dist,
                             std::size_t index, double* path_sigma, double* path_cond) {
  const auto& P = *pb.P;
  const ConditionSpec& cs = P.conditions()[static_cast<std::size_t>(c)];
  const bool rank = cs.kind == ConditionKind::rank;
  SampleMeasure me;
  std::mt19937_64 rng(mix_seed(opt.seed, 1000 + static_cast<std::uint64_t>(c), index));
  const auto placed = place_sample(pb, c, rank, rng, me.draws);
  me.placed = placed.has_value();
  if (!placed) return me;
  const auto& s = *placed;
  const Coordinate& pert = choose_perturbation(P, s, c, cs.perturb);
  // Exactly on the condition: measured when the evaluator forms D°, otherwise "refused".
  const auto on = P.evaluate(s);
  me.on_ind = std::abs(on.ind[static_cast<std::size_t>(c)]);
  me.on_measured = on.formed;
  me.on_refused = !on.formed;
  if (on.formed) me.on_sigma = on.sigma;
  me.on_tol = me.on_measured && me.on_sigma <= opt.on_tol;
  me.on_ok = rank ? (me.on_refused || me.on_tol) : on.status == kChart;
  me.on_strict = rank && me.on_measured && me.on_sigma <= CheckOptions::kStrictOnTol;
  auto moved = [&](double d) {
    auto t = s;
    P.set(t, pert, P.get(s, pert) + d);
    return P.evaluate(t);
  };
  const auto off = moved(opt.delta);
  me.off_sigma = off.formed ? off.sigma : SampleMeasure::nan;
  me.off_ok = off.formed && (off.status == kRegular || off.status == kSingular) && off.sigma > opt.off_tol;
  me.off_refused = off.status == kSingular;
  const auto off10 = moved(opt.delta / 10);
  if (off.formed && off10.formed) me.order = std::log10(off.sigma / off10.sigma);
  const auto ap = moved(1e-6);
  if (ap.formed) me.ap_sigma = ap.sigma, me.ap_cond = ap.cond;
  const double floor = me.on_measured && me.on_sigma <= opt.on_tol ? me.on_sigma : 0.0;
  const auto path = approach(P, s, pert, dist, floor, opt.fit_decades);
  std::copy(path.sigma.begin(), path.sigma.end(), path_sigma);
  std::copy(path.cond.begin(), path.cond.end(), path_cond);
  me.p = path.p, me.rms = path.rms, me.p_cond = path.p_cond, me.p_u = path.p_u;
  me.dmin = path.min_distance, me.dacc = path.min_accepted, me.dres = path.min_resolved;
  const bool drops = me.p >= opt.exponent_min, pole = me.p_cond >= opt.exponent_min;
  me.sound = me.on_ok && me.off_ok && (rank ? drops : (drops || pole));
  return me;
}

/// The largest of v (NaN if any is NaN) and the smallest finite one (NaN if none).
inline void worst_and_best(const std::vector<double>& v, double& worst_out, double& best_out) {
  double worst = 0, best = std::numeric_limits<double>::infinity();
  bool all = true;
  for (double d : v) {
    if (std::isnan(d)) all = false;
    else worst = std::max(worst, d), best = std::min(best, d);
  }
  worst_out = all && !v.empty() ? worst : SampleMeasure::nan;
  best_out = std::isfinite(best) ? best : SampleMeasure::nan;
}

/// The row's counts and statistics from the samples, in sample order (independent of threads).
inline void reduce_samples(const std::vector<SampleMeasure>& ms, bool rank, const CheckOptions& opt, SoundnessRow& row) {
  std::vector<double> order, ap_sigma, ap_cond, p, pc, pu, rms, dmin, dacc, dres;
  for (const auto& me : ms) {
    row.draws += me.draws;
    row.placed += me.placed;
    row.on_singular += rank ? me.on_tol : me.on_ok;
    row.on_strict += me.on_strict;
    row.on_measured += me.on_measured;
    row.on_refused += me.on_refused;
    row.off_regular += me.off_ok;
    row.off_refused += me.off_refused;
    row.sound_samples += me.sound;
    row.fitted += std::isfinite(me.p);
    if (me.on_measured && std::isfinite(me.on_sigma))
      row.on_max = std::isnan(row.on_max) ? me.on_sigma : std::max(row.on_max, me.on_sigma);
    row.on_indicator = std::max(row.on_indicator, me.on_ind);
    if (std::isfinite(me.off_sigma)) row.off_min = std::min(row.off_min, me.off_sigma);
    order.push_back(me.order), ap_sigma.push_back(me.ap_sigma), ap_cond.push_back(me.ap_cond);
    p.push_back(me.p), pc.push_back(me.p_cond), pu.push_back(me.p_u), rms.push_back(me.rms);
    dmin.push_back(me.dmin), dacc.push_back(me.dacc), dres.push_back(me.dres);
  }
  row.sample_exponent = p;
  row.sample_cond_exponent = pc;
  row.sample_input_exponent = pu;
  row.sample_min_distance = dmin;
  row.order = median(order);
  row.approach_sigma = median(ap_sigma);
  row.approach_cond = median(ap_cond);
  row.exponent = median(p);
  row.exponent_min = min_or_nan(p);
  row.cond_exponent = median(pc);
  row.cond_exponent_min = min_or_nan(pc);
  row.input_exponent = median(pu);
  row.fit_rms = median(rms);
  double acc_best = SampleMeasure::nan, res_best = SampleMeasure::nan;
  worst_and_best(dmin, row.min_distance, row.min_distance_best);
  worst_and_best(dacc, row.min_accepted, acc_best);
  worst_and_best(dres, row.min_resolved, res_best);
  row.statement = row.exponent >= opt.exponent_min ? "rank drop" : row.cond_exponent >= opt.exponent_min ? "pole" : "regular";
  row.pass = row.sound_samples == row.samples;
}

/// The row's one-line verdict: sound samples, exponents, path, on/off the condition.
inline std::string soundness_detail(const SoundnessRow& row, bool rank, const CheckOptions& opt) {
  char buf[700];
  const auto more = [&](int len) { return sizeof buf - static_cast<std::size_t>(len); };
  // A number no sample produced (no fit, no distance reached) is said so, never printed as nan/inf.
  const auto num = [](double d, const char* fmt) {
    char t[32];
    if (std::isfinite(d)) std::snprintf(t, sizeof t, fmt, d);
    else std::snprintf(t, sizeof t, "none");
    return std::string(t);
  };
  const auto dist = [&](double d) { return num(d, "%.1e"); };
  int len = std::snprintf(buf, sizeof buf, "%d/%d sound; %s: p median %s min %s", row.sound_samples, row.samples,
                          rank ? "sigma_rel ~ d^p" : "sigma_rel ~ d^p, cond_rel ~ d^-q", num(row.exponent, "%.2f").c_str(),
                          num(row.exponent_min, "%.2f").c_str());
  if (!rank)
    len += std::snprintf(buf + len, more(len), ", q median %s min %s", num(row.cond_exponent, "%.2f").c_str(),
                         num(row.cond_exponent_min, "%.2f").c_str());
  len += std::snprintf(buf + len, more(len), " (%d fitted; d %.0e..%.0e: evaluable to %s, resolved to %s, QSF accepts to %s) -> %s",
                       row.fitted, opt.path_max, opt.path_min, dist(row.min_distance).c_str(), dist(row.min_resolved).c_str(),
                       dist(row.min_accepted).c_str(), row.statement.c_str());
  if (rank && row.statement == "pole") len += std::snprintf(buf + len, more(len), " of D°, not a rank drop");
  if (!rank && row.statement == "regular") len += std::snprintf(buf + len, more(len), " (chart boundary only)");
  if (rank) {
    len += std::snprintf(buf + len, more(len), "; on: ");
    if (row.on_refused > 0)
      len += std::snprintf(buf + len, more(len), "%d refused on the condition (D~_p singular)%s", row.on_refused,
                           row.on_measured > 0 ? ", " : "");
    if (row.on_measured > 0)
      len += std::snprintf(buf + len, more(len), "%d measured, %d <= %.0e (%d <= 1e-10; max %s)", row.on_measured,
                           row.on_singular, opt.on_tol, row.on_strict, num(row.on_max, "%.2e").c_str());
  } else {
    len += std::snprintf(buf + len, more(len), "; on: %d/%d refused (outside the chart)", row.on_refused, row.samples);
  }
  len += std::snprintf(buf + len, more(len), "; %d/%d regular at %.0e (min %s)", row.off_regular, row.samples, opt.delta,
                       num(row.off_min, "%.2e").c_str());
  if (row.off_refused > 0)
    len += std::snprintf(buf + len, more(len), "; %d of those the evaluator rejects as ill-conditioned (cond > 1e13)",
                         row.off_refused);
  if (row.placed < row.samples)
    std::snprintf(buf + len, more(len), "; only %d/%d samples could be placed", row.placed, row.samples);
  return buf;
}

/// Soundness of condition c: opt.samples samples (in parallel), reduced into one row.
template <typename Model, int N>
SoundnessRow soundness_row(const Problem<Model, N>& pb, int c, const CheckOptions& opt, const std::vector<double>& dist) {
  const ConditionSpec& cs = pb.P->conditions()[static_cast<std::size_t>(c)];
  const bool rank = cs.kind == ConditionKind::rank;
  SoundnessRow row;
  row.name = cs.name;
  row.kind = rank ? "rank" : "chart";
  row.source = cs.source;
  row.thesis = cs.thesis;
  row.samples = opt.samples;
  row.distance = dist;
  for (std::size_t st = 0, cm = 0; st <= cs.perturb.size(); st = cm + 1) {  // every name must exist
    cm = std::min(cs.perturb.find(',', st), cs.perturb.size());
    (void)pb.P->find(cs.perturb.substr(st, cm - st));
  }
  const std::size_t ns = static_cast<std::size_t>(opt.samples), K = dist.size();
  std::vector<SampleMeasure> ms(ns);
  row.path_sigma.assign(ns * K, SampleMeasure::nan);
  row.path_cond.assign(ns * K, SampleMeasure::nan);
#pragma omp parallel for schedule(dynamic, 4)
  for (int i = 0; i < opt.samples; ++i) {
    const std::size_t ii = static_cast<std::size_t>(i);
    ms[ii] = measure_sample(pb, c, opt, dist, ii, row.path_sigma.data() + ii * K, row.path_cond.data() + ii * K);
  }
  reduce_samples(ms, rank, opt, row);
  row.detail = soundness_detail(row, rank, opt);
  return row;
}

/// One completeness start s: a global ISRES search, then COBYLA from its best feasible point.
template <typename Model, int N>
StartResult search_start(const Problem<Model, N>& pb, const CheckOptions& opt, const std::vector<std::string>& known, int s) {
  std::mt19937_64 rng(mix_seed(opt.seed, 7, static_cast<std::uint64_t>(s)));
  nlopt::srand(static_cast<unsigned long>(mix_seed(opt.seed, 11, static_cast<std::uint64_t>(s))));
  StartContext<Model, N> ctx;
  ctx.pb = &pb;
  std::vector<double> z = pb.random_point(rng);
  run_nlopt(nlopt::GN_ISRES, pb, ctx, z, opt.global_evals, opt.population);
  if (ctx.feasible) z = ctx.best_z;
  run_nlopt(nlopt::LN_COBYLA, pb, ctx, z, opt.local_evals, opt.population);
  StartResult r;
  r.evals = ctx.evals;
  r.feasible = ctx.feasible;
  r.sigma = ctx.best;
  r.z = ctx.feasible ? ctx.best_z : std::vector<double>(pb.box.size(), SampleMeasure::nan);
  if (!ctx.feasible) return r;
  double ind[Probe<Model, N>::kMaxConditions];
  pb.P->indicators(pb.state(r.z.data()), ind);
  r.closest_ratio = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < pb.known.size(); ++k) {
    const double ratio = std::abs(ind[pb.known[k]]) / pb.eps[k];
    if (ratio < r.closest_ratio) r.closest_ratio = ratio, r.closest = known[k];
    if (ratio <= 1.05) r.active.push_back(known[k]);
  }
  return r;
}

/// The best start's point: polished further when it is a candidate (does σ_rel go to zero?), then
/// recorded as the witness with its conditioning and indicators.
template <typename Model, int N>
void confirm_best(const Problem<Model, N>& pb, const CheckOptions& opt, CheckResult& res) {
  std::vector<double> z = res.starts[static_cast<std::size_t>(res.best)].z;
  res.candidate = res.best_sigma <= opt.tol;
  if (res.candidate) {
    StartContext<Model, N> ctx;
    ctx.pb = &pb;
    ctx.best = res.best_sigma;
    ctx.best_z = z;
    ctx.feasible = true;
    run_nlopt(nlopt::LN_COBYLA, pb, ctx, z, 4 * opt.local_evals, opt.population);
    res.evals += ctx.evals;
    res.confirm_sigma = ctx.best;
    res.unlisted = ctx.best <= opt.on_tol;
    z = ctx.best_z;
  }
  const auto w = pb.state(z.data());
  for (const auto& c : pb.P->coordinates()) res.witness.push_back({c.name, pb.P->get(w, c)});
  const auto smp = pb.P->evaluate(w);
  res.witness_cond = smp.cond;
  const auto& conds = pb.P->conditions();
  for (std::size_t c = 0; c < conds.size(); ++c) res.witness_indicators.push_back({conds[c].name, smp.ind[c]});
}

/// Completeness: opt.starts searches (in parallel) for a D° rank drop away from every known
/// condition; the best is confirmed.
template <typename Model, int N>
void completeness(const Problem<Model, N>& pb, const CheckOptions& opt, CheckResult& res) {
  res.starts.assign(static_cast<std::size_t>(opt.starts), {});
  core::Progress progress(opt.progress, std::string("domain check ") + Model::name, opt.starts);
  long finished = 0;
#pragma omp parallel for schedule(dynamic, 1)
  for (int s = 0; s < opt.starts; ++s) {
    res.starts[static_cast<std::size_t>(s)] = search_start(pb, opt, res.known, s);
#pragma omp critical(domain_check_progress)
    {
      ++finished;
      progress.update(static_cast<double>(finished));
    }
  }
  progress.finish();
  for (std::size_t s = 0; s < res.starts.size(); ++s) {
    res.evals += res.starts[s].evals;
    if (res.starts[s].feasible && res.starts[s].sigma < res.best_sigma) {
      res.best_sigma = res.starts[s].sigma;
      res.best = static_cast<int>(s);
    }
  }
  if (res.best >= 0) confirm_best(pb, opt, res);
}

}  // namespace detail

/// `domain check`: soundness of every known condition (a rank drop or pole of D° on it, regular
/// off it) and completeness (no rank drop of D° elsewhere in the box).
template <typename Model, int N>
CheckResult run_check(const Probe<Model, N>& P, const CheckOptions& opt) {
  CheckResult res;
  res.options = opt;
  detail::check_options(opt);
  detail::Problem<Model, N> pb;
  pb.P = &P;
  detail::select_conditions(P, opt, pb, res);
  detail::set_box(pb, detail::search_box(P, opt, pb), res);
  res.threads = 1;
#ifdef _OPENMP
  res.threads = omp_get_max_threads();
#endif
  const auto t0 = std::chrono::steady_clock::now();
  if (opt.soundness) {
    const std::vector<double> dist = detail::path_distances(opt);
    for (int c : pb.known) {
      res.soundness.push_back(detail::soundness_row(pb, c, opt, dist));
      res.soundness_pass = res.soundness_pass && res.soundness.back().pass;
    }
  }
  res.wall_soundness = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto t1 = std::chrono::steady_clock::now();
  if (opt.completeness) detail::completeness(pb, opt, res);
  res.wall_search = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  res.pass = res.soundness_pass && !res.unlisted;
  res.header = make_header(P, "check");
  return res;
}

}  // namespace domain
