#include "domain/check.hpp"

#include "core/h5io.hpp"

#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>

namespace domain {

namespace {
nlohmann::json finite_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

/// Median over samples of a samples × distances table, per distance (null where no sample was evaluable).
nlohmann::json path_median(const SoundnessRow& s, const std::vector<double>& table) {
  nlohmann::json j = nlohmann::json::array();
  const std::size_t K = s.distance.size();
  for (std::size_t k = 0; k < K; ++k) {
    std::vector<double> col;
    for (std::size_t i = 0; K > 0 && i < table.size() / K; ++i) col.push_back(table[i * K + k]);
    j.push_back(finite_or_null(detail::median(col)));
  }
  return j;
}
}  // namespace

namespace {

/// One known condition's soundness record.
nlohmann::json soundness_json(const SoundnessRow& s) {
  return {{"kind", s.kind},
          {"source", s.source},
          {"thesis", s.thesis},
          {"pass", s.pass},
          {"samples", s.samples},
          {"draws", s.draws},
          {"on_singular", s.on_singular},
          {"on_below_1e-10", s.on_strict},
          {"off_regular", s.off_regular},
          {"off_rejected_by_evaluator", s.off_refused},
          {"on_sigma_max", finite_or_null(s.on_max)},
          {"on_measured", s.on_measured},
          {"on_refused", s.on_refused},
          {"placed", s.placed},
          {"sound_samples", s.sound_samples},
          {"fitted_samples", s.fitted},
          {"exponent_median", finite_or_null(s.exponent)},
          {"exponent_min", finite_or_null(s.exponent_min)},
          {"cond_exponent_median", finite_or_null(s.cond_exponent)},
          {"cond_exponent_min", finite_or_null(s.cond_exponent_min)},
          {"input_exponent_median", finite_or_null(s.input_exponent)},
          {"fit_rms_decades", finite_or_null(s.fit_rms)},
          {"min_evaluable_distance", finite_or_null(s.min_distance)},
          {"min_evaluable_distance_best", finite_or_null(s.min_distance_best)},
          {"min_accepted_distance", finite_or_null(s.min_accepted)},
          {"min_resolved_distance", finite_or_null(s.min_resolved)},
          {"statement", s.statement},
          {"path_sigma_median", path_median(s, s.path_sigma)},
          {"path_cond_median", path_median(s, s.path_cond)},
          {"on_indicator_max", s.on_indicator},
          {"off_sigma_min", finite_or_null(s.off_min)},
          {"vanishing_order", finite_or_null(s.order)},
          {"approach_sigma_1e-6", finite_or_null(s.approach_sigma)},
          {"approach_cond_1e-6", finite_or_null(s.approach_cond)},
          {"detail", s.detail}};
}

/// The completeness search: box, starts, evaluations, the best start and its witness.
nlohmann::json completeness_json(const CheckResult& r) {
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
  return comp;
}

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
  for (const auto& s : r.soundness) snd[s.name] = soundness_json(s);
  j["soundness"] = snd;
  j["soundness_pass"] = r.soundness_pass;
  j["soundness_on_tol"] = r.options.on_tol;
  j["soundness_off_tol"] = r.options.off_tol;
  j["soundness_delta"] = r.options.delta;
  j["soundness_path"] = {{"max", r.options.path_max},
                         {"min", r.options.path_min},
                         {"per_decade", r.options.path_per_decade},
                         {"fit_decades", r.options.fit_decades},
                         {"resolve_step", CheckOptions::kResolveStep},
                         {"resolve_tol_decades", CheckOptions::kResolveTol},
                         {"distances", r.soundness.empty() ? std::vector<double>{} : r.soundness.front().distance}};
  j["soundness_exponent_min"] = r.options.exponent_min;
  j["omitted"] = r.options.omit;
  j["completeness"] = completeness_json(r);
  j["soundness_wall_s"] = r.wall_soundness;
  j["threads"] = r.threads;
  return j;
}

void write_check_h5(const CheckResult& r, const std::string& path) {
  core::h5::Writer w(path);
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
    // The measured approach.
    w.attr(g, "placed", static_cast<long>(s.placed));
    w.attr(g, "on_measured", static_cast<long>(s.on_measured));
    w.attr(g, "on_refused", static_cast<long>(s.on_refused));
    w.attr(g, "sound_samples", static_cast<long>(s.sound_samples));
    w.attr(g, "fitted", static_cast<long>(s.fitted));
    w.attr(g, "exponent", s.exponent);
    w.attr(g, "exponent_min", s.exponent_min);
    w.attr(g, "cond_exponent", s.cond_exponent);
    w.attr(g, "cond_exponent_min", s.cond_exponent_min);
    w.attr(g, "input_exponent", s.input_exponent);
    w.attr(g, "fit_rms", s.fit_rms);
    w.attr(g, "min_distance", s.min_distance);
    w.attr(g, "min_distance_best", s.min_distance_best);
    w.attr(g, "min_accepted_distance", s.min_accepted);
    w.attr(g, "min_resolved_distance", s.min_resolved);
    w.attr(g, "exponent_threshold", r.options.exponent_min);
    w.attr(g, "statement", s.statement);
    const std::size_t K = s.distance.size();
    if (K > 0) {
      w.dataset(g + "/distance", std::span<const double>(s.distance));
      w.dataset(g + "/sigma_rel", s.path_sigma.size() / K, K, std::span<const double>(s.path_sigma));
      w.dataset(g + "/cond_rel", s.path_cond.size() / K, K, std::span<const double>(s.path_cond));
      w.dataset(g + "/exponent", std::span<const double>(s.sample_exponent));
      w.dataset(g + "/cond_exponent", std::span<const double>(s.sample_cond_exponent));
      w.dataset(g + "/input_exponent", std::span<const double>(s.sample_input_exponent));
      w.dataset(g + "/min_distance", std::span<const double>(s.sample_min_distance));
    }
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
  char line[1000];
  os << "\n" << r.header.model << " (output " << r.header.output << ")  domain check  " << (r.pass ? "PASS" : "FAIL") << "\n";
  if (!r.soundness.empty()) {
    std::snprintf(line, sizeof line,
                  "  soundness (%d random generalized states on each condition, approached from d = %.0e to %.0e; sound: "
                  "exponent >= %.2g):\n",
                  r.options.samples, r.options.path_max, r.options.path_min, r.options.exponent_min);
    os << line;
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
