// domain/check.hpp — `domain check`: are the known singular conditions sound (D° really is
// singular on each, regular just off it), and are they complete (no singularity of D° elsewhere)?
//
// Soundness. For each known condition: `samples` random generalized states, uniform in the search
// box with every *other* known indicator at least its ε, are moved exactly onto the condition
// (ModelTraits::place_on). A rank condition is sound when σ_rel ≤ on_tol there for every sample,
// (default 1e−8; how many also meet 1e−10 is reported, see CheckOptions::on_tol), a chart
// condition when the evaluator refuses every sample (outside the chart); in both cases
// the state moved by δ along the condition's coordinate must be regular with σ_rel > off_tol.
// Also measured: the vanishing order log10(σ_rel(δ)/σ_rel(δ/10)) (1 for a simple zero) and σ_rel,
// κ_rel at distance 1e−6 (a chart condition whose σ_rel stays finite there is a pole of D°, not a
// rank drop).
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
#include "verify/progress.hpp"

#include <nlopt.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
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
  long draws = 0;          ///< random states drawn (rejections included)
  int on_singular = 0;     ///< rank: σ_rel ≤ on_tol; chart: refused by the evaluator
  int on_strict = 0;       ///< rank: … ≤ 1e−10
  int off_regular = 0;     ///< full rank with σ_rel > off_tol at δ
  int off_refused = 0;     ///< … of which the evaluator still calls D° singular to working precision
                           ///< (σ_min/σ_max < 1e−13: ill-conditioned next to a pole, not rank-deficient)
  double on_max = 0;       ///< largest σ_rel on the condition (rank)
  double on_indicator = 0; ///< largest |indicator| after placement (should be ~1e−16)
  double off_min = std::numeric_limits<double>::infinity();  ///< smallest σ_rel at δ
  double order = std::numeric_limits<double>::quiet_NaN();   ///< median vanishing order
  double approach_sigma = std::numeric_limits<double>::quiet_NaN();  ///< median σ_rel at 1e−6
  double approach_cond = std::numeric_limits<double>::quiet_NaN();   ///< median κ_rel at 1e−6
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

}  // namespace detail

template <typename Model, int N>
CheckResult run_check(const Probe<Model, N>& P, const CheckOptions& opt) {
  using ProbeT = Probe<Model, N>;
  using State = typename ProbeT::State;
  CheckResult res;
  res.options = opt;
  if (opt.samples < 1) throw InputError("--samples must be ≥ 1");
  if (opt.starts < 1) throw InputError("--starts must be ≥ 1");
  if (opt.global_evals < 1 || opt.local_evals < 1) throw InputError("--global-evals and --local-evals must be ≥ 1");
  if (!(opt.eps_scale > 0)) throw InputError("--eps-scale must be positive");
  if (opt.population < 2) throw InputError("--population must be ≥ 2");
  const auto& conds = P.conditions();

  detail::Problem<Model, N> pb;
  pb.P = &P;
  for (std::size_t c = 0; c < conds.size(); ++c) {
    if (opt.thesis_only && !conds[c].thesis) continue;
    pb.known.push_back(static_cast<int>(c));
    pb.eps.push_back(conds[c].eps * opt.eps_scale);
    res.known.push_back(conds[c].name);
    res.eps.push_back(conds[c].eps * opt.eps_scale);
  }

  // Fixed pins.
  std::vector<Pin> fixed;
  std::vector<std::string> what;
  for (const auto& [name, v] : opt.set) {
    fixed.push_back({&P.find(name), v});
    what.push_back("--set");
  }
  pb.base = P.reference();
  P.apply(pb.base, ProbeT::order_pins(fixed));

  // Box: the model's default (coordinates that exist for this structure), the user's entries
  // replace default ones they clash with; --set coordinates are not searched.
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
  {
    std::vector<Pin> all = fixed;
    std::vector<std::string> w = what;
    for (const auto& b : box) all.push_back({b.first, 0}), w.push_back("--box");
    P.validate_pins(all, w);
  }
  if (box.empty()) throw InputError("check: the search box is empty");
  for (std::size_t i = 0; i < box.size(); ++i) {
    res.box_names.push_back(box[i].first->name);
    res.box.push_back(box[i].second);
    pb.box.push_back(box[i].second);
  }
  // Box pins in application order (states, v1, inputs), each remembering its z component.
  std::vector<std::size_t> order(box.size());
  for (std::size_t i = 0; i < box.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return box[a].first->kind < box[b].first->kind; });
  for (std::size_t i : order) {
    pb.pins.push_back({box[i].first, 0.0});
    pb.slot.push_back(static_cast<int>(i));
  }

  res.threads = 1;
