#include "verify/replay/replay.hpp"

#include "core/files.hpp"
#include "core/text.hpp"
#include "core/h5io.hpp"
#include "registry/compiled.hpp"
#include "registry/registry.hpp"
#include "registry/structure_cache.hpp"
#include "verify/checks/agreement.hpp"
#include "verify/checks/checks.hpp"
#include "verify/run/setup.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <sstream>

namespace verify {

namespace {

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> v;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) {
    const auto a = cell.find_first_not_of(" \t\r"), b = cell.find_last_not_of(" \t\r");
    v.push_back(a == std::string::npos ? "" : cell.substr(a, b - a + 1));
  }
  if (!line.empty() && line.back() == ',') v.emplace_back();
  return v;
}

/// The header must name t, the states and the inputs in the model's order (or x1…, u1…).
void check_header(const std::string& path, const std::vector<std::string>& h, const std::vector<std::string>& xs,
                  const std::vector<std::string>& us) {
  const std::size_t want = 1 + xs.size() + us.size();
  if (h.size() != want)
    throw InputError(path + ": line 1: expected " + std::to_string(want) + " columns (t, " + std::to_string(xs.size()) +
                     " states, " + std::to_string(us.size()) + " inputs), got " + std::to_string(h.size()));
  if (h[0] != "t") throw InputError(path + ": line 1, column 1: expected 't', got " + core::printable(h[0]));
  for (std::size_t i = 0; i < xs.size() + us.size(); ++i) {
    const bool state = i < xs.size();
    const std::size_t j = state ? i : i - xs.size();
    const std::string name = state ? xs[j] : us[j], generic = std::string(state ? "x" : "u").append(std::to_string(j + 1));
    if (h[i + 1] != name && h[i + 1] != generic)
      throw InputError(path + ": line 1, column " + std::to_string(i + 2) + ": expected '" + name + "' or '" + generic +
                       "', got " + core::printable(h[i + 1]));
  }
}

/// A cell as a finite number; subnormals (1e-310) are numbers, underflow to 0 too.
bool parse_number(const std::string& cell, double& v) {
  if (cell.empty()) return false;
  char* end = nullptr;
  errno = 0;
  v = std::strtod(cell.c_str(), &end);
  if (end != cell.c_str() + cell.size()) return false;
  return std::isfinite(v) && !(errno == ERANGE && std::abs(v) > 1.0);  // ERANGE with |v| ≤ 1: underflow
}

FlightLog load_csv(const std::string& path, const std::vector<std::string>& xs, const std::vector<std::string>& us) {
  std::string text = core::read_input_file(path, std::size_t{256} << 20);
  if (text.rfind("\xEF\xBB\xBF", 0) == 0) text.erase(0, 3);  // a UTF-8 byte-order mark (spreadsheet exports)
  std::istringstream in(text);
  std::string line;
  if (!std::getline(in, line)) throw InputError(path + ": empty file (expected a header line)");
  check_header(path, split_csv(line), xs, us);
  const std::size_t n = xs.size(), m = us.size();
  FlightLog log;
  log.path = path;
  std::vector<double> xv, uv;
  for (long lineno = 2; std::getline(in, line); ++lineno) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    if (static_cast<long>(log.t.size()) >= kMaxLogSamples)
      throw InputError(path + ": more than " + std::to_string(kMaxLogSamples) + " samples");
    const auto cells = split_csv(line);
    if (cells.size() != 1 + n + m)
      throw InputError(path + ": line " + std::to_string(lineno) + ": expected " + std::to_string(1 + n + m) +
                       " numbers, got " + std::to_string(cells.size()));
    for (std::size_t c = 0; c < cells.size(); ++c) {
      double v = 0;
      if (!parse_number(cells[c], v))
        throw InputError(path + ": line " + std::to_string(lineno) + ", column " + std::to_string(c + 1) +
                         ": not a finite number: " + core::printable(cells[c]));
      if (c == 0 && !log.t.empty() && !(v > log.t.back()))
        throw InputError(path + ": line " + std::to_string(lineno) + ": t = " + core::printable(cells[c]) +
                         " does not increase");
      (c == 0 ? log.t : c <= n ? xv : uv).push_back(v);
    }
  }
  if (log.t.empty()) throw InputError(path + ": no samples after the header");
  const auto N = static_cast<Eigen::Index>(log.t.size());
  log.x = Eigen::Map<const RowMatrix>(xv.data(), N, static_cast<Eigen::Index>(n));
  log.u = Eigen::Map<const RowMatrix>(uv.data(), N, static_cast<Eigen::Index>(m));
  return log;
}

