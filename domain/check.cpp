#include "domain/check.hpp"

#include "verify/h5io.hpp"

#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>

namespace domain {

namespace {
nlohmann::json finite_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }
}  // namespace

nlohmann::json check_summary(const CheckResult& r) {
  nlohmann::json j;
  j["format"] = "qsfv-domain-summary/1";
  j["mode"] = "check";
  j["model"] = r.header.model;
  j["output"] = r.header.output;
  j["pass"] = r.pass;
  j["structure"] = structure_json(r.header);
  j["known"] = r.known;
  j["eps"] = r.eps;
  j["conditions"] = r.options.thesis_only ? "thesis" : "all";
  nlohmann::json snd = nlohmann::json::object();
  for (const auto& s : r.soundness)
    snd[s.name] = {{"kind", s.kind},
                   {"source", s.source},
                   {"thesis", s.thesis},
                   {"pass", s.pass},
                   {"samples", s.samples},
                   {"draws", s.draws},
                   {"on_singular", s.on_singular},
                   {"on_below_1e-10", s.on_strict},
                   {"off_regular", s.off_regular},
                   {"off_rejected_by_evaluator", s.off_refused},
                   {"on_sigma_max", s.on_max},
                   {"on_indicator_max", s.on_indicator},
                   {"off_sigma_min", finite_or_null(s.off_min)},
                   {"vanishing_order", finite_or_null(s.order)},
                   {"approach_sigma_1e-6", finite_or_null(s.approach_sigma)},
                   {"approach_cond_1e-6", finite_or_null(s.approach_cond)},
                   {"detail", s.detail}};
  j["soundness"] = snd;
  j["soundness_pass"] = r.soundness_pass;
  j["soundness_on_tol"] = r.options.on_tol;
  j["soundness_off_tol"] = r.options.off_tol;
  j["soundness_delta"] = r.options.delta;
  nlohmann::json box = nlohmann::json::object();
  for (std::size_t i = 0; i < r.box.size(); ++i) box[r.box_names[i]] = {r.box[i].lo, r.box[i].hi};
  nlohmann::json comp;
  comp["algorithm"] = r.algorithm;
  comp["box"] = box;
  comp["starts"] = r.starts.size();
  comp["global_evals_per_start"] = r.options.global_evals;
  comp["local_evals_per_start"] = r.options.local_evals;
  comp["population"] = r.options.population;
  comp["seed"] = r.options.seed;
  comp["evaluations"] = r.evals;
  comp["tol"] = r.options.tol;
  long feasible = 0;
  std::vector<double> per_start;
  for (const auto& s : r.starts) {
    feasible += s.feasible;
    per_start.push_back(s.feasible ? s.sigma : -1.0);
  }
  comp["feasible_starts"] = feasible;
  comp["best_sigma_rel_per_start"] = per_start;
  comp["best_sigma_rel"] = finite_or_null(r.best_sigma);
  comp["best_start"] = r.best;
  if (r.best >= 0) {
    const auto& b = r.starts[static_cast<std::size_t>(r.best)];
    comp["best_closest_indicator"] = b.closest;
    comp["best_closest_ratio_to_eps"] = b.closest_ratio;
    comp["best_active_constraints"] = b.active;
    comp["best_cond_rel"] = finite_or_null(r.witness_cond);
    nlohmann::json w = nlohmann::json::object(), wi = nlohmann::json::object();
    for (const auto& [k, v] : r.witness) w[k] = finite_or_null(v);
    for (const auto& [k, v] : r.witness_indicators) wi[k] = finite_or_null(v);
    comp["best_state"] = w;
    comp["best_indicators"] = wi;
  }
  comp["candidate"] = r.candidate;
  comp["unlisted_singularity"] = r.unlisted;
  if (r.candidate) comp["witness_sigma_rel_after_polish"] = finite_or_null(r.confirm_sigma);
  std::map<std::string, long> active_count;
  for (const auto& s : r.starts)
    for (const auto& a : s.active) ++active_count[a];
  comp["active_constraints_count"] = active_count;
  comp["wall_s"] = r.wall_search;
  j["completeness"] = comp;
  j["soundness_wall_s"] = r.wall_soundness;
  j["threads"] = r.threads;
  return j;
}

