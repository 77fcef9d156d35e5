#include "gain_opt/optimizer.hpp"

#include <nlopt.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>

namespace gain_opt {

double violation(const Evaluation& e) {
  double v = 0;
  for (double c : e.constraints) v += std::max(0.0, c);
  return v;
}

bool is_feasible(const Evaluation& e, double tol) {
  if (!e.ok) return false;
  for (double c : e.constraints)
    if (!(c <= tol)) return false;
  return true;
}

namespace {

std::string lower(std::string s) {
  for (auto& ch : s) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return s;
}

std::string canonical_global(const std::string& s) {
  if (s == "isres" || s == "gn_isres") return "isres";
  if (s == "direct" || s == "direct_l" || s == "gn_direct_l") return "direct";
  if (s == "crs" || s == "crs2" || s == "gn_crs2_lm") return "crs";
  if (s == "esch" || s == "gn_esch") return "esch";
  return "";
}
std::string canonical_local(const std::string& s) {
  if (s == "cobyla" || s == "ln_cobyla") return "cobyla";
  if (s == "bobyqa" || s == "ln_bobyqa" || s == "auglag" || s == "auglag+bobyqa") return "bobyqa";
  if (s == "sbplx" || s == "ln_sbplx" || s == "subplex") return "sbplx";
  if (s == "neldermead" || s == "nelder-mead" || s == "ln_neldermead") return "neldermead";
  return "";
}

nlopt::algorithm global_algorithm(const std::string& g) {
  if (g == "isres") return nlopt::GN_ISRES;
  if (g == "direct") return nlopt::GN_DIRECT_L;
  if (g == "crs") return nlopt::GN_CRS2_LM;
  return nlopt::GN_ESCH;
}
nlopt::algorithm local_algorithm(const std::string& l) {
  if (l == "cobyla") return nlopt::LN_COBYLA;
  if (l == "bobyqa") return nlopt::LN_BOBYQA;
  if (l == "sbplx") return nlopt::LN_SBPLX;
  return nlopt::LN_NELDERMEAD;
}

const char* result_name(nlopt::result r) {
  switch (r) {
    case nlopt::SUCCESS: return "SUCCESS";
    case nlopt::STOPVAL_REACHED: return "STOPVAL_REACHED";
    case nlopt::FTOL_REACHED: return "FTOL_REACHED";
    case nlopt::XTOL_REACHED: return "XTOL_REACHED";
    case nlopt::MAXEVAL_REACHED: return "MAXEVAL_REACHED";
    case nlopt::MAXTIME_REACHED: return "MAXTIME_REACHED";
    default: return "FAILURE";
  }
}

/// The evaluation cache, history and budget shared by every stage.
class Session {
 public:
  Session(const EvalFn& f, int dim, int nc, const OptimizerSettings& s) : f_(f), dim_(dim), nc_(nc), s_(s) {}

  /// Evaluate (or look up) the point x; throws nlopt::forced_stop when the budget is spent.
  const HistoryEntry& at(const double* x) {
    std::vector<double> u(x, x + dim_);
    for (auto& v : u) v = std::clamp(std::isfinite(v) ? v : 0.5, 0.0, 1.0);
    auto it = cache_.find(u);
    if (it != cache_.end()) return history_[it->second];
    if (static_cast<int>(history_.size()) >= std::min(s_.max_evals, stage_limit_)) throw nlopt::forced_stop();
    HistoryEntry h;
    h.u = u;
    h.stage = stage_;
    try {
      h.eval = f_(u);
    } catch (const std::exception& e) {
      h.eval = Evaluation{};
      h.eval.ok = false;
      h.eval.note = std::string("evaluation threw: ") + e.what();
    } catch (...) {
      h.eval = Evaluation{};
      h.eval.ok = false;
      h.eval.note = "evaluation threw an unknown exception";
    }
    sanitize(h.eval);
    h.violation = violation(h.eval);
    h.feasible = is_feasible(h.eval, s_.feasibility_tol);
    history_.push_back(std::move(h));
    cache_.emplace(u, static_cast<int>(history_.size()) - 1);
    return history_.back();
  }

  int best_index() const {
    int best = -1;
    for (int i = 0; i < static_cast<int>(history_.size()); ++i) {
      const HistoryEntry& h = history_[i];
      if (best < 0) {
        best = i;
        continue;
      }
      const HistoryEntry& b = history_[best];
      if (h.feasible != b.feasible) {
        if (h.feasible) best = i;
      } else if (h.feasible) {
        if (h.eval.objective < b.eval.objective) best = i;
      } else if (h.violation < b.violation || (h.violation == b.violation && h.eval.objective < b.eval.objective)) {
        best = i;
      }
    }
    return best;
  }

  int evals() const { return static_cast<int>(history_.size()); }
  /// A new stage, allowed to evaluate new points while fewer than `limit` exist in total.
  void set_stage(std::string s, int limit) {
    stage_ = std::move(s);
    stage_limit_ = limit;
  }
  std::vector<HistoryEntry>& history() { return history_; }
  int dim() const { return dim_; }
  int nc() const { return nc_; }
  const OptimizerSettings& settings() const { return s_; }