FlightLog load_h5(const std::string& path, std::size_t n, std::size_t m) {
  FlightLog log;
  log.path = path;
  try {
    const core::h5::Reader r(path);
    for (const char* d : {"/t", "/x", "/u"})
      if (!r.is_dataset(d)) throw InputError(path + ": dataset " + std::string(d) + " is missing (a log needs /t, /x, /u)");
    // Shapes first: nothing is allocated for a file that declares the wrong or a huge size.
    const std::vector<std::size_t> st = r.shape("/t"), sx = r.shape("/x"), su = r.shape("/u");
    if (st.size() != 1) throw InputError(path + ": /t must be 1-D (N samples), it has rank " + std::to_string(st.size()));
    if (st[0] == 0 || st[0] > static_cast<std::size_t>(kMaxLogSamples))
      throw InputError(path + ": /t has " + std::to_string(st[0]) + " samples (1 to " + std::to_string(kMaxLogSamples) + ")");
    if (sx != std::vector<std::size_t>{st[0], n} || su != std::vector<std::size_t>{st[0], m})
      throw InputError(path + ": /x must be " + std::to_string(st[0]) + " x " + std::to_string(n) + " and /u " +
                       std::to_string(st[0]) + " x " + std::to_string(m) + " (" + std::to_string(n) + " states, " +
                       std::to_string(m) + " inputs)");
    log.t = r.dataset("/t").data;
    log.x = r.matrix("/x");
    log.u = r.matrix("/u");
  } catch (const core::h5::Error& e) {
    throw InputError(path + ": " + e.what());
  }
  const auto N = static_cast<Eigen::Index>(log.t.size());
  if (N == 0 || N > kMaxLogSamples) throw InputError(path + ": /t has " + std::to_string(N) + " samples");
  if (log.x.rows() != N || log.x.cols() != static_cast<Eigen::Index>(n) || log.u.rows() != N ||
      log.u.cols() != static_cast<Eigen::Index>(m))
    throw InputError(path + ": /x must be " + std::to_string(N) + " x " + std::to_string(n) + " and /u " + std::to_string(N) +
                     " x " + std::to_string(m));
  for (Eigen::Index k = 0; k < N; ++k)
    if (!std::isfinite(log.t[static_cast<std::size_t>(k)]) || !log.x.row(k).allFinite() || !log.u.row(k).allFinite() ||
        (k > 0 && !(log.t[static_cast<std::size_t>(k)] > log.t[static_cast<std::size_t>(k - 1)])))
      throw InputError(path + ": sample " + std::to_string(k) + ": non-finite values or t not increasing");
  return log;
}

}  // namespace

FlightLog load_flight_log(const std::string& path, const std::vector<std::string>& xs, const std::vector<std::string>& us) {
  if (const std::string why = core::not_a_regular_file(path); !why.empty()) throw InputError(path.substr(0, 200) + ": " + why);
  const std::string ext = std::filesystem::path(path).extension().string();
  if (ext == ".h5" || ext == ".hdf5") return load_h5(path, xs.size(), us.size());
  if (ext == ".csv") return load_csv(path, xs, us);
  throw InputError(path + ": a log is .csv or .h5/.hdf5 (docs/verify.md, \"Replaying a log\")");
}

