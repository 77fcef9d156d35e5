// verify/loop/dormand_prince.cpp — see dormand_prince.hpp for the method and the contract.
#include "verify/loop/dormand_prince.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <utility>

namespace verify {

namespace {

// Dormand & Prince (1980) 5(4), the FSAL pair (Hairer, Nørsett & Wanner, Solving ODEs I, table
// II.5.2). Row 7 is the 5th-order solution; e_i = b_i − b̂_i gives the error of the 4th-order one.
constexpr double c2 = 1.0 / 5, c3 = 3.0 / 10, c4 = 4.0 / 5, c5 = 8.0 / 9;
constexpr double a21 = 1.0 / 5;
constexpr double a31 = 3.0 / 40, a32 = 9.0 / 40;
constexpr double a41 = 44.0 / 45, a42 = -56.0 / 15, a43 = 32.0 / 9;
constexpr double a51 = 19372.0 / 6561, a52 = -25360.0 / 2187, a53 = 64448.0 / 6561, a54 = -212.0 / 729;
constexpr double a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247, a64 = 49.0 / 176,
                 a65 = -5103.0 / 18656;
constexpr double a71 = 35.0 / 384, a73 = 500.0 / 1113, a74 = 125.0 / 192, a75 = -2187.0 / 6784, a76 = 11.0 / 84;
constexpr double e1 = 71.0 / 57600, e3 = -71.0 / 16695, e4 = 71.0 / 1920, e5 = -17253.0 / 339200,
                 e6 = 22.0 / 525, e7 = -1.0 / 40;

// Step-size control as DOPRI5's defaults: PI controller (Gustafsson), h_new = h / fac with
// fac = err^(1/5 − 0.75 β) / err_old^β / safety, limited to a change by [0.2, 10].
constexpr double beta = 0.04, expo1 = 0.2 - 0.75 * beta, safety = 0.9, fac_min = 0.2, fac_max = 10;
constexpr int max_recoverable = 10;  // recoverable RHS failures in a row (CVODE's maxncf)
constexpr double uround = std::numeric_limits<double>::epsilon();

[[noreturn]] void fail(int flag, const char* name, const std::string& detail) {
  throw CvodeError("DormandPrince", flag, name, detail);
}

std::string number(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

std::string at_time(const char* what, double t) {
  std::ostringstream os;
  os.precision(17);
  os << what << " at t = " << t;
  return os.str();
}

}  // namespace

DormandPrince::DormandPrince(OdeSystem& system, double t0, std::span<const double> y0, const CvodeOptions& options)
    : system_(system), opts_(options), n_(system.dim()), nroots_(system.num_roots()), t_(t0) {
  const auto n = static_cast<std::size_t>(n_), k = static_cast<std::size_t>(nroots_);
  y_.assign(y0.begin(), y0.end());
  ynew_.assign(n, 0.0), ytmp_.assign(n, 0.0), w_.assign(n, 0.0);
  for (auto& stage : k_) stage.assign(n, 0.0);
  for (auto* g : {&g_lo_, &g_hi_, &g_a_, &g_b_, &g_mid_}) g->assign(k, 0.0);
  direction_.resize(k);
  for (int i = 0; i < nroots_; ++i) direction_[static_cast<std::size_t>(i)] = system.root_direction(i);
  // As CVodeSStolerances: finite, rtol ≥ 0; atol > 0 here (a zero weight would divide by zero).
  if (!(std::isfinite(opts_.rtol) && opts_.rtol >= 0 && std::isfinite(opts_.atol) && opts_.atol > 0))
    fail(-22, "DP_ILL_INPUT", "tolerances rtol = " + number(opts_.rtol) + ", atol = " + number(opts_.atol) +
                                  ": need finite rtol >= 0 and atol > 0");
}

void DormandPrince::reinit(double t0, std::span<const double> y0, std::span<const double> g0) {
  if (!g0.empty() && g0.size() != g_lo_.size())
    throw std::invalid_argument("verify::DormandPrince::reinit: g0 has " + std::to_string(g0.size()) + " values, num_roots() is " +
                                std::to_string(g_lo_.size()));
  std::copy(y0.begin(), y0.end(), y_.begin());
  t_ = t0;
  fsal_ = false;
  g_known_ = nroots_ > 0 && !g0.empty();
  if (g_known_) std::copy(g0.begin(), g0.end(), g_lo_.begin());
  st_ = {};
}

int DormandPrince::rhs(double t, const double* y, double* f) {
  ++st_.rhs_evals;
  const int ret = system_.rhs(t, y, f);
  if (ret < 0) {
    std::ostringstream os;
    os.precision(17);
    os << "OdeSystem::rhs returned " << ret << " (unrecoverable) at t = " << t;
    fail(-8, "DP_RHSFUNC_FAIL", os.str());
  }
  return ret;
}

void DormandPrince::roots(double t, const double* y, double* g) {
  ++st_.root_evals;
  if (const int ret = system_.roots(t, y, g); ret != 0)
    fail(-12, "DP_RTFUNC_FAIL", at_time(("OdeSystem::roots returned " + std::to_string(ret)).c_str(), t));
}

void DormandPrince::error_weights() {
  for (int i = 0; i < n_; ++i) w_[static_cast<std::size_t>(i)] = 1.0 / (opts_.rtol * std::abs(y_[static_cast<std::size_t>(i)]) + opts_.atol);
}

// DOPRI5's starting step (Hairer, Nørsett & Wanner §II.4): from the sizes of y, F and an Euler
// step's change in F, the step whose 5th-order term would be 0.01; never past tout.
double DormandPrince::initial_step(double tout) {
  const double* f0 = k_[0].data();
  double dny = 0, dnf = 0;
  for (int i = 0; i < n_; ++i) {
    const auto j = static_cast<std::size_t>(i);
    dny += (y_[j] * w_[j]) * (y_[j] * w_[j]), dnf += (f0[j] * w_[j]) * (f0[j] * w_[j]);
  }
  double hmax = tout - t_;
  if (opts_.max_step > 0) hmax = std::min(hmax, opts_.max_step);
  double h = (dnf <= 1e-10 || dny <= 1e-10) ? 1e-6 : 0.01 * std::sqrt(dny / dnf);
  h = std::min(h, hmax);
  for (int i = 0; i < n_; ++i) ytmp_[static_cast<std::size_t>(i)] = y_[static_cast<std::size_t>(i)] + h * f0[i];
  const double t_probe = h == tout - t_ ? tout : t_ + h;  // (t_ + (tout − t_) may round past tout)
  if (rhs(t_probe, ytmp_.data(), k_[1].data()) != 0) return h;  // a recoverable failure: start small
  double der2 = 0;
  for (int i = 0; i < n_; ++i) {
    const auto j = static_cast<std::size_t>(i);
    const double d = (k_[1][j] - f0[j]) * w_[j];
    der2 += d * d;
  }
  const double der12 = std::max(std::sqrt(der2) / h, std::sqrt(dnf));
  const double h1 = der12 <= 1e-15 ? std::max(1e-6, h * 1e-3) : std::pow(0.01 / der12, 0.2);
  return std::min({100 * h, h1, hmax});
}

// One Dormand–Prince step from (t_, y_) with k_[0] = F(t_, y_) to t_end = t_ + h: ynew_, k_[1..6]
// (k_[6] = F(t_end, ynew_), the next step's k_[0]) and the WRMS norm of the error estimate.
int DormandPrince::step(double t_end, double h, double& err) {
  const std::size_t n = y_.size();
  const double* y = y_.data();
  double* yt = ytmp_.data();
  double *k1 = k_[0].data(), *k2 = k_[1].data(), *k3 = k_[2].data(), *k4 = k_[3].data(), *k5 = k_[4].data(),
         *k6 = k_[5].data(), *k7 = k_[6].data();
  for (std::size_t i = 0; i < n; ++i) yt[i] = y[i] + h * a21 * k1[i];
  if (int r = rhs(t_ + c2 * h, yt, k2)) return r;
  for (std::size_t i = 0; i < n; ++i) yt[i] = y[i] + h * (a31 * k1[i] + a32 * k2[i]);
  if (int r = rhs(t_ + c3 * h, yt, k3)) return r;
  for (std::size_t i = 0; i < n; ++i) yt[i] = y[i] + h * (a41 * k1[i] + a42 * k2[i] + a43 * k3[i]);
  if (int r = rhs(t_ + c4 * h, yt, k4)) return r;
  for (std::size_t i = 0; i < n; ++i) yt[i] = y[i] + h * (a51 * k1[i] + a52 * k2[i] + a53 * k3[i] + a54 * k4[i]);
  if (int r = rhs(t_ + c5 * h, yt, k5)) return r;
  for (std::size_t i = 0; i < n; ++i)
    yt[i] = y[i] + h * (a61 * k1[i] + a62 * k2[i] + a63 * k3[i] + a64 * k4[i] + a65 * k5[i]);
  if (int r = rhs(t_end, yt, k6)) return r;
  double* yn = ynew_.data();
  for (std::size_t i = 0; i < n; ++i) yn[i] = y[i] + h * (a71 * k1[i] + a73 * k3[i] + a74 * k4[i] + a75 * k5[i] + a76 * k6[i]);
  if (int r = rhs(t_end, yn, k7)) return r;
  double sum = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double e = h * (e1 * k1[i] + e3 * k3[i] + e4 * k4[i] + e5 * k5[i] + e6 * k6[i] + e7 * k7[i]) * w_[i];
    sum += e * e;
  }
  err = std::sqrt(sum / static_cast<double>(n));
  return 0;
}

StepResult DormandPrince::advance_to(double tout) {
  if (tout < t_) throw std::invalid_argument("verify::DormandPrince: integrates forward only (tout < t)");
  StepResult res;
  res.t = t_;
  if (tout == t_) return res;
  if (!fsal_) {
    if (rhs(t_, y_.data(), k_[0].data()) != 0)
      fail(-9, "DP_FIRST_RHSFUNC_ERR", at_time("OdeSystem::rhs failed recoverably at the start point", t_));
    fsal_ = true;
  }
  error_weights();
  if (!(h_ > 0)) h_ = initial_step(tout);  // (also after a NaN)
  if (!(h_ > 0)) h_ = std::min(1e-6, tout - t_);
  if (nroots_ > 0 && !g_known_) roots(t_, y_.data(), g_lo_.data()), g_known_ = true;
  const long max_steps = opts_.max_steps > 0 ? opts_.max_steps : 500;  // 0: CVODE's default, as documented
  long steps = 0;
  int recoverable = 0;
  bool nonfinite_error = false;  // the last rejection's error estimate was NaN or inf
  while (t_ < tout) {
    if (steps >= max_steps)
      fail(-1, "DP_TOO_MUCH_WORK", at_time((std::to_string(steps) + " steps taken before reaching tout = " + number(tout)).c_str(), t_));
    double h = opts_.max_step > 0 ? std::min(h_, opts_.max_step) : h_;
    const double h_natural = h;
    // Land on tout when it is within the step, or within 1 % beyond it (never leave a sliver) —
    // unless that stretch would exceed max_step by more than the rounding of t.
    const bool stretch_ok = !(opts_.max_step > 0 && tout - t_ > opts_.max_step * (1 + 1e-10));
    const bool landing = t_ + h >= tout || (t_ + 1.01 * h >= tout && stretch_ok);
    const double t_end = landing ? tout : t_ + h;
    h = t_end - t_;
    if (!(t_end > t_))
      fail(-3, "DP_ERR_FAILURE",
           at_time(nonfinite_error ? "the step size fell below what t resolves (the error estimate was not finite: F gave NaN or inf)"
                                   : "the step size fell below what t resolves",
                   t_));
    double err = 0;
    if (const int r = step(t_end, h, err); r > 0) {
      if (++recoverable >= max_recoverable)
        fail(-10, "DP_REPTD_RHSFUNC_ERR", at_time("OdeSystem::rhs failed recoverably 10 times in a row", t_));
      h_ = 0.25 * h, rejected_ = true;
      continue;
    }
    recoverable = 0;
    const double fac11 = std::pow(err, expo1);
    if (!(err <= 1)) {  // rejected (also a NaN error: retry smaller, and fail at the resolution of t)
      ++st_.err_test_fails;
      nonfinite_error = !std::isfinite(err);
      h_ = std::isfinite(err) ? h * std::max(fac_min, safety / fac11) : fac_min * h;
      rejected_ = true;
      continue;
    }
    double fac = std::clamp(fac11 / std::pow(facold_, beta) / safety, 1 / fac_max, 1 / fac_min);
    double h_new = h / fac;
    if (rejected_) h_new = std::min(h_new, h);
    // A step cut well short to land says little about the next one: try the natural step again
    // (its error history, facold_, is not the short step's either).
    const bool shortened = landing && h < h_natural;
    if (landing && h < 0.5 * h_natural) h_new = std::max(h_new, h_natural);
    if (!shortened) facold_ = std::max(err, 1e-4);
    rejected_ = false;
    ++st_.steps, ++steps;
    st_.last_step = h;
    h_ = h_new;
    if (nroots_ > 0) {
      roots(t_end, ynew_.data(), g_hi_.data());
      if (any_crossing(g_lo_, g_hi_)) return locate_root(t_, t_end);
      std::swap(g_lo_, g_hi_);
    }
    accept(t_end);
    if (t_ < tout) error_weights();
  }
  res.t = t_;
  return res;
}

void DormandPrince::accept(double t_end) {
  std::swap(y_, ynew_);
  std::swap(k_[0], k_[6]);  // first same as last
  t_ = t_end;
}

bool DormandPrince::crosses(int i, double lo, double hi) const {
  const int dir = direction_[static_cast<std::size_t>(i)];
  if (lo < 0 && hi >= 0) return dir >= 0;  // increasing (reaching 0 counts)
  if (lo > 0 && hi <= 0) return dir <= 0;  // decreasing
  return false;                            // no change, or not watched yet (lo = 0)
}

bool DormandPrince::any_crossing(const std::vector<double>& lo, const std::vector<double>& hi) const {
  for (int i = 0; i < nroots_; ++i)
    if (crosses(i, lo[static_cast<std::size_t>(i)], hi[static_cast<std::size_t>(i)])) return true;
  return false;
}

// Cubic Hermite interpolant of the step [t0, t0 + h] through y_, k_[0] and ynew_, k_[6].
void DormandPrince::interpolate(double t0, double h, double t, double* out) const {
  const double s = (t - t0) / h, s1 = s - 1;
  for (std::size_t i = 0; i < y_.size(); ++i) {
    const double dy = ynew_[i] - y_[i];
    out[i] = y_[i] + s * dy + s * s1 * ((1 - 2 * s) * dy + s1 * h * k_[0][i] + s * h * k_[6][i]);
  }
}

// The first crossing in the step [t0, t0 + h] (known to hold one): the Illinois algorithm on the
// interpolant as CVODE's cvRootfind, bracketing [tlo, thi] until it is ttol wide; returns thi,
// where the crossing functions have their new sign, and continues the integration from there.
StepResult DormandPrince::locate_root(double t0, double t1) {
  const double h = t1 - t0;
  const double ttol = 100 * uround * (std::abs(t1) + std::abs(h));
  double tlo = t0, thi = t1, alpha = 1;
  g_a_ = g_lo_, g_b_ = g_hi_;
  int side = 0, sideprev = -1;
  for (int iter = 0; iter < 200 && thi - tlo > ttol; ++iter) {
    // The crossing function whose secant root comes first.
    int imax = -1;
    double best = -1;
    for (int i = 0; i < nroots_; ++i) {
      const auto j = static_cast<std::size_t>(i);
      if (!crosses(i, g_a_[j], g_b_[j])) continue;
      const double frac = std::abs(g_b_[j]) / std::abs(g_b_[j] - alpha * g_a_[j]);
      if (frac > best) best = frac, imax = i;
    }
    if (imax < 0) break;
    alpha = sideprev == side ? (side == 2 ? 2 * alpha : 0.5 * alpha) : 1;
    const auto m = static_cast<std::size_t>(imax);
    double tmid = thi - (thi - tlo) * g_b_[m] / (g_b_[m] - alpha * g_a_[m]);
    const double frac_sub = (thi - tlo) / ttol > 5 ? 0.1 : 0.5 / ((thi - tlo) / ttol);
    if (!(std::abs(tmid - tlo) >= 0.5 * ttol)) tmid = tlo + frac_sub * (thi - tlo);
    if (!(std::abs(thi - tmid) >= 0.5 * ttol)) tmid = thi - frac_sub * (thi - tlo);
    interpolate(t0, h, tmid, ytmp_.data());
    roots(tmid, ytmp_.data(), g_mid_.data());
    sideprev = side;
    if (any_crossing(g_a_, g_mid_)) {
      thi = tmid, std::swap(g_b_, g_mid_), side = 1;
    } else {
      tlo = tmid, std::swap(g_a_, g_mid_), side = 2;
    }
  }
  StepResult res;
  res.status = StepStatus::root_found;
  res.t = thi;
  for (int i = 0; i < nroots_; ++i) {
    const auto j = static_cast<std::size_t>(i);
    if (crosses(i, g_a_[j], g_b_[j])) res.roots.push_back({i, g_a_[j] < 0 ? 1 : -1});
  }
  if (thi < t1) {
    interpolate(t0, h, thi, ytmp_.data());
    std::swap(y_, ytmp_);
  } else {
    std::swap(y_, ynew_);
  }
  t_ = thi;
  fsal_ = false;  // F at the root is evaluated when the integration continues
  g_lo_ = g_b_;
  ++st_.roots_found;
  return res;
}

CvodeStats DormandPrince::stats() const {
  CvodeStats st = st_;
  st.last_order = 5;
  st.t = t_;
  return st;
}

}  // namespace verify
