// qsf/gains.hpp — tracking gains for chains of integrators from their closed-loop poles.
//
// Each output y_i with total order ρ_i gives an error chain z̃_i = [e_i, ė_i, …, e_i^(ρ_i−1)],
// e_i = y_i − y_d,i. The QSF makes e_i^(ρ_i) = K_i z̃_i (thesis (6.15)–(6.16), (5.22)), so
//     ż̃ = A_cl z̃,   A_cl = A_c + B_c K   (block-diagonal companion matrices).
// K_i is chosen so that the chain's characteristic polynomial is Π_j (s − p_ij):
//     s^ρ − Σ_k K_ik s^k = Π_j (s − p_ij).
// Complex poles must come in conjugate pairs so the gains are real.
#pragma once

#include <Eigen/Core>

#include <complex>
#include <vector>

namespace qsf {

/// Poles of one error chain; size = the chain's order.
using ChainPoles = std::vector<std::complex<double>>;

/// Gains K_i (size ρ) with s^ρ − Σ K_k s^k = Π (s − p). Throws std::invalid_argument when the
/// poles are not closed under conjugation or a pole is not finite.
Eigen::VectorXd chain_gains(const ChainPoles& poles);

/// Per chain, the real part of its slowest pole (the largest real part): the default integral pole
/// of integral action, which keeps the design's slowest decay rate.
std::vector<double> slowest_poles(const std::vector<ChainPoles>& chains);

/// Block-diagonal A_cl = A_c + B_c K for chains with the given gains (6.15)–(6.16).
Eigen::MatrixXd closed_loop_matrix(const std::vector<Eigen::VectorXd>& gains);

/// True when every eigenvalue of A has a strictly negative real part.
bool is_hurwitz(const Eigen::MatrixXd& A);

/// The slowest designed decay rate λ = min_j −Re(p_j) over all chains, and the largest pole
/// multiplicity (reported with the design; the `decay` check identifies each chain instead).
struct DesignedDecay {
  double rate;
  int max_multiplicity;
};
DesignedDecay designed_decay(const std::vector<ChainPoles>& chains);

}  // namespace qsf
