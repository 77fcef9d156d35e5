// domain/probe.hpp — D° of the QSF at a generalized state ξ = (x, v₁, …, v₁^(K_u)), normalized.
//
// The generalized state is fed to the ordinary QSF evaluator through its reference input: for each
// independent row i (order r_i) the reference derivatives below r_i are set to the output's own
// derivatives y_i^(k)(x) (from the drift flow; they do not see u), so z̃_i = 0 and the evaluator's
// v₁,i^(k) = y_d,i^(r_i + k) is exactly the value asked for. The dependent rows' references only
// enter v₂ and u, not D°; they are left at zero.
//
// Normalization (README of domain/, "σ_rel"). With D_ref = D°(ξ_ref) at the model's reference
// generalized state (SLS: hover at rest, P̈₃ = ψ̈ = 0; car: origin, δ₁ = 1 m/s), each row of D°
// is divided by the norm of the same row of D_ref (output units in which every top derivative
// responds with unit gain at the reference), and
//     σ_rel(ξ) = σ_min(S D°(ξ)) / σ_min(S D_ref),   S = diag(1/‖D_ref,i‖),
//     κ_rel(ξ) = cond(S D°(ξ)).
// σ_rel = 1 at the reference (for both shipped models S D_ref is a signed permutation, so all its
// singular values are 1), and σ_rel → 0 exactly where D° loses rank. When the evaluator finds the
// pivot block D̃_p singular it does not form D°; σ_rel is then recorded as 0 for the slice map
// (status 1), with Sample::formed = false: `check` measures the approach instead (check.hpp).
#pragma once

#include "domain/output.hpp"
#include "domain/space.hpp"
#include "domain/traits.hpp"
#include "qsf/evaluator.hpp"
#include "registry/compiled.hpp"
#include "qsf/gains.hpp"
#include "qsf/qsfa.hpp"

#include <Eigen/LU>
#include <Eigen/SVD>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace domain {

/// One assignment "coordinate = value".
struct Pin {
  const Coordinate* coord = nullptr;
  double value = 0;
};

enum Status : int { kRegular = 0, kSingular = 1, kChart = 2, kError = 3 };

template <typename Model, int N>
class Probe {
 public:
  static constexpr int n = Model::n;
  static constexpr int m = Model::m;
  static constexpr int kMaxConditions = 16;
  /// Jet order of the probe's own drift flows (only derivatives ≤ r⟨0⟩ are needed).
  static constexpr int R = N < 3 ? N : 3;
  using Evaluator = qsf::QsfEvaluator<Model, N>;
  using Traits = ModelTraits<Model>;
  using VecN = models::Vec<double, n>;
  using VecM = models::Vec<double, m>;
  using V1 = Eigen::Matrix<double, m, N + 1>;

  /// ξ: the state and v1(A, K) = v₁,A^(K) (rows A < s0, K ≤ K_u; other entries unused).
  struct State {
    VecN x = VecN::Zero();
    V1 v1 = V1::Zero();
  };

  /// D° at one generalized state.
  struct Sample {
    double sigma = 0;      ///< σ_rel (NaN outside the chart)
    double sigma_max = 0;  ///< largest singular value of S D° / σ_min(S D_ref) (NaN outside the chart)
    double cond = 0;       ///< κ_rel (∞ when singular, NaN outside the chart)
    double sigma_raw = 0;  ///< evaluator's σ_min(D°), unscaled
    double cond_raw = 0;   ///< evaluator's cond(D°)
    int status = kRegular;
    /// The evaluator formed D° (false outside the chart, on a QSF error, and where it refused
    /// the pivot block D̃_p as singular: σ_rel = 0 is then recorded for the slice, but it is
    /// not a measurement — `check` never uses σ_rel of a sample with formed = false).
    bool formed = true;
    VecM u = VecM::Zero();  ///< pivot inputs implied by v₁ (free inputs 0; +∞ if D̃_p is singular)
    std::array<double, kMaxConditions> ind{};  ///< signed indicators, conditions() order
  };