#ifdef _OPENMP
  res.threads = omp_get_max_threads();
#endif

  // ---- soundness ---------------------------------------------------------------------------
  const auto t0 = std::chrono::steady_clock::now();
  if (opt.soundness) {
    for (std::size_t kk = 0; kk < pb.known.size(); ++kk) {
      const int c = pb.known[kk];
      const ConditionSpec& cs = conds[static_cast<std::size_t>(c)];
      SoundnessRow row;
      row.name = cs.name;
      row.kind = cs.kind == ConditionKind::rank ? "rank" : "chart";
      row.source = cs.source;
      row.thesis = cs.thesis;
      row.samples = opt.samples;
      const Coordinate& pert = P.find(cs.perturb);
      std::vector<double> on_sigma(static_cast<std::size_t>(opt.samples)), on_ind(on_sigma.size()), off_sigma(on_sigma.size()),
          order(on_sigma.size()), ap_sigma(on_sigma.size()), ap_cond(on_sigma.size());
      std::vector<int> on_ok(on_sigma.size()), on_strict(on_sigma.size()), off_ok(on_sigma.size()),
          off_refused(on_sigma.size());
      std::vector<long> draws(on_sigma.size());
#pragma omp parallel for schedule(dynamic, 4)
      for (int i = 0; i < opt.samples; ++i) {
        const std::size_t ii = static_cast<std::size_t>(i);
        std::mt19937_64 rng(detail::mix_seed(opt.seed, 1000 + static_cast<std::uint64_t>(c), ii));
        State s;
        bool found = false;
        for (int tries = 0; tries < 20000 && !found; ++tries) {
          ++draws[ii];
          const auto z = pb.random_point(rng);
          s = pb.state(z.data());
          ModelTraits<Model>::place_on(P, cs.name, s, rng);
          double ind[ProbeT::kMaxConditions];
          P.indicators(s, ind);
          found = pb.feasibility(ind, c) >= 1.0;
          if (found && cs.kind == ConditionKind::rank) found = !P.model().chart_violation(s.x);
        }
        if (!found) {
          on_sigma[ii] = off_sigma[ii] = std::numeric_limits<double>::quiet_NaN();
          continue;
        }
        const auto on = P.evaluate(s);
        on_ind[ii] = std::abs(on.ind[static_cast<std::size_t>(c)]);
        const double on_rel = on.sigma;
        on_sigma[ii] = on_rel;
        on_ok[ii] = cs.kind == ConditionKind::rank ? on_rel <= opt.on_tol : on.status == kChart;
        on_strict[ii] = cs.kind == ConditionKind::rank && on_rel <= CheckOptions::kStrictOnTol;
        auto moved = [&](double d) {
          State t = s;
          P.set(t, pert, P.get(s, pert) + d);
          return P.evaluate(t);
        };
        const auto off = moved(opt.delta);
        off_sigma[ii] = off.sigma;
        off_ok[ii] = (off.status == kRegular || off.status == kSingular) && off.sigma > opt.off_tol;
        off_refused[ii] = off.status == kSingular;
        const auto off10 = moved(opt.delta / 10);
        order[ii] = std::log10(off.sigma / off10.sigma);
        const auto ap = moved(1e-6);
        ap_sigma[ii] = ap.sigma;
        ap_cond[ii] = ap.cond;
      }
      for (std::size_t i = 0; i < on_sigma.size(); ++i) {
        row.draws += draws[i];
        row.on_singular += on_ok[i];
        row.on_strict += on_strict[i];
        row.off_regular += off_ok[i];
        row.off_refused += off_refused[i];
        if (std::isfinite(on_sigma[i])) row.on_max = std::max(row.on_max, on_sigma[i]);
        row.on_indicator = std::max(row.on_indicator, on_ind[i]);
        if (std::isfinite(off_sigma[i])) row.off_min = std::min(row.off_min, off_sigma[i]);
      }
      row.order = detail::median(order);
      row.approach_sigma = detail::median(ap_sigma);
      row.approach_cond = detail::median(ap_cond);
      row.pass = row.on_singular == row.samples && row.off_regular == row.samples;
      char buf[400];
      if (cs.kind == ConditionKind::rank) {
        std::snprintf(buf, sizeof buf,
                      "%d/%d on: sigma_rel <= %.0e (%d <= 1e-10; max %.2e); %d/%d regular at delta %.0e "
                      "(min %.2e); order %.2f",
                      row.on_singular, row.samples, opt.on_tol, row.on_strict, row.on_max, row.off_regular, row.samples,
                      opt.delta, row.off_min, row.order);
      } else {
        std::snprintf(buf, sizeof buf,
                      "%d/%d refused (outside the chart); %d/%d regular at delta %.0e (min %.2e); at 1e-6: sigma_rel %.3g, "
                      "cond_rel %.3g (%s)",
                      row.on_singular, row.samples, row.off_regular, row.samples, opt.delta, row.off_min,
                      row.approach_sigma, row.approach_cond,
                      row.approach_sigma < 1e-4 ? "rank drop" : "pole of D°, no rank drop");
      }
      if (row.off_refused > 0) {
        char more[160];
        std::snprintf(more, sizeof more, "; %d of those the evaluator rejects as ill-conditioned (cond > 1e13)",
                      row.off_refused);
        std::strncat(buf, more, sizeof buf - std::strlen(buf) - 1);
      }
      row.detail = buf;
      res.soundness_pass = res.soundness_pass && row.pass;
      res.soundness.push_back(row);
    }
  }
  res.wall_soundness = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  // ---- completeness -------------------------------------------------------------------------
  const auto t1 = std::chrono::steady_clock::now();
  if (opt.completeness) {
    const std::size_t d = pb.box.size();
    res.starts.assign(static_cast<std::size_t>(opt.starts), {});
    verify::Progress progress(opt.progress, std::string("domain check ") + Model::name, opt.starts);
    long finished = 0;
#pragma omp parallel for schedule(dynamic, 1)
    for (int s = 0; s < opt.starts; ++s) {
      std::mt19937_64 rng(detail::mix_seed(opt.seed, 7, static_cast<std::uint64_t>(s)));
      nlopt::srand(static_cast<unsigned long>(detail::mix_seed(opt.seed, 11, static_cast<std::uint64_t>(s))));
      detail::StartContext<Model, N> ctx;
      ctx.pb = &pb;
      std::vector<double> z = pb.random_point(rng);
      detail::run_nlopt(nlopt::GN_ISRES, pb, ctx, z, opt.global_evals, opt.population);
      if (ctx.feasible) z = ctx.best_z;
      detail::run_nlopt(nlopt::LN_COBYLA, pb, ctx, z, opt.local_evals, opt.population);
      StartResult& r = res.starts[static_cast<std::size_t>(s)];
      r.evals = ctx.evals;
      r.feasible = ctx.feasible;
      r.sigma = ctx.best;
      r.z = ctx.feasible ? ctx.best_z : std::vector<double>(d, std::numeric_limits<double>::quiet_NaN());
      if (ctx.feasible) {
        double ind[ProbeT::kMaxConditions];
        P.indicators(pb.state(r.z.data()), ind);
        r.closest_ratio = std::numeric_limits<double>::infinity();
        for (std::size_t k = 0; k < pb.known.size(); ++k) {
          const double ratio = std::abs(ind[pb.known[k]]) / pb.eps[k];
          if (ratio < r.closest_ratio) r.closest_ratio = ratio, r.closest = res.known[k];
          if (ratio <= 1.05) r.active.push_back(res.known[k]);
        }
      }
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
    if (res.best >= 0) {
      std::vector<double> z = res.starts[static_cast<std::size_t>(res.best)].z;
      res.candidate = res.best_sigma <= opt.tol;
      if (res.candidate) {  // polish the witness further: does σ_rel go to zero?
        detail::StartContext<Model, N> ctx;
        ctx.pb = &pb;
        ctx.best = res.best_sigma;
        ctx.best_z = z;
        ctx.feasible = true;
        detail::run_nlopt(nlopt::LN_COBYLA, pb, ctx, z, 4 * opt.local_evals, opt.population);
        res.evals += ctx.evals;
        res.confirm_sigma = ctx.best;
        res.unlisted = ctx.best <= opt.on_tol;
        z = ctx.best_z;
      }
      const State w = pb.state(z.data());
      for (const auto& c : P.coordinates()) res.witness.push_back({c.name, P.get(w, c)});
      const auto smp = P.evaluate(w);
      res.witness_cond = smp.cond;
      for (std::size_t c = 0; c < conds.size(); ++c) res.witness_indicators.push_back({conds[c].name, smp.ind[c]});
    }
  }
  res.wall_search = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  res.pass = res.soundness_pass && !res.unlisted;

  res.header = make_header(P, "check");
  return res;
}

}  // namespace domain
