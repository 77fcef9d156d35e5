#include "verify/checks/decay.hpp"

#include "qsf/gains.hpp"
#include "verify/checks/checks.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace verify {

namespace {

using cplx = std::complex<double>;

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

/// Minus the least-squares slope of ln‖row k of z‖ against t_k over rows [k0, k1].
double log_norm_rate(const std::vector<double>& t, const Eigen::MatrixXd& z, Eigen::Index k0, Eigen::Index k1) {
  double st = 0, sy = 0;
  const double n = static_cast<double>(k1 - k0 + 1);
  auto lnorm = [&](Eigen::Index k) { return std::log(std::max(z.row(k).norm(), std::numeric_limits<double>::min())); };
  for (Eigen::Index k = k0; k <= k1; ++k) st += t[static_cast<std::size_t>(k)], sy += lnorm(k);
  const double tm = st / n, ym = sy / n;
  double sxy = 0, sxx = 0;
  for (Eigen::Index k = k0; k <= k1; ++k) {
    const double dt = t[static_cast<std::size_t>(k)] - tm;
    sxy += dt * (lnorm(k) - ym), sxx += dt * dt;
  }
  return sxx > 0 ? -sxy / sxx : 0.0;
}

/// (a): the eigenvalues of the chain's block of A_cl against the claimed poles.
void check_design(ChainDecay& c, const Eigen::MatrixXd& A) {
  const Eigen::EigenSolver<Eigen::MatrixXd> es(A, false);
  std::vector<cplx> mu(static_cast<std::size_t>(A.rows()));
  for (Eigen::Index j = 0; j < A.rows(); ++j) mu[static_cast<std::size_t>(j)] = es.eigenvalues()(j);
  c.closed_loop = match_poles(c.designed, mu);
  c.design_deviation = cluster_deviation(c.designed, c.closed_loop);
  if (!std::isfinite(c.design_deviation)) c.design_deviation = 1.0;
}

/// (b): the logged decay rate against the claimed envelope's on the same window.
void check_rate(ChainDecay& c, const std::vector<double>& t, const Eigen::MatrixXd& z, const Eigen::MatrixXd& z_lin,
                double zscale) {
  const Eigen::Index N = std::min<Eigen::Index>(z.rows(), static_cast<Eigen::Index>(t.size()));
  const Eigen::VectorXd z0 = z.row(0).transpose();
  const Eigen::MatrixXd A_claim = qsf::closed_loop_matrix({qsf::chain_gains(c.designed)});
  const Eigen::MatrixXd zhat = linear_prediction(A_claim, z0, std::vector<double>(t.begin(), t.begin() + N));
  Eigen::Index kpeak = 0;
  for (Eigen::Index k = 0; k < N; ++k) {
    c.noise = std::max(c.noise, (z.row(k) - z_lin.row(k)).norm());
    if (zhat.row(k).norm() > c.peak) c.peak = zhat.row(k).norm(), kpeak = k;
  }
  const bool noise_is_integrator = c.noise <= kDecayLinearTol * zscale;
  double floor = std::max(kDecayFloor * c.peak, kDecayNoiseMargin * c.noise);
  if (noise_is_integrator && !(floor < kDecayFloorCap * c.peak)) {  // (strict: an error that is exactly 0 too)
    c.note = "no error to decay: the error stays within 3 decades of the integrator's (peak " + std::to_string(c.peak) + ")";
    return;
  }
  c.applicable = true;
  if (!noise_is_integrator) floor = kDecayFloorCap * c.peak;  // a defect, not noise: measure the first 3 decades
  Eigen::Index kend = kpeak;
  for (Eigen::Index k = kpeak; k < N; ++k)
    if (zhat.row(k).norm() >= floor) kend = k;
  c.t_start = t[static_cast<std::size_t>(kpeak)];
  c.t_end = t[static_cast<std::size_t>(kend)];
  c.samples = static_cast<int>(kend - kpeak + 1);
  if (c.samples < kDecayMinSamples) {
    c.note = "not measurable: " + std::to_string(c.samples) + " samples in the window (raise sample_rate or duration)";
    c.rate_deviation = 1.0;
    return;
  }
  c.claimed_rate = log_norm_rate(t, zhat, kpeak, kend);
  c.logged_rate = log_norm_rate(t, z, kpeak, kend);
  c.rate_deviation = std::abs(c.logged_rate - c.claimed_rate) / std::abs(c.claimed_rate);
  if (!std::isfinite(c.rate_deviation)) c.rate_deviation = 1.0, c.note = "the logged error is not finite";
  c.measured = true;
}

}  // namespace