  Probe(const Model& model, const qsf::Structure& S)
      : model_(model), S_(check_supported(S)), ev_(model, S_, default_gains(S_)),
        E_(qsf::StructureAnalyzer<Model>::template make_elimination<m>(S_)), ku_(S_.input_coefficients_needed()) {
    if (E_.rmax > R)
      throw InputError("domain: characteristic index " + std::to_string(E_.rmax) + " > " + std::to_string(R) +
                       " is not supported by the probe's drift flow");
    if (ku_ > N) throw InputError("domain: the structure needs v1 derivatives beyond the jet order");
    registry::attach_compiled(ev_);
    // Coordinates.
    const auto names = Traits::state_names();
    for (int i = 0; i < n; ++i) coords_.push_back({names.at(i), "state x" + std::to_string(i), CoordKind::state, i, 0});
    for (int a = 0; a < E_.s0; ++a)
      for (int k = 0; k <= ku_; ++k)
        coords_.push_back({"v1_" + std::to_string(a) + "_" + std::to_string(k),
                           "d^" + std::to_string(k) + "/dt^" + std::to_string(k) + " of v1 for output " +
                               std::to_string(E_.rows[a]) + " (its derivative " + std::to_string(E_.r[a] + k) + ")",
                           CoordKind::v1, a, k});
    for (int b = 0; b < E_.s0; ++b)
      coords_.push_back({"u" + std::to_string(E_.pivots[b]), "pivot input " + std::to_string(E_.pivots[b]) + " implied by v1",
                         CoordKind::input, E_.pivots[b], 0});
    for (const auto& [alias, target] : Traits::aliases())
      for (const auto& c : coords_)
        if (c.name == target) aliases_.push_back({alias, target});
    // A model whose singular set depends on its parameters or output (SLS load output) provides
    // conditions(model); the others a fixed list.
    if constexpr (requires { Traits::conditions(model); })
      conds_ = Traits::conditions(model);
    else
      conds_ = Traits::conditions();
    if (static_cast<int>(conds_.size()) > kMaxConditions) throw std::logic_error("domain: too many conditions");
    // Reference and row scaling.
    ref_ = State{};
    std::vector<Pin> pins;
    for (const auto& [name, v] : Traits::reference()) pins.push_back({&find(name), v});
    apply(ref_, order_pins(pins));
    typename Evaluator::Result r;
    r.D.setZero();
    ev_.evaluate(ref_.x, reference_input(ref_), r, false);
    if (r.singular) throw std::logic_error("domain: D° is singular at the model's reference state");
    for (int i = 0; i < m; ++i) {
      const double nr = r.D.row(i).norm();
      row_scale_(i) = nr > 0 ? 1.0 / nr : 1.0;
    }
    const Eigen::JacobiSVD<models::Mat<double, m, m>> svd(row_scale_.asDiagonal() * r.D);
    sigma_ref_ = svd.singularValues()(m - 1);
    double ind[kMaxConditions];
    indicators(ref_, ind);
    for (std::size_t c = 0; c < conds_.size(); ++c) {
      const double v = std::abs(ind[c]);
      ind_scale_.push_back(std::isfinite(v) && v > 0 ? v : std::max(conds_[c].threshold, conds_[c].eps));
    }
  }

  // Pins point into coords_: a probe is not copied.
  Probe(const Probe&) = delete;
  Probe& operator=(const Probe&) = delete;

  const Model& model() const { return model_; }
  const qsf::Structure& structure() const { return S_; }
  const qsf::Elimination<m>& elimination() const { return E_; }
  const std::vector<Coordinate>& coordinates() const { return coords_; }
  const std::vector<std::pair<std::string, std::string>>& aliases() const { return aliases_; }
  const std::vector<ConditionSpec>& conditions() const { return conds_; }
  const State& reference() const { return ref_; }
  /// Row scaling S and σ_min(S D_ref) of the normalization.
  const VecM& row_scale() const { return row_scale_; }
  double sigma_ref() const { return sigma_ref_; }
  /// |indicator| at the reference state per condition (its natural scale; the condition's
  /// max(threshold, ε) where that is 0): used to say which condition explains a small σ_rel.
  const std::vector<double>& indicator_scale() const { return ind_scale_; }

