#include "verify/decay.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace verify {

namespace {

using cplx = std::complex<double>;

/// identified poles reordered so that out[j] is matched to designed[j]: the assignment with
/// the least Σ |Δp|² (all permutations up to order 8, greedy nearest beyond).
std::vector<cplx> match(const std::vector<cplx>& designed, const std::vector<cplx>& identified) {
  const std::size_t n = designed.size();
  std::vector<cplx> out(n);
  if (n <= 8) {
    std::vector<std::size_t> perm(n), best;
    std::iota(perm.begin(), perm.end(), 0);
    double fbest = std::numeric_limits<double>::infinity();
    do {
      double f = 0;
      for (std::size_t j = 0; j < n && f < fbest; ++j) f += std::norm(identified[perm[j]] - designed[j]);
      if (f < fbest) fbest = f, best = perm;
    } while (std::next_permutation(perm.begin(), perm.end()));
    for (std::size_t j = 0; j < n; ++j) out[j] = identified[best[j]];
    return out;
  }
  std::vector<bool> used(n, false);
  for (std::size_t j = 0; j < n; ++j) {
    std::size_t b = 0;
    double fb = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < n; ++i)
      if (!used[i] && std::norm(identified[i] - designed[j]) < fb) fb = std::norm(identified[i] - designed[j]), b = i;
    used[b] = true;
    out[j] = identified[b];
  }
  return out;
}

double min_rate(const std::vector<cplx>& p) {
  double r = std::numeric_limits<double>::infinity();
  for (const auto& q : p) r = std::min(r, -q.real());
  return r;
}

/// Cluster labels of the designed poles: single linkage at kDecayClusterTol (relative).
std::vector<int> clusters(const std::vector<cplx>& designed, int& count) {
  const std::size_t n = designed.size();
  std::vector<int> label(n, -1);
  int nc = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (label[i] >= 0) continue;
    label[i] = nc;
    std::vector<std::size_t> stack{i};
    while (!stack.empty()) {
      const std::size_t a = stack.back();
      stack.pop_back();
      for (std::size_t b = 0; b < n; ++b)
        if (label[b] < 0 &&
            std::abs(designed[a] - designed[b]) <= kDecayClusterTol * std::max(std::abs(designed[a]), std::abs(designed[b])))
          label[b] = nc, stack.push_back(b);
    }
    ++nc;
  }
  count = nc;
  return label;
}

}  // namespace

double cluster_deviation(const std::vector<cplx>& designed, const std::vector<cplx>& identified) {
  const std::size_t n = designed.size();
  int nc = 0;
  const std::vector<int> label = clusters(designed, nc);
  double worst = 0;
  for (int c = 0; c < nc; ++c) {
    cplx md = 0, mi = 0;
    int k = 0;
    for (std::size_t j = 0; j < n; ++j)
      if (label[j] == c) md += designed[j], mi += identified[j], ++k;
    md /= static_cast<double>(k);
    mi /= static_cast<double>(k);
    cplx sd = 0, si = 0;  // second power sums about the cluster's mean
    for (std::size_t j = 0; j < n; ++j)
      if (label[j] == c) sd += (designed[j] - md) * (designed[j] - md), si += (identified[j] - mi) * (identified[j] - mi);
    const double d = (std::abs(mi - md) + std::sqrt(std::abs(si - sd))) / std::abs(md);
    worst = std::max(worst, d);
  }
  return worst;
}

