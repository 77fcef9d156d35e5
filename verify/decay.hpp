// verify/decay.hpp — the `decay` check: identify each error chain's linear dynamics from the
// logged z̃ and compare them with the designed poles (issue 11).
//
// Per chain i (columns off … off+ρ−1 of run.z, ρ = the chain's order):
//   1. Window.  The leading samples on the uniform grid t_k = t_0 + k h (a last sample at a
//      shorter step, or a stop on a root, is dropped), up to the last sample whose ‖z̃_i‖ is
//      ≥ kDecayFloor · max_k ‖z̃_i(t_k)‖. Below that floor the samples are CVODE's global error
//      (≈ 1e−10 … 1e−9 of ‖z̃(0)‖ at the default rtol 1e−10, see `linearity`), not the dynamics;
//      1e−7 keeps ≥ 2 decades between the last sample used and that noise.
//   2. Fit.  z̃_{k+m} = Φ z̃_k in least squares over every pair of the window (columns
//      equilibrated, column-pivoted QR), with the lag H = m h ≈ 1/max_j |p_des,j| (at most a
//      third of the window): a lag much shorter than the fastest time constant divides the
//      integrator's noise by a small |pH| (Φ ≈ I + AH); a much longer one lets the fast modes
//      die within one lag. The identified continuous poles are log(μ_j)/H, μ_j = eig(Φ).
//   3. Compare with the designed poles (run.poles[i]), matched one to one (minimum Σ|Δp|² over
//      all assignments for ρ ≤ 8, greedy beyond). Designed poles closer than
//      kDecayClusterTol · |p| are one cluster C of multiplicity k, mean c (repeated poles).
//      The chain's deviation is the worst cluster's
//          δ_C = ( |mean_C p_id − c| + √|Σ_C (p_id − mean_C p_id)² − Σ_C (p_des − c)²| ) / |c|
//      (the last sum is 0 for exactly repeated poles). For a simple pole (k = 1) δ_C =
//      |p_id − p_des| / |p_des|. For a repeated real pole whose identified poles are real it is
//      ≥ max_C |p_id − c| / |c| (Cauchy–Schwarz): one pole of a 6-fold cluster 20 % off gives
//      0.216. Yet it is well-conditioned:
//      an O(ε) error of Φ moves a k-fold eigenvalue by O(ε^{1/k}) (a Jordan block), but the
//      mean and the second power sum of the cluster by O(ε) (they are coefficients of the
//      cluster's characteristic polynomial), so δ_C is O(√ε) where max |p_id − p_des| is
//      O(ε^{1/k}). A design 10 % slower than reported (every pole × 0.9) gives exactly 0.1.
//      What δ_C cannot see is a split of a k ≥ 3 cluster with vanishing first two power sums
//      (poles c + r·(k-th roots of unity)) — indistinguishable from integrator noise unless
//      r^k ≫ ε; `pole_deviation` (max over matched poles |p_id − p_des|/|p_des|) is reported
//      for it.
// The check's value is the largest δ over the measured chains (the worst chain fails the
// check, however fast); chains with no initial error are reported and not counted. The
// summary's measured_rate / designed_rate are those of that worst chain: the identified mean
// of its slowest designed cluster against min −Re p_des.
// Measured (tests/verify_decay_test.cpp, rtol 1e−10): sls/stabilize 6.0e−5 (6-fold −1.5; its
// individual identified poles scatter by 2.2 %), the same with x, y at −1 … −3.5 3.8e−8, with
// complex pairs 1.4e−9, sls/figure8 1.8e−4, car/thesis-circle 1.5e−4; rtol 1e−8 7.6e−4 (the
// individual poles 5.6 % off); gains 10 % slower than reported 0.1001 (FAIL at the limit 0.05).
#pragma once

#include <Eigen/Core>

#include <complex>
#include <string>
#include <vector>

namespace verify {

inline constexpr double kDecayFloor = 1e-7;        ///< window ends below this × max ‖z̃_i‖
inline constexpr double kDecayClusterTol = 1e-2;   ///< designed poles this close (relative) form a cluster
inline constexpr double kDecayNoInitialError = 1e-10;  ///< ‖z̃_i(0)‖ ≤ this × ‖z̃(0)‖: not measured

struct ChainDecay {
  int output = 0;
  int order = 0;
  bool measured = false;
  std::string note;                                 ///< why not measured (empty when measured)
  std::vector<std::complex<double>> designed;       ///< the reported design (run.poles[i])
  std::vector<std::complex<double>> identified;     ///< identified[j] matched to designed[j]
  double designed_rate = 0;    ///< min_j −Re p_des,j: the designed slowest rate
  /// −Re of the mean of the identified poles matched to the slowest designed cluster (for a
  /// simple slowest pole: that pole's rate). Its slowest member alone would scatter by ε^{1/k}
  /// on a k-fold pole (≈ 2 % on sls/stabilize's 6-fold −1.5); see slowest_pole_rate.
  double identified_rate = 0;
  double slowest_pole_rate = 0;  ///< min_j −Re p_id,j (for humans; ill-conditioned on repeated poles)
  double rate_deviation = 0;     ///< |identified_rate − designed_rate| / designed_rate
  double pole_deviation = 0;   ///< max_j |p_id,j − p_des,j| / |p_des,j| (ill-conditioned for repeated poles)
  double deviation = 0;        ///< max over clusters of δ_C (the check's value for this chain)
  double residual = 0;         ///< ‖Z₁ − Φ Z₀‖_F / ‖Z₁ − Z₀‖_F of the fit
  double t_start = 0, t_end = 0;  ///< the window
  int samples = 0;             ///< samples in the window
  double lag = 0;              ///< H = m h
};

/// Identify one chain from its samples: `t` uniform (a last shorter step is dropped), `z` one
/// row per sample (columns = the chain's coordinates), `designed` the chain's reported poles.
ChainDecay identify_chain_decay(const std::vector<double>& t, const Eigen::MatrixXd& z,
                                const std::vector<std::complex<double>>& designed, double floor = kDecayFloor);

/// Every chain of a run: z has the chains' columns side by side (orders[i] each).
std::vector<ChainDecay> identify_decay(const std::vector<double>& t, const Eigen::MatrixXd& z,
                                       const std::vector<int>& orders,
                                       const std::vector<std::vector<std::complex<double>>>& poles);

/// The deviation δ of identified poles from designed ones (matched in the same order), as
/// described above; exposed for tests.
double cluster_deviation(const std::vector<std::complex<double>>& designed,
                         const std::vector<std::complex<double>>& identified);

}  // namespace verify
