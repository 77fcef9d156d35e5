// gain_opt/poles.hpp — decision variables of the gain optimization: closed-loop poles of the
// error chains, parameterized so that every candidate is Hurwitz by construction.
//
// Each output chain i (order ρ_i) gets a mode:
//   repeated   1 parameter  λ > 0:           all ρ_i poles at −λ
//   spread     2 parameters λ > 0, ρ ≥ 1:    poles −λ·ρ^(k/(ρ_i−1)), k = 0 … ρ_i−1 (slowest −λ,
//                                            fastest −λρ; ρ = 1 is `repeated`)
//   complex    2 parameters ω > 0, ζ ∈ (0,1]: ⌊ρ_i/2⌋ conjugate pairs −ζω ± iω√(1−ζ²) and, for
//                                            odd ρ_i, one real pole −ω (ζ = 1 is `repeated`)
//   fixed      0 parameters:                  the poles given as `initial` (or the scenario's)
// Positive magnitudes (λ, ρ, ω) are searched in log space, ζ linearly; every parameter lies in
// a box [lo, hi] given per chain. The optimizer works in the unit box u ∈ [0,1]^p:
//     s_j = lo_j + u_j (hi_j − lo_j),   λ = exp(s_j) (log parameters) or ζ = s_j.
// Since λ, ω > 0 and ζ > 0 everywhere in the box, every pole has Re < 0 and the complex poles
// come in conjugate pairs: the closed loop ż̃ = A_cl z̃ is Hurwitz for every u.
//
// Why so few parameters: a chain of order 6 has 6 poles, but the costs (ISE, settling time,
// rotor headroom) are governed mostly by the slowest pole and by how far the others are from
// it. One value per chain (SLS: 4 parameters) already gives a well-posed, cheap problem for
// full CVODE evaluations; `spread` or `complex` adds the second degree of freedom where needed.
#pragma once

#include <complex>
#include <string>
#include <vector>

namespace gain_opt {

using ChainPoles = std::vector<std::complex<double>>;
using Poles = std::vector<ChainPoles>;

enum class ChainMode { repeated, spread, complex, fixed };

/// "repeated" | "spread" | "complex" | "fixed"; throws std::invalid_argument otherwise.
ChainMode chain_mode_from_string(const std::string& s);
const char* to_string(ChainMode m);

/// How one error chain is parameterized and where its parameters may go.
struct ChainSpec {
  ChainMode mode = ChainMode::repeated;
  double lambda_min = 0.2, lambda_max = 5.0;  ///< λ (repeated, spread) or ω (complex) [1/s]
  double ratio_max = 4.0;                     ///< spread: ρ ∈ [1, ratio_max]
  double zeta_min = 0.3, zeta_max = 1.0;      ///< complex: ζ ∈ [zeta_min, zeta_max]
};

/// One decision variable: its name (e.g. "chain1.lambda") and box in the search space.
struct ParamInfo {
  std::string name;
  bool log_scale;  ///< the search coordinate is log(value)
  double lo, hi;   ///< bounds of the value (not of its log)
};

/// Maps the unit box to poles of every chain. Immutable after construction.
class PoleParameterization {
 public:
  /// @param orders  chain orders ρ_i (e.g. car {1, 3}, SLS centre {6, 6, 2, 2})
  /// @param specs   one spec per chain (same size as orders)
  /// @param fixed   poles used by `fixed` chains (one list per chain; may be empty otherwise)
  /// @throws std::invalid_argument for inconsistent sizes or bounds (message names the chain)
  PoleParameterization(std::vector<int> orders, std::vector<ChainSpec> specs, Poles fixed = {});

  int dimension() const { return static_cast<int>(params_.size()); }
  const std::vector<ParamInfo>& params() const { return params_; }
  const std::vector<int>& orders() const { return orders_; }
  const std::vector<ChainSpec>& specs() const { return specs_; }

  /// Parameter values (λ, ρ, ω, ζ) at a point u of the unit box (size dimension()).
  std::vector<double> values(const std::vector<double>& u) const;
  /// Poles of every chain at u. Every pole has a negative real part; pairs are conjugate.
  Poles poles(const std::vector<double>& u) const;
  /// The point of the unit box closest to the given poles: λ (or ω) = mean of −Re p, spread
  /// ρ = slowest/fastest ratio, ζ = −Re/|p| of the least damped pole; clipped into the box.
  std::vector<double> project(const Poles& poles) const;

 private:
  std::vector<int> orders_;
  std::vector<ChainSpec> specs_;
  Poles fixed_;
  std::vector<ParamInfo> params_;
  std::vector<int> first_;  ///< index of each chain's first parameter
};

}  // namespace gain_opt