 private:
  void sanitize(Evaluation& e) const {
    if (static_cast<int>(e.constraints.size()) != nc_) {
      if (e.ok) e.note = "evaluation returned " + std::to_string(e.constraints.size()) + " constraints, expected " +
                         std::to_string(nc_);
      e.ok = false;
    }
    if (!std::isfinite(e.objective)) e.ok = false;
    for (double c : e.constraints)
      if (!std::isfinite(c)) e.ok = false;
    if (!e.ok) {
      if (!std::isfinite(e.objective) || e.objective < s_.failure_objective) e.objective = s_.failure_objective;
      e.constraints.resize(nc_);
      for (double& c : e.constraints)
        if (!std::isfinite(c) || c < s_.failure_constraint) c = s_.failure_constraint;
    }
  }

  const EvalFn& f_;
  int dim_, nc_;
  const OptimizerSettings& s_;
  std::string stage_ = "start";
  int stage_limit_ = std::numeric_limits<int>::max();
  std::map<std::vector<double>, int> cache_;
  std::vector<HistoryEntry> history_;
};

struct CallbackData {
  Session* session;
  bool penalized;  ///< objective + penalty·violation (bound-only algorithms)
};

double objective_cb(const std::vector<double>& x, std::vector<double>& /*grad*/, void* data) {
  auto* d = static_cast<CallbackData*>(data);
  const HistoryEntry& h = d->session->at(x.data());
  return d->penalized ? h.eval.objective + d->session->settings().penalty * h.violation : h.eval.objective;
}

void constraints_cb(unsigned m, double* result, unsigned /*n*/, const double* x, double* /*grad*/, void* data) {
  auto* d = static_cast<CallbackData*>(data);
  const HistoryEntry& h = d->session->at(x);
  for (unsigned k = 0; k < m; ++k) result[k] = h.eval.constraints[k];
}

/// Run one NLopt optimizer until it stops or the budget is spent; returns a message.
std::string run_stage(nlopt::opt& opt, Session& S, std::vector<double> x, const std::string& label) {
  const int before = S.evals();
  std::string why;
  try {
    double f = 0;
    why = result_name(opt.optimize(x, f));
  } catch (const nlopt::forced_stop&) {
    why = "evaluation budget spent";
  } catch (const nlopt::roundoff_limited&) {
    why = "ROUNDOFF_LIMITED";
  } catch (const std::exception& e) {
    why = std::string("stopped: ") + e.what();
  }
  return label + " " + opt.get_algorithm_name() + ": " + why + " after " + std::to_string(S.evals() - before) +
         " evaluations";
}

}  // namespace

AlgorithmChoice parse_algorithm(const std::string& s) {
  const std::string t = lower(s);
  AlgorithmChoice a;
  const auto plus = t.find('+');
  std::vector<std::string> parts;
  if (plus == std::string::npos)
    parts = {t};
  else
    parts = {t.substr(0, plus), t.substr(plus + 1)};
  const std::string known =
      " (known: GLOBAL+LOCAL with GLOBAL isres | direct | crs | esch | none and LOCAL cobyla | bobyqa | sbplx | "
      "neldermead | none, e.g. isres+cobyla; NLopt names like GN_ISRES+LN_COBYLA work too)";
  if (parts.size() == 1) {
    if (!canonical_global(parts[0]).empty())
      a.global = canonical_global(parts[0]);
    else if (!canonical_local(parts[0]).empty())
      a.local = canonical_local(parts[0]);
    else
      throw std::invalid_argument("unknown algorithm '" + s + "'" + known);
    return a;
  }
  if (parts[0] != "none") {
    a.global = canonical_global(parts[0]);
    if (a.global.empty()) throw std::invalid_argument("unknown global algorithm '" + parts[0] + "' in '" + s + "'" + known);
  }
  if (parts[1] != "none") {
    a.local = canonical_local(parts[1]);
    if (a.local.empty()) throw std::invalid_argument("unknown local algorithm '" + parts[1] + "' in '" + s + "'" + known);
  }
  if (a.global.empty() && a.local.empty()) throw std::invalid_argument("algorithm '" + s + "' has no stage" + known);
  return a;
}

namespace {

// Far more NLopt calls than distinct points are allowed; the session's budget stops the stage.
constexpr int kNloptSlack = 1000000;

/// The global stage (its share of the budget, or all of it without a local stage).
std::string global_stage(Session& S, const AlgorithmChoice& alg, int dim, int nc, const OptimizerSettings& s,
                         const std::vector<double>& x0, const std::vector<double>& ctol) {
  const int budget = alg.local.empty() ? s.max_evals : std::max(1, static_cast<int>(std::floor(s.global_fraction * s.max_evals)));
  S.set_stage("global", budget);
  nlopt::srand(s.seed);
  nlopt::opt opt(global_algorithm(alg.global), static_cast<unsigned>(dim));
  opt.set_lower_bounds(std::vector<double>(dim, 0.0));
  opt.set_upper_bounds(std::vector<double>(dim, 1.0));
  const bool native = alg.global == "isres";
  CallbackData cd{&S, !native};
  opt.set_min_objective(objective_cb, &cd);
  if (native && nc > 0) opt.add_inequality_mconstraint(constraints_cb, &cd, ctol);
  // DIRECT counts its own evaluations; stochastic methods may revisit points (cache hits).
  opt.set_maxeval(alg.global == "direct" ? std::max(1, budget - S.evals()) : kNloptSlack);
  if (alg.global != "direct") {
    int pop = s.population;
    if (pop <= 0) pop = std::clamp(budget / 6, 10, 20 * (dim + 1));
    opt.set_population(static_cast<unsigned>(pop));
  }
  opt.set_stopval(-std::numeric_limits<double>::infinity());
  return run_stage(opt, S, x0, "global");
}

/// The local stage from the best point so far: COBYLA with the constraints, or the others inside
/// AUGLAG.
std::string local_stage(Session& S, const AlgorithmChoice& alg, int dim, int nc, const OptimizerSettings& s,
                        const std::vector<double>& ctol) {
  S.set_stage("local", s.max_evals);
  nlopt::srand(s.seed);
  std::vector<double> xs = S.history()[S.best_index()].u;
  const std::vector<double> lb(dim, 0.0), ub(dim, 1.0);
  const std::vector<double> dx(dim, alg.global.empty() ? s.local_step : 0.5 * s.local_step);
  CallbackData cd{&S, false};
  if (alg.local == "cobyla" || nc == 0) {
    nlopt::opt opt(local_algorithm(alg.local), static_cast<unsigned>(dim));
    opt.set_lower_bounds(lb);
    opt.set_upper_bounds(ub);
    opt.set_min_objective(objective_cb, &cd);
    if (nc > 0) opt.add_inequality_mconstraint(constraints_cb, &cd, ctol);
    opt.set_initial_step(dx);
    opt.set_xtol_abs(s.xtol_abs);
    opt.set_maxeval(kNloptSlack);
    return run_stage(opt, S, xs, "local");
  }
  nlopt::opt outer(nlopt::AUGLAG, static_cast<unsigned>(dim));
  nlopt::opt inner(local_algorithm(alg.local), static_cast<unsigned>(dim));
  inner.set_xtol_abs(s.xtol_abs);
  inner.set_ftol_rel(1e-10);
  inner.set_initial_step(dx);
  outer.set_lower_bounds(lb);
  outer.set_upper_bounds(ub);
  outer.set_min_objective(objective_cb, &cd);
  outer.add_inequality_mconstraint(constraints_cb, &cd, ctol);
  outer.set_xtol_abs(s.xtol_abs);
  outer.set_maxeval(kNloptSlack);
  outer.set_local_optimizer(inner);
  return run_stage(outer, S, xs, "local") + " (AUGLAG around " + inner.get_algorithm_name() + ")";
}

}  // namespace

OptimizerResult minimize(const EvalFn& f, int dim, int nc, const OptimizerSettings& s) {
  if (dim < 1) throw std::invalid_argument("minimize: no decision variables (every chain is fixed?)");
  if (nc < 0) throw std::invalid_argument("minimize: negative number of constraints");
  if (s.max_evals < 1) throw std::invalid_argument("minimize: max_evals must be at least 1");
  if (!(s.global_fraction >= 0 && s.global_fraction <= 1))
    throw std::invalid_argument("minimize: global_fraction must lie in [0, 1]");
  const AlgorithmChoice alg = parse_algorithm(s.algorithm);
  std::vector<double> x0 = s.x0.empty() ? std::vector<double>(dim, 0.5) : s.x0;
  if (static_cast<int>(x0.size()) != dim) throw std::invalid_argument("minimize: x0 has the wrong size");
  for (auto& v : x0) v = std::clamp(v, 0.0, 1.0);
  Session S(f, dim, nc, s);
  OptimizerResult R;
  const std::vector<double> ctol(nc, std::max(1e-10, 0.1 * s.feasibility_tol));
  S.at(x0.data());  // the start point is always evaluated first
  if (!alg.global.empty() && S.evals() < s.max_evals) R.stage_messages.push_back(global_stage(S, alg, dim, nc, s, x0, ctol));
  if (!alg.local.empty() && S.evals() < s.max_evals) R.stage_messages.push_back(local_stage(S, alg, dim, nc, s, ctol));
  R.best_index = S.best_index();
  R.history = std::move(S.history());
  const HistoryEntry& b = R.history[R.best_index];
  R.u = b.u;
  R.best = b.eval;
  R.feasible = b.feasible;
  return R;
}

}  // namespace gain_opt