namespace {

/// The replay's checks — agreement with the logged input (as verify --controller's), and
/// tracking_final and margins as verify computes them (verify/checks/) on `run`, which holds the
/// log's times, outputs, references and indicator values — and its JSON summary.
ReplayResult judge_replay(const Agreement& agree, RunData& run, const Scenario& sc, const std::string& path, long not_evaluable,
                          const RunOptions& opt) {
  ReplayResult res;
  res.model = run.model;
  res.scenario = sc.name;
  res.log = path;
  res.samples = static_cast<long>(run.t.size());
  res.not_evaluable = not_evaluable;
  CheckResult a{"agreement", agree.samples ? agree.worst : 1e300, limit_of(sc, run, "agreement"), "<=", false, "", nlohmann::json::object()};
  a.pass = agree.samples > 0 && res.not_evaluable == 0 && a.value <= a.limit;
  const std::string input = agree.samples ? run.input_names[static_cast<std::size_t>(agree.worst_input)] : "-";
  char buf[240];
  std::snprintf(buf, sizeof buf, "max relative |u_log - u_QSF| over %ld samples (%ld where the QSF is not evaluable): %.3g, input %s at t = %.6g s, x = ",
                agree.samples, res.not_evaluable, agree.worst, input.c_str(), agree.worst_t);
  a.detail = std::string(buf).append(agree.worst_state);
  a.extra["max_abs"] = agree.max_abs, a.extra["max_rel"] = agree.max_rel, a.extra["worst_input"] = agree.worst_input;
  a.extra["worst_time"] = agree.worst_t;
  a.extra["rms_abs"] = agree.rms_abs();
  run.checks = {a};
  check_tracking(run, sc);
  check_margins(run);
  res.checks = run.checks;
  res.pass = true;
  for (const auto& c : res.checks) res.pass = res.pass && c.pass;
  nlohmann::json checks = nlohmann::json::object();
  for (const auto& c : res.checks) {
    nlohmann::json cj = {{"value", c.value}, {"limit", c.limit}, {"relation", c.relation}, {"pass", c.pass}, {"detail", c.detail}};
    for (auto it = c.extra.begin(); it != c.extra.end(); ++it) cj[it.key()] = it.value();
    checks[c.name] = cj;
  }
  res.summary = {{"format", "qsfv-replay/2"}, {"model", res.model}, {"scenario", res.scenario}, {"log", path},
                 {"samples", res.samples}, {"not_evaluable", res.not_evaluable}, {"pass", res.pass}, {"checks", checks},
                 {"provenance", opt.provenance}};
  return res;
}

/// The logged states and inputs through the QSF of the scenario's design, sample by sample.
template <typename Model>
ReplayResult replay_model(const Scenario& sc, const std::string& path, const RunOptions& opt) {
  constexpr int n = Model::n, m = Model::m, N = registry::ModelTrait<Model>::jet_order;
  using Trait = registry::ModelTrait<Model>;
  Model model = apply_params(Model{}, sc.params, core::field_where(sc.source, "params"));
  model = apply_params(model, opt.params, "--param");
  model = Trait::with_output(model, opt.output.value_or(sc.output.empty() ? Trait::outputs().front() : sc.output));
  const FlightLog log = load_flight_log(path, Trait::state_names(), Trait::input_names());
  RunData run;
  run.model = Model::name;
  run.input_names = Trait::input_names();
  run.input_check = Trait::input_check;
  const qsf::Structure S = registry::cached_structure(model);
  const auto gains = chain_gains_for(run, S, sc, opt, m, Trait::output_name(model));
  if (!run.integral_poles.empty())
    throw InputError("--replay: integral action needs the controller's state ξ, which a log of (t, x, u) does not carry; "
                     "replay without --integral (or a scenario without \"integral\")");
  qsf::QsfEvaluator<Model, N> ev(model, S, gains);
  registry::attach_compiled(ev);
  QsfController<Model, N> ctrl(ev, sc.reference);
  const std::vector<IndicatorSpec> ind = indicators_for<Model>(sc);
  std::vector<double> scale(m);
  for (int i = 0; i < m; ++i) scale[static_cast<std::size_t>(i)] = std::max(1e-300, 1e-6 * log.u.col(i).cwiseAbs().maxCoeff());
  const Eigen::Index K = log.x.rows();
  run.t = log.t;
  run.y.resize(K, m);
  run.yd.resize(K, m);
  run.indicators = ind;
  run.outputs = Trait::output_coordinates(model);
  run.completed = true;
  for (const auto& i : ind) run.margins[i.name].assign(static_cast<std::size_t>(K), 0.0);
  Agreement agree;
  long not_evaluable = 0;
  bool calibrated = false;
  typename qsf::QsfEvaluator<Model, N>::Result r;
  for (Eigen::Index k = 0; k < K; ++k) {
    const double t = log.t[static_cast<std::size_t>(k)];
    const Eigen::Matrix<double, n, 1> x = log.x.row(k).transpose();
    const Eigen::Matrix<double, m, 1> u = log.u.row(k).transpose();
    typename qsf::QsfEvaluator<Model, N>::RefDerivs yd;
    ctrl.reference(t, yd);
    run.y.row(k) = model.h(x).transpose();
    run.yd.row(k) = yd.col(0).transpose();
    try {
      ctrl.evaluate(t, x, r, QsfCaller::log);
    } catch (const qsf::QsfError&) {
      ++not_evaluable;  // its margins stay 0: the log left the QSF's domain there
      continue;
    }
    if (!calibrated) ctrl.calibrate_sigma(r), calibrated = true;
    agree.add(t, x.data(), n, u.data(), r.u.data(), scale);
    std::array<double, kMaxIndicators> vals{};
    Trait::indicator_values(model, x, u, ctrl.sigma_rel(r), vals.data());
    for (std::size_t i = 0; i < ind.size(); ++i) run.margins[ind[i].name][static_cast<std::size_t>(k)] = vals[i];
  }
  return judge_replay(agree, run, sc, path, not_evaluable, opt);
}

}  // namespace

ReplayResult replay_log(const Scenario& sc, const std::string& path, const RunOptions& opt) {
  return registry::visit_model(
      sc.model, [&]<typename Model>(std::type_identity<Model>) { return replay_model<Model>(sc, path, opt); },
      core::field_where(sc.source, "model"));
}

}  // namespace verify