  /// The coordinate called `name` (or an alias of it); InputError listing all names otherwise.
  const Coordinate& find(const std::string& name) const {
    std::string target = name;
    for (const auto& [alias, t] : aliases_)
      if (alias == name) target = t;
    for (const auto& c : coords_)
      if (c.name == target) return c;
    std::string list;
    for (const auto& c : coords_) list += (list.empty() ? "" : ", ") + c.name;
    for (const auto& [alias, t] : aliases_) list += ", " + alias + " (= " + t + ")";
    throw InputError("unknown coordinate '" + name + "' for model " + Model::name + " (known: " + list + ")");
  }
  int condition_index(const std::string& name) const {
    for (std::size_t c = 0; c < conds_.size(); ++c)
      if (conds_[c].name == name) return static_cast<int>(c);
    return -1;
  }

  double get(const State& s, const Coordinate& c) const {
    switch (c.kind) {
      case CoordKind::state: return s.x(c.index);
      case CoordKind::v1: return s.v1(c.index, c.order);
      case CoordKind::input: return inputs(s)(c.index);
    }
    return 0;
  }

  /// Set one coordinate. An input coordinate rewrites v1(A, 0) of the rows that see that input:
  /// v₁(0) = ã(x) + D̃(x) u, with the other pivot inputs as implied by the current v₁.
  void set(State& s, const Coordinate& c, double value) const {
    switch (c.kind) {
      case CoordKind::state: s.x(c.index) = value; return;
      case CoordKind::v1: s.v1(c.index, c.order) = value; return;
      case CoordKind::input: {
        Drift d;
        drift(s.x, d);
        VecM u = solve_inputs(s, d);
        for (int j = 0; j < m; ++j)
          if (!std::isfinite(u(j))) u(j) = 0;
        u(c.index) = value;
        for (int a = 0; a < E_.s0; ++a) {
          if (!structurally_depends(a, c.index)) continue;
          double v = d.at(a);
          for (int b = 0; b < E_.s0; ++b) v += d.Dt(a, E_.pivots[b]) * u(E_.pivots[b]);
          s.v1(a, 0) = v;
        }
        return;
      }
    }
  }

  /// Pins sorted so that states are set first, then v₁, then inputs (stable otherwise).
  static std::vector<Pin> order_pins(std::vector<Pin> pins) {
    std::stable_sort(pins.begin(), pins.end(), [](const Pin& a, const Pin& b) { return a.coord->kind < b.coord->kind; });
    return pins;
  }
  /// InputError if two pins fix the same quantity (same coordinate, or an input and a v₁(0) of
  /// a row that sees it). `what[i]` names pin i in the message (e.g. "--x", "--set").
  void validate_pins(const std::vector<Pin>& pins, const std::vector<std::string>& what) const {
    for (std::size_t i = 0; i < pins.size(); ++i)
      for (std::size_t j = i + 1; j < pins.size(); ++j) {
        const Coordinate &a = *pins[i].coord, &b = *pins[j].coord;
        bool clash = &a == &b;
        const Coordinate *in = nullptr, *v = nullptr;
        if (a.kind == CoordKind::input && b.kind == CoordKind::v1) in = &a, v = &b;
        if (b.kind == CoordKind::input && a.kind == CoordKind::v1) in = &b, v = &a;
        if (in && v->order == 0 && structurally_depends(v->index, in->index)) clash = true;
        if (clash)
          throw InputError(what.at(i) + " " + a.name + " and " + what.at(j) + " " + b.name +
                           " fix the same quantity (" + (&a == &b ? "same coordinate" : "v1(0) = a(x) + D(x) u") +
                           "); give only one of them");
      }
  }
  void apply(State& s, const std::vector<Pin>& ordered) const {
    for (const auto& p : ordered) set(s, *p.coord, p.value);
  }

  /// Pivot inputs implied by v₁(0) (free inputs 0; +∞ when D̃_p is singular).
  VecM inputs(const State& s) const {
    Drift d;
    drift(s.x, d);
    return solve_inputs(s, d);
  }

  /// Signed indicators only (no QSF evaluation): cheap, for constraints and curve tracing.
  void indicators(const State& s, double* out) const {
    const VecM u = inputs(s);
    Traits::condition_values(model_, s.x, u, s.v1, out);
  }

