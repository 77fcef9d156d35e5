#include "qsf/gains.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace qsf {

Eigen::VectorXd chain_gains(const ChainPoles& poles) {
  const int r = static_cast<int>(poles.size());
  if (r == 0) throw std::invalid_argument("chain_gains: a chain needs at least one pole");
  // Monic polynomial coefficients c[0..r], c[r] = 1, built by multiplying (s − p).
  std::vector<std::complex<double>> c(r + 1, 0.0);
  c[0] = 1.0;
  int deg = 0;
  for (const auto& p : poles) {
    if (!std::isfinite(p.real()) || !std::isfinite(p.imag()))
      throw std::invalid_argument("chain_gains: pole is not finite");
    for (int k = deg + 1; k >= 1; --k) c[k] = c[k - 1] - p * c[k];
    c[0] = -p * c[0];
    ++deg;
  }
  Eigen::VectorXd K(r);
  for (int k = 0; k < r; ++k) {
    const double scale = std::max(1.0, std::abs(c[k]));
    if (std::abs(c[k].imag()) > 1e-9 * scale)
      throw std::invalid_argument("chain_gains: complex poles must come in conjugate pairs");
    K(k) = -c[k].real();  // s^r + Σ c_k s^k  ⇒  K_k = −c_k
  }
  return K;
}

std::vector<double> slowest_poles(const std::vector<ChainPoles>& chains) {
  std::vector<double> v;
  for (const auto& chain : chains) {
    double slowest = -std::numeric_limits<double>::infinity();
    for (const auto& p : chain) slowest = std::max(slowest, p.real());
    v.push_back(slowest);
  }
  return v;
}

Eigen::MatrixXd closed_loop_matrix(const std::vector<Eigen::VectorXd>& gains) {
  int nz = 0;
  for (const auto& K : gains) nz += static_cast<int>(K.size());
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(nz, nz);
  int off = 0;
  for (const auto& K : gains) {
    const int r = static_cast<int>(K.size());
    for (int k = 0; k + 1 < r; ++k) A(off + k, off + k + 1) = 1.0;  // A_c: chain of integrators
    A.block(off + r - 1, off, 1, r) = K.transpose();               // B_c K
    off += r;
  }
  return A;
}

bool is_hurwitz(const Eigen::MatrixXd& A) {
  if (A.size() == 0) return true;
  Eigen::EigenSolver<Eigen::MatrixXd> es(A, false);
  for (int i = 0; i < es.eigenvalues().size(); ++i)
    if (!(es.eigenvalues()(i).real() < 0.0)) return false;
  return true;
}

DesignedDecay designed_decay(const std::vector<ChainPoles>& chains) {
  DesignedDecay d{std::numeric_limits<double>::infinity(), 1};
  for (const auto& ch : chains) {
    for (const auto& p : ch) d.rate = std::min(d.rate, -p.real());
  }
  // Multiplicity of the slowest pole across all chains (a chain's modes are independent of the
  // others', so only multiplicity within a chain makes t^k e^{−λt}).
  for (const auto& ch : chains) {
    int mult = 0;
    for (const auto& p : ch)
      if (std::abs(-p.real() - d.rate) < 1e-9 * std::max(1.0, d.rate)) ++mult;
    d.max_multiplicity = std::max(d.max_multiplicity, mult);
  }
  return d;
}

}  // namespace qsf