ChainDecay identify_chain_decay(const std::vector<double>& t, const Eigen::MatrixXd& z, const std::vector<cplx>& designed,
                                double floor) {
  ChainDecay r;
  r.order = static_cast<int>(z.cols());
  r.designed = designed;
  r.designed_rate = min_rate(designed);
  const int n = r.order;
  const Eigen::Index N = std::min<Eigen::Index>(z.rows(), static_cast<Eigen::Index>(t.size()));
  if (N < 3 || n == 0) {
    r.note = "too few samples";
    return r;
  }
  // Uniform prefix of the grid.
  const double h = t[1] - t[0];
  if (!(h > 0)) {
    r.note = "the sample times are not increasing";
    return r;
  }
  Eigen::Index W = 2;
  while (W < N && std::abs((t[static_cast<std::size_t>(W)] - t[static_cast<std::size_t>(W - 1)]) - h) <= 1e-9 * h) ++W;
  // Window: up to the last sample at or above floor · max ‖z̃‖.
  double zmax = 0;
  for (Eigen::Index k = 0; k < W; ++k) zmax = std::max(zmax, z.row(k).norm());
  if (!(zmax > 0)) {
    r.note = "no initial error";
    return r;
  }
  Eigen::Index last = 0;
  for (Eigen::Index k = 0; k < W; ++k)
    if (z.row(k).norm() >= floor * zmax) last = k;
  W = last + 1;
  r.t_start = t[0];
  r.t_end = t[static_cast<std::size_t>(last)];
  r.samples = static_cast<int>(W);
  // Lag H = m h ≈ 1 / max |p_des|, at most a third of the window.
  double rho = 0;
  for (const auto& p : designed) rho = std::max(rho, std::abs(p));
  Eigen::Index m = rho > 0 ? static_cast<Eigen::Index>(std::lround(1.0 / (rho * h))) : 1;
  m = std::clamp<Eigen::Index>(m, 1, std::max<Eigen::Index>(1, (W - 1) / 3));
  const Eigen::Index P = W - m;  // pairs (z̃_k, z̃_{k+m})
  if (P < 2 * n + 2) {
    r.note = "too few samples above the noise floor (" + std::to_string(W) + " in the window, order " + std::to_string(n) + ")";
    return r;
  }
  r.lag = static_cast<double>(m) * h;
  // Equilibrated least squares Y0 M = Y1, Y = Z D: M = D⁻¹ Φᵀ D, similar to Φᵀ.
  Eigen::VectorXd D(n);
  for (int j = 0; j < n; ++j) {
    const double s = z.col(j).head(W).norm();
    D(j) = s > 0 ? 1.0 / s : 1.0;
  }
  const Eigen::MatrixXd Y0 = z.block(0, 0, P, n) * D.asDiagonal();
  const Eigen::MatrixXd Y1 = z.block(m, 0, P, n) * D.asDiagonal();
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(Y0);
  if (qr.rank() < n) {
    r.note = "the window does not excite every mode of the chain (rank " + std::to_string(qr.rank()) + " of " +
             std::to_string(n) + ")";
    return r;
  }
  const Eigen::MatrixXd M = qr.solve(Y1);
  const double dn = (Y1 - Y0).norm();
  r.residual = dn > 0 ? (Y1 - Y0 * M).norm() / dn : 0.0;
  const Eigen::EigenSolver<Eigen::MatrixXd> es(M, false);
  std::vector<cplx> id(static_cast<std::size_t>(n));
  for (int j = 0; j < n; ++j) id[static_cast<std::size_t>(j)] = std::log(cplx(es.eigenvalues()(j))) / r.lag;
  r.identified = match(designed, id);
  r.slowest_pole_rate = min_rate(r.identified);
  {  // the slowest designed cluster's identified mean (well-conditioned, unlike its slowest member)
    int nc = 0;
    const std::vector<int> label = clusters(designed, nc);
    double best = std::numeric_limits<double>::infinity();
    for (int c = 0; c < nc; ++c) {
      cplx md = 0, mi = 0;
      int k = 0;
      for (int j = 0; j < n; ++j)
        if (label[static_cast<std::size_t>(j)] == c)
          md += designed[static_cast<std::size_t>(j)], mi += r.identified[static_cast<std::size_t>(j)], ++k;
      if (-md.real() / k < best) best = -md.real() / k, r.identified_rate = -mi.real() / k;
    }
  }
  r.rate_deviation = std::abs(r.identified_rate - r.designed_rate) / r.designed_rate;
  for (int j = 0; j < n; ++j)
    r.pole_deviation = std::max(r.pole_deviation, std::abs(r.identified[static_cast<std::size_t>(j)] - designed[static_cast<std::size_t>(j)]) /
                                                      std::abs(designed[static_cast<std::size_t>(j)]));
  r.deviation = cluster_deviation(designed, r.identified);
  if (!std::isfinite(r.deviation)) {  // Φ singular or not finite: fails like an unmeasurable run
    r.deviation = 1.0;
    r.note = "the identified poles are not finite";
  }
  r.measured = true;
  return r;
}

std::vector<ChainDecay> identify_decay(const std::vector<double>& t, const Eigen::MatrixXd& z, const std::vector<int>& orders,
                                       const std::vector<std::vector<cplx>>& poles) {
  std::vector<ChainDecay> out;
  const double total0 = z.rows() > 0 ? z.row(0).norm() : 0.0;
  for (std::size_t i = 0, off = 0; i < orders.size(); off += static_cast<std::size_t>(orders[i]), ++i) {
    const Eigen::Index o = static_cast<Eigen::Index>(off), w = orders[i];
    ChainDecay c;
    if (z.rows() > 0 && z.row(0).segment(o, w).norm() > kDecayNoInitialError * total0) {
      c = identify_chain_decay(t, z.middleCols(o, w), poles[i]);
    } else {
      c.order = orders[i];
      c.designed = poles[i];
      c.designed_rate = min_rate(poles[i]);
      c.note = "no initial error";
    }
    c.output = static_cast<int>(i);
    out.push_back(std::move(c));
  }
  return out;
}

}  // namespace verify
