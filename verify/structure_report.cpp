#include "verify/structure_report.hpp"

#include <iomanip>

namespace verify {

nlohmann::json structure_json(const qsf::Structure& S) {
  nlohmann::json j;
  j["n"] = S.n;
  j["m"] = S.m;
  nlohmann::json steps = nlohmann::json::array();
  steps.push_back({{"step", 0},
                   {"rows", std::vector<int>{}},
                   {"indices", S.r0},
                   {"rank", S.s0},
                   {"matrix", S.D0},
                   {"independent_rows", S.independent},
                   {"dependent_rows", S.dependent},
                   {"pivot_inputs", S.pivot_inputs},
                   {"free_inputs", S.free_inputs}});
  for (int i = 0; i < S.m; ++i) steps[0]["rows"].push_back(i);
  if (S.steps >= 2) steps.push_back({{"step", 1}, {"rows", S.dependent}, {"indices", S.r1}, {"rank", S.s1}, {"matrix", S.D1}});
  j["steps"] = steps;
  j["r0"] = S.r0;
  j["s0"] = S.s0;
  j["r1"] = S.r1;
  j["s1"] = S.s1;
  j["independent"] = S.independent;
  j["dependent"] = S.dependent;
  j["pivot_inputs"] = S.pivot_inputs;
  j["free_inputs"] = S.free_inputs;
  j["orders"] = S.orders;
  j["order_sum"] = S.order_sum;
  j["full_linearization"] = S.full_linearization;
  j["zero_dynamics_dim"] = S.zero_dynamics_dim;
  j["supported"] = S.supported;
  if (S.supported) j["required_jet_order"] = S.required_jet_order();
  j["diagnostic"] = S.diagnostic;
  j["generic_points"] = S.generic_points;
  return j;
}

namespace {
template <typename V>
std::string list(const V& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + std::to_string(v[i]);
  return s + "]";
}
std::string list_names(const std::vector<std::string>& names) {
  std::string s = "[";
  for (std::size_t i = 0; i < names.size(); ++i) s += (i ? ", " : "") + names[i];
  return s + "]";
}
/// Indices as the coordinates they name ("[P3, psi]"), or as numbers when no names are known.
std::string named(const std::vector<int>& idx, const std::vector<std::string>& names) {
  std::string s = "[";
  for (std::size_t i = 0; i < idx.size(); ++i) {
    const auto k = static_cast<std::size_t>(idx[i]);
    s += (i ? ", " : "") + (k < names.size() ? names[k] : std::to_string(idx[i]));
  }
  return s + "]";
}
void matrix(const std::vector<std::vector<double>>& M, std::ostream& os) {
  for (const auto& row : M) {
    os << "      ";
    for (double v : row) os << std::setw(12) << std::setprecision(5) << v;
    os << "\n";
  }
}
}  // namespace

void print_structure(const qsf::Structure& S, std::ostream& os, const std::vector<std::string>& y,
                     const std::vector<std::string>& u) {
  os << "QSFA structure analysis (thesis ch. 4), n = " << S.n << ", m = " << S.m << ", at " << S.generic_points.size()
     << " generic states\n";
  if (!S.r0.empty()) {
    os << "  step 0: r<0> = " << list(S.r0) << ", rank s(0) = " << S.s0 << "; D<0> at the first generic state:\n";
    matrix(S.D0, os);
    if (!y.empty()) os << "    (rows: outputs " << list_names(y) << "; columns: inputs " << list_names(u) << ")\n";
    os << "    independent rows (y~<0>) " << named(S.independent, y) << ", dependent rows (y^<0>) " << named(S.dependent, y)
       << "\n    pivot inputs " << named(S.pivot_inputs, u) << " eliminated through y~^(r) = v1; free inputs "
       << named(S.free_inputs, u) << "\n";
  }
  if (S.steps >= 2) {
    os << "  step 1: r<1> = " << list(S.r1) << " for rows " << named(S.dependent, y) << ", rank s(1) = " << S.s1 << "; D<1>:\n";
    matrix(S.D1, os);
  }
  if (!S.orders.empty()) {
    os << "  total orders " << list(S.orders) << (y.empty() ? "" : " of " + list_names(y)) << ", sum " << S.order_sum << " of n = " << S.n << ": ";
    if (S.full_linearization)
      os << "exact linearization of all states (no zero dynamics)\n";
    else
      os << "NOT a full linearization: zero dynamics of dimension " << S.zero_dynamics_dim << "\n";
  }
  if (!S.diagnostic.empty()) os << "  diagnostic: " << S.diagnostic << "\n";
  os << "  evaluator: " << (S.supported ? "supported" : "not supported");
  if (S.supported)
    os << "; jets of order " << S.required_jet_order() << " needed (a new model's trait: jet_order = this)";
  os << "\n";
}

}  // namespace verify