  /// D° and the indicators at ξ. Thread-safe (const, no shared scratch).
  Sample evaluate(const State& s) const {
    Sample out;
    Drift d;
    drift(s.x, d);
    out.u = solve_inputs(s, d);
    Traits::condition_values(model_, s.x, out.u, s.v1, out.ind.data());
    if (model_.chart_violation(s.x)) {
      out.status = kChart;
      out.formed = false;
      out.sigma = out.sigma_max = out.cond = out.sigma_raw = out.cond_raw = std::numeric_limits<double>::quiet_NaN();
      return out;
    }
    typename Evaluator::RefDerivs yd = reference_input(s, d);
    typename Evaluator::Result r;
    r.D.setZero();  // stays zero when the evaluator stops at a singular pivot block
    try {
      ev_.evaluate(s.x, yd, r, false);
    } catch (const qsf::QsfError& e) {
      out.status = e.kind == qsf::QsfError::Kind::chart ? kChart : kError;
      out.formed = false;
      out.sigma = out.sigma_max = out.cond = out.sigma_raw = out.cond_raw = std::numeric_limits<double>::quiet_NaN();
      return out;
    }
    out.status = r.singular ? kSingular : kRegular;
    // The evaluator returns before forming D° when D̃_p is singular (r.D stays zero); a formed
    // D° always contains the nonzero D̃ block.
    out.formed = !(r.singular && r.D.isZero(0.0));
    out.sigma_raw = r.sigma_min;
    out.cond_raw = r.condition;
    const Eigen::JacobiSVD<models::Mat<double, m, m>> svd(row_scale_.asDiagonal() * r.D);
    const auto& sv = svd.singularValues();
    out.sigma = sv(m - 1) / sigma_ref_;
    out.sigma_max = sv(0) / sigma_ref_;
    out.cond = sv(m - 1) > 0 ? sv(0) / sv(m - 1) : std::numeric_limits<double>::infinity();
    if (!std::isfinite(out.sigma)) out.sigma = 0, out.cond = std::numeric_limits<double>::infinity();
    return out;
  }

 private:
  struct Drift {
    typename qsf::FlowTypes<Model, R>::YJ Y0;         ///< outputs along the drift flow
    Eigen::Matrix<double, m, 1> at;                   ///< ã: y_i^(r_i) without input, rows in elimination order
    Eigen::Matrix<double, m, m> Dt;                   ///< D̃ rows (elimination order) × inputs
  };

  static const qsf::Structure& check_supported(const qsf::Structure& S) {
    if (!S.supported) throw InputError("domain: the QSF structure of this model/output is not supported: " + S.diagnostic);
    return S;
  }
  static std::vector<Eigen::VectorXd> default_gains(const qsf::Structure& S) {
    // Any Hurwitz gains: with z̃ = 0 on the independent chains they do not enter D°.
    std::vector<Eigen::VectorXd> g;
    for (int r : S.orders) g.push_back(qsf::chain_gains(qsf::ChainPoles(static_cast<std::size_t>(r), {-1.0, 0.0})));
    return g;
  }

  bool structurally_depends(int a, int j) const {
    const auto& D0 = S_.D0;
    return std::abs(D0.at(E_.rows[a]).at(j)) > 0.0;
  }

  void drift(const VecN& x, Drift& d) const {
    using XJ = typename qsf::FlowTypes<Model, R>::XJ;
    XJ X;
    qsf::constant_input_flow<Model, R>(model_, x, VecM::Zero(), E_.rmax, X);
    d.Y0 = model_.h(X);
    d.at.setZero();
    d.Dt.setZero();
    for (int a = 0; a < E_.s0; ++a) d.at(a) = d.Y0(E_.rows[a]).a[E_.r[a]] * qsf::factorial(E_.r[a]);
    for (int j = 0; j < m; ++j) {
      qsf::constant_input_flow<Model, R>(model_, x, VecM::Unit(j), E_.rmax, X);
      const auto Yj = model_.h(X);
      for (int a = 0; a < E_.s0; ++a) {
        const int i = E_.rows[a], r = E_.r[a];
        d.Dt(a, j) = (Yj(i).a[r] - d.Y0(i).a[r]) * qsf::factorial(r);
      }
    }
  }

