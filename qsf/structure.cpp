#include "qsf/structure.hpp"

#include <algorithm>

namespace qsf {

int Structure::max_r0_independent() const {
  int r = 0;
  for (int i : independent) r = std::max(r, r0[i]);
  return r;
}

int Structure::input_coefficients_needed() const {
  // y_i^(k) first sees u at k = r⟨0⟩_i, so its coefficient [ρ_i] depends on u_0 … u_{ρ_i − r⟨0⟩_i}.
  int k = 0;
  for (int i = 0; i < m; ++i) k = std::max(k, orders[i] - r0[i]);
  return k;
}

int Structure::required_jet_order() const {
  int rho = 0;
  for (int o : orders) rho = std::max(rho, o);
  return std::max(rho, max_r0_independent() + input_coefficients_needed());
}

}  // namespace qsf
