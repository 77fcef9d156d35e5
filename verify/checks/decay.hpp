// verify/checks/decay.hpp — the `decay` check: do the errors decay as the design claims?
//
// Two questions per error chain i (columns off … off+ρ−1 of z̃, ρ the chain's order), each with a
// verdict that cannot depend on the multiplicity or the conditioning of the design:
//
//   (a) Design, algebraically. The closed-loop block A_i of A_cl (built from the gains the
//       controller runs) has the poles the scenario / gains file claims. Its eigenvalues are
//       matched to the claimed poles and compared cluster by cluster (designed poles closer
//       than kDecayClusterTol · |p| form a cluster C of multiplicity k, mean c):
//           δ_C = ( |mean_C μ − c| + √|Σ_C (μ − mean_C μ)² − Σ_C (p − c)²| ) / |c|
//       The mean and the second power sum are coefficients of the cluster's characteristic
//       polynomial, so a round-off ε in A_i moves them by O(ε) where a single eigenvalue of a
//       k-fold pole moves by O(ε^{1/k}): δ_C is O(√ε) ≈ 1e−8 for every design, and exactly s for
//       gains (1 − s) slower than claimed. No data is involved.
//
//   (b) Logged decay against the claimed envelope. The claimed design's own response
//       ẑ_i(t) = e^{A_claim,i t} z̃_i(0) (A_claim,i the companion matrix of the claimed poles) and
//       the logged z̃_i are both reduced to a rate: minus the least-squares slope of ln‖·‖ over
//       the same window, from the peak of ‖ẑ_i‖ to its last sample above the floor
//           F_i = max(kDecayFloor · peak, kDecayNoiseMargin · ε_i),
//       ε_i = max_t ‖z̃_i − e^{A_cl t} z̃_i(0)‖. While ε_i is within linearity's own tolerance
//       (kDecayLinearTol · max(1, ‖z̃(0)‖∞)) it is the integrator's error, and a chain whose peak
//       is within 1/kDecayFloorCap of the floor has nothing measurable to decay (not applicable).
//       Above that tolerance ε_i is a defect, not noise (`linearity` fails): the window is then
//       [peak, kDecayFloorCap · peak] and the rate is measured all the same.
//       The deviation is |r_logged − r_claimed| / r_claimed. Both rates
//       come from the same window of the same kind of curve, so the t^{k−1} factor of a k-fold
//       pole (which makes ‖ẑ‖ decay slower than e^{−λt} early on) cancels instead of being read
//       as a slow pole; no pole is identified from data. In an exact loop the logged norm is off
//       by at most ε_i / F_i ≤ 1/kDecayNoiseMargin = 1e−3 relative at the window's end, over a
//       window of at least ln(1/kDecayFloorCap) = 6.9 in ln‖·‖: the rate error is ≤ 2e−4.
//       A loop 5 % slower than claimed reads ≈ 0.05.
//
// A chain's deviation is max(δ_design, δ_rate); the check's value is the worst chain's, limit
// 0.01 (`limits.decay`). A chain with nothing measurable to decay (a run that starts on the
// reference) is decided by (a) alone: it passes when its design is right.
#pragma once

#include <Eigen/Core>

#include <complex>
#include <string>
#include <vector>

namespace verify {

inline constexpr double kDecayClusterTol = 1e-2;       ///< designed poles this close (relative) form a cluster
inline constexpr double kDecayFloor = 1e-7;            ///< window ends at most this × the peak below it
inline constexpr double kDecayFloorCap = 1e-3;         ///< … and at least this × the peak
inline constexpr double kDecayNoiseMargin = 1e3;       ///< floor ≥ this × the chain's integrator error
inline constexpr double kDecayLinearTol = 1e-6;        ///< ε_i up to this × max(1, ‖z̃(0)‖∞) is noise (= linearity's limit)
inline constexpr int kDecayMinSamples = 10;            ///< fewer samples in the window: not measurable (FAIL)

struct ChainDecay {
  int output = 0;
  int order = 0;
  std::vector<std::complex<double>> designed;     ///< the claimed poles (scenario or gains file)
  std::vector<std::complex<double>> closed_loop;  ///< eig of A_cl's block, matched to designed[j]
  double design_deviation = 0;  ///< (a): δ of eig(A_i) from the claimed poles

  bool applicable = false;  ///< (b) applies: the chain's error rises above the noise floor
  bool measured = false;    ///< (b) was measured (applicable and a window of ≥ kDecayMinSamples)
  std::string note;         ///< why (b) was not measured
  double claimed_rate = 0;   ///< −slope of ln‖e^{A_claim t} z̃_i(0)‖ over the window [1/s]
  double logged_rate = 0;    ///< −slope of ln‖z̃_i(t)‖ over the same window [1/s]
  double rate_deviation = 0; ///< (b): |logged − claimed| / claimed
  double slowest_pole = 0;   ///< min_j −Re p_j of the claimed poles [1/s] (for humans)
  double noise = 0;          ///< ε_i: max ‖z̃_i − e^{A_cl t} z̃_i(0)‖
  double peak = 0;           ///< max ‖e^{A_claim t} z̃_i(0)‖ over the run
  double t_start = 0, t_end = 0;  ///< the window
  int samples = 0;

  double deviation = 0;  ///< max(design_deviation, rate_deviation): the chain's value
};

/// One chain: `t` sample times, `z` and `z_lin` (= e^{A_cl t} z̃(0)) one row per sample with the
/// chain's columns, `A` the chain's block of A_cl, `designed` its claimed poles, `zscale` =
/// max(1, ‖z̃(0)‖∞) of the whole run (linearity's scale).
ChainDecay chain_decay(const std::vector<double>& t, const Eigen::MatrixXd& z, const Eigen::MatrixXd& z_lin,
                       const Eigen::MatrixXd& A, const std::vector<std::complex<double>>& designed, double zscale);

/// Every chain of a run: z, z_lin and A_cl have the chains' columns side by side (orders[i] each).
std::vector<ChainDecay> decay_of_chains(const std::vector<double>& t, const Eigen::MatrixXd& z,
                                        const Eigen::MatrixXd& z_lin, const Eigen::MatrixXd& Acl,
                                        const std::vector<int>& orders,
                                        const std::vector<std::vector<std::complex<double>>>& poles);

/// δ of `actual` poles from `designed` ones (matched in the same order), as described above.
double cluster_deviation(const std::vector<std::complex<double>>& designed,
                         const std::vector<std::complex<double>>& actual);

/// `actual` reordered so that out[j] is matched to designed[j] (least Σ |Δp|²).
std::vector<std::complex<double>> match_poles(const std::vector<std::complex<double>>& designed,
                                              const std::vector<std::complex<double>>& actual);

}  // namespace verify