  /// D̃_p u_p = v₁(0) − ã (free inputs 0). Where D̃_p is singular the inputs are unbounded (the
  /// commanded v₁ needs infinite input): non-finite components are returned as +∞.
  VecM solve_inputs(const State& s, const Drift& d) const {
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, m, m> Dp(E_.s0, E_.s0);
    Eigen::Matrix<double, Eigen::Dynamic, 1, 0, m, 1> rhs(E_.s0);
    for (int a = 0; a < E_.s0; ++a) {
      rhs(a) = s.v1(a, 0) - d.at(a);
      for (int b = 0; b < E_.s0; ++b) Dp(a, b) = d.Dt(a, E_.pivots[b]);
    }
    VecM u = VecM::Zero();
    const auto up = Eigen::PartialPivLU<decltype(Dp)>(Dp).solve(rhs).eval();
    for (int b = 0; b < E_.s0; ++b)
      u(E_.pivots[b]) = std::isfinite(up(b)) ? up(b) : std::numeric_limits<double>::infinity();
    return u;
  }

  typename Evaluator::RefDerivs reference_input(const State& s, const Drift& d) const {
    typename Evaluator::RefDerivs yd = Evaluator::RefDerivs::Zero();
    for (int a = 0; a < E_.s0; ++a) {
      const int i = E_.rows[a], r = E_.r[a];
      for (int k = 0; k < r; ++k) yd(i, k) = d.Y0(i).a[k] * qsf::factorial(k);
      for (int k = 0; k <= ku_ && r + k < Evaluator::kRefCols; ++k) yd(i, r + k) = s.v1(a, k);
    }
    return yd;
  }
  typename Evaluator::RefDerivs reference_input(const State& s) const {
    Drift d;
    drift(s.x, d);
    return reference_input(s, d);
  }

  Model model_;
  qsf::Structure S_;
  Evaluator ev_;
  qsf::Elimination<m> E_;
  int ku_ = 0;
  std::vector<Coordinate> coords_;
  std::vector<std::pair<std::string, std::string>> aliases_;
  std::vector<ConditionSpec> conds_;
  State ref_;
  VecM row_scale_ = VecM::Ones();
  double sigma_ref_ = 1;
  std::vector<double> ind_scale_;
};

/// Coordinates, aliases, conditions, the reference state and the structure of probe P (JSON).
template <typename Model, int N>
nlohmann::json describe(const Probe<Model, N>& P) {
  nlohmann::json j;
  j["model"] = Model::name;
  j["output"] = ModelTraits<Model>::output_name(P.model());
  nlohmann::json coords = nlohmann::json::array();
  for (const auto& c : P.coordinates()) {
    nlohmann::json cj = {{"name", c.name},
                         {"kind", c.kind == CoordKind::state ? "state" : c.kind == CoordKind::v1 ? "v1" : "input"},
                         {"description", c.description},
                         {"reference", P.get(P.reference(), c)}};
    nlohmann::json al = nlohmann::json::array();
    for (const auto& [a, t] : P.aliases())
      if (t == c.name) al.push_back(a);
    if (!al.empty()) cj["aliases"] = al;
    coords.push_back(cj);
  }
  j["coordinates"] = coords;
  nlohmann::json conds = nlohmann::json::array();
  for (const auto& c : P.conditions())
    conds.push_back({{"name", c.name},
                     {"description", c.description},
                     {"source", c.source},
                     {"kind", c.kind == ConditionKind::rank ? "rank" : "chart"},
                     {"threshold", c.threshold},
                     {"eps", c.eps},
                     {"thesis", c.thesis}});
  j["conditions"] = conds;
  j["sigma_ref"] = P.sigma_ref();
  std::vector<double> rs(P.row_scale().data(), P.row_scale().data() + Model::m);
  j["row_scale"] = rs;
  return j;
}

/// The identification of a result computed with probe P (model, output, parameters, conditions, structure).
template <typename Model, int N>
Header make_header(const Probe<Model, N>& P, const std::string& mode) {
  Header h;
  h.model = Model::name;
  h.output = ModelTraits<Model>::output_name(P.model());
  h.mode = mode;
  for (const auto& [k, v] : P.model().params()) h.params.push_back({k, v});
  for (const auto& c : P.conditions())
    h.conditions.push_back(
        {c.name, c.description, c.source, c.kind == ConditionKind::rank ? "rank" : "chart", c.threshold, c.eps, c.thesis});
  const auto& S = P.structure();
  h.r0 = S.r0;
  h.orders = S.orders;
  h.independent = S.independent;
  h.pivot_inputs = S.pivot_inputs;
  h.free_inputs = S.free_inputs;
  h.zero_dynamics_dim = S.zero_dynamics_dim;
  h.full_linearization = S.full_linearization;
  return h;
}

}  // namespace domain