void write_check_h5(const CheckResult& r, const std::string& path) {
  verify::h5::Writer w(path);
  write_header(w, r.header);
  w.attr("/", "pass", r.pass ? 1 : 0);
  w.attr("/", "unlisted_singularity", r.unlisted ? 1 : 0);
  w.attr("/", "seed", static_cast<long>(r.options.seed));
  for (const auto& s : r.soundness) {
    const std::string g = "/soundness/" + s.name;
    w.attr(g, "kind", s.kind);
    w.attr(g, "pass", s.pass ? 1 : 0);
    w.attr(g, "samples", static_cast<long>(s.samples));
    w.attr(g, "on_singular", static_cast<long>(s.on_singular));
    w.attr(g, "off_regular", static_cast<long>(s.off_regular));
    w.attr(g, "on_sigma_max", s.on_max);
    w.attr(g, "off_sigma_min", s.off_min);
    w.attr(g, "vanishing_order", s.order);
    w.attr(g, "approach_sigma", s.approach_sigma);
    w.attr(g, "approach_cond", s.approach_cond);
    w.attr(g, "detail", s.detail);
  }
  if (!r.starts.empty()) {
    const std::size_t d = r.box.size();
    std::vector<double> sig, ev, z, lo, hi;
    for (const auto& s : r.starts) {
      sig.push_back(s.feasible ? s.sigma : std::numeric_limits<double>::quiet_NaN());
      ev.push_back(static_cast<double>(s.evals));
      z.insert(z.end(), s.z.begin(), s.z.end());
    }
    for (const auto& b : r.box) lo.push_back(b.lo), hi.push_back(b.hi);
    w.dataset("/search/sigma_rel", std::span<const double>(sig));
    w.dataset("/search/evals", std::span<const double>(ev));
    w.dataset("/search/z", r.starts.size(), d, std::span<const double>(z));
    std::string names;
    for (const auto& n : r.box_names) names += (names.empty() ? "" : ",") + n;
    w.attr("/search", "coordinates", names);
    w.attr("/search", "lower", std::span<const double>(lo));
    w.attr("/search", "upper", std::span<const double>(hi));
    w.attr("/search", "algorithm", r.algorithm);
    w.attr("/search", "best_sigma_rel", r.best_sigma);
    w.attr("/search", "best_start", static_cast<long>(r.best));
    w.attr("/search", "evaluations", r.evals);
    for (const auto& [k, v] : r.witness) w.attr("/search/best_state", k, v);
    for (const auto& [k, v] : r.witness_indicators) w.attr("/search/best_indicators", k, v);
  }
  w.commit();
}

std::string check_table(const CheckResult& r) {
  std::ostringstream os;
  char line[600];
  os << "\n" << r.header.model << " (output " << r.header.output << ")  domain check  " << (r.pass ? "PASS" : "FAIL") << "\n";
  if (!r.soundness.empty()) {
    os << "  soundness (" << r.options.samples << " random generalized states exactly on each condition):\n";
    for (const auto& s : r.soundness) {
      std::snprintf(line, sizeof line, "  %-12s %-5s %-4s  %s\n", s.name.c_str(), s.kind.c_str(), s.pass ? "ok" : "FAIL",
                    s.detail.c_str());
      os << line;
    }
  }
  if (!r.starts.empty()) {
    long feasible = 0;
    for (const auto& s : r.starts) feasible += s.feasible;
    std::snprintf(line, sizeof line,
                  "  completeness: %s, %zu starts (%ld feasible), %ld evaluations, %zu coordinates, %.1f s on %d threads\n",
                  r.algorithm.c_str(), r.starts.size(), feasible, r.evals, r.box.size(), r.wall_search, r.threads);
    os << line;
    if (r.best >= 0) {
      const auto& b = r.starts[static_cast<std::size_t>(r.best)];
      std::string active;
      for (const auto& a : b.active) active += (active.empty() ? "" : ", ") + a;
      std::snprintf(line, sizeof line, "  best min sigma_rel = %.3e (start %d; constraints at eps: %s) -> %s\n", r.best_sigma,
                    r.best, active.empty() ? "none" : active.c_str(),
                    r.unlisted    ? "UNLISTED SINGULARITY"
                    : r.candidate ? "below tol but not confirmed (stays on the eps boundary)"
                                  : "no unlisted singularity");
      os << line;
      if (r.candidate) {
        std::snprintf(line, sizeof line, "  %s after polish: sigma_rel = %.3e at\n   ", r.unlisted ? "witness" : "candidate",
                      r.confirm_sigma);
        os << line;
        for (const auto& [k, v] : r.witness) os << " " << k << "=" << v;
        os << "\n";
      }
    } else {
      os << "  no feasible point found\n";
    }
  }
  return os.str();
}

nlohmann::json write_check(const CheckResult& r, const std::string& dir, const std::string& stem) {
  std::filesystem::create_directories(dir);
  const std::string base = dir + "/" + stem;
  write_check_h5(r, base + ".h5");
  nlohmann::json j = check_summary(r);
  j["h5"] = base + ".h5";
  write_json(base + ".json", j);
  return j;
}

}  // namespace domain