std::vector<cplx> match_poles(const std::vector<cplx>& designed, const std::vector<cplx>& actual) {
  const std::size_t n = designed.size();
  std::vector<cplx> out(n);
  if (n <= 8) {  // every assignment
    std::vector<std::size_t> perm(n), best;
    std::iota(perm.begin(), perm.end(), 0);
    double fbest = std::numeric_limits<double>::infinity();
    do {
      double f = 0;
      for (std::size_t j = 0; j < n && f < fbest; ++j) f += std::norm(actual[perm[j]] - designed[j]);
      if (f < fbest) fbest = f, best = perm;
    } while (std::next_permutation(perm.begin(), perm.end()));
    if (best.empty()) best = perm;  // non-finite poles: keep the order
    for (std::size_t j = 0; j < n; ++j) out[j] = actual[best[j]];
    return out;
  }
  std::vector<bool> used(n, false);  // greedy nearest beyond order 8
  for (std::size_t j = 0; j < n; ++j) {
    std::size_t b = 0;
    double fb = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < n; ++i)
      if (!used[i] && (std::norm(actual[i] - designed[j]) < fb || fb == std::numeric_limits<double>::infinity()))
        fb = std::norm(actual[i] - designed[j]), b = i;
    used[b] = true;
    out[j] = actual[b];
  }
  return out;
}

double cluster_deviation(const std::vector<cplx>& designed, const std::vector<cplx>& actual) {
  const std::size_t n = designed.size();
  int nc = 0;
  const std::vector<int> label = clusters(designed, nc);
  double worst = 0;
  for (int c = 0; c < nc; ++c) {
    cplx md = 0, ma = 0;
    int k = 0;
    for (std::size_t j = 0; j < n; ++j)
      if (label[j] == c) md += designed[j], ma += actual[j], ++k;
    md /= static_cast<double>(k);
    ma /= static_cast<double>(k);
    cplx sd = 0, sa = 0;  // second power sums about the cluster's mean
    for (std::size_t j = 0; j < n; ++j)
      if (label[j] == c) sd += (designed[j] - md) * (designed[j] - md), sa += (actual[j] - ma) * (actual[j] - ma);
    worst = std::max(worst, (std::abs(ma - md) + std::sqrt(std::abs(sa - sd))) / std::abs(md));
  }
  return worst;
}

ChainDecay chain_decay(const std::vector<double>& t, const Eigen::MatrixXd& z, const Eigen::MatrixXd& z_lin,
                       const Eigen::MatrixXd& A, const std::vector<cplx>& designed, double zscale) {
  ChainDecay c;
  c.order = static_cast<int>(z.cols());
  c.designed = designed;
  c.slowest_pole = min_rate(designed);
  check_design(c, A);
  if (z.rows() < 2 || t.size() < 2)
    c.note = "too few samples";
  else
    check_rate(c, t, z, z_lin, zscale);
  c.deviation = std::max(c.design_deviation, c.rate_deviation);
  return c;
}

std::vector<ChainDecay> decay_of_chains(const std::vector<double>& t, const Eigen::MatrixXd& z, const Eigen::MatrixXd& z_lin,
                                        const Eigen::MatrixXd& Acl, const std::vector<int>& orders,
                                        const std::vector<std::vector<cplx>>& poles) {
  std::vector<ChainDecay> out;
  const double zscale = std::max(1.0, z.rows() > 0 ? z.row(0).cwiseAbs().maxCoeff() : 0.0);
  for (std::size_t i = 0, off = 0; i < orders.size(); off += static_cast<std::size_t>(orders[i]), ++i) {
    const Eigen::Index o = static_cast<Eigen::Index>(off), w = orders[i];
    ChainDecay c = chain_decay(t, z.middleCols(o, w), z_lin.middleCols(o, w), Acl.block(o, o, w, w), poles[i], zscale);
    c.output = static_cast<int>(i);
    out.push_back(std::move(c));
  }
  return out;
}

}  // namespace verify
