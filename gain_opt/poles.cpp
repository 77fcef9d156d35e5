#include "gain_opt/poles.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace gain_opt {

ChainMode chain_mode_from_string(const std::string& s) {
  if (s == "repeated") return ChainMode::repeated;
  if (s == "spread") return ChainMode::spread;
  if (s == "complex") return ChainMode::complex;
  if (s == "fixed") return ChainMode::fixed;
  throw std::invalid_argument("unknown chain mode '" + s + "' (known: repeated, spread, complex, fixed)");
}

const char* to_string(ChainMode m) {
  switch (m) {
    case ChainMode::repeated: return "repeated";
    case ChainMode::spread: return "spread";
    case ChainMode::complex: return "complex";
    case ChainMode::fixed: return "fixed";
  }
  return "?";
}

PoleParameterization::PoleParameterization(std::vector<int> orders, std::vector<ChainSpec> specs, Poles fixed)
    : orders_(std::move(orders)), specs_(std::move(specs)), fixed_(std::move(fixed)) {
  if (specs_.size() != orders_.size())
    throw std::invalid_argument("chains: expected " + std::to_string(orders_.size()) + " chain specs, got " +
                                std::to_string(specs_.size()));
  fixed_.resize(orders_.size());
  for (std::size_t i = 0; i < orders_.size(); ++i) {
    const ChainSpec& c = specs_[i];
    const std::string ch = "chain" + std::to_string(i);
    const int r = orders_[i];
    if (r < 1) throw std::invalid_argument(ch + ": order must be at least 1");
    first_.push_back(static_cast<int>(params_.size()));
    if (c.mode == ChainMode::fixed) {
      if (static_cast<int>(fixed_[i].size()) != r)
        throw std::invalid_argument(ch + ": mode 'fixed' needs " + std::to_string(r) + " poles");
      for (const auto& p : fixed_[i])
        if (!(p.real() < 0)) throw std::invalid_argument(ch + ": fixed pole with non-negative real part");
      continue;
    }
    if (!(c.lambda_min > 0) || !(c.lambda_max >= c.lambda_min) || !std::isfinite(c.lambda_max))
      throw std::invalid_argument(ch + ": need 0 < lambda_min <= lambda_max < inf");
    const bool cx = c.mode == ChainMode::complex;
    params_.push_back({ch + (cx ? ".omega" : ".lambda"), true, c.lambda_min, c.lambda_max});
    if (c.mode == ChainMode::spread && r > 1) {
      if (!(c.ratio_max >= 1) || !std::isfinite(c.ratio_max)) throw std::invalid_argument(ch + ": need ratio_max >= 1");
      params_.push_back({ch + ".ratio", true, 1.0, c.ratio_max});
    }
    if (cx && r > 1) {
      if (!(c.zeta_min > 0) || !(c.zeta_max >= c.zeta_min) || !(c.zeta_max <= 1))
        throw std::invalid_argument(ch + ": need 0 < zeta_min <= zeta_max <= 1");
      params_.push_back({ch + ".zeta", false, c.zeta_min, c.zeta_max});
    }
  }
}

std::vector<double> PoleParameterization::values(const std::vector<double>& u) const {
  if (static_cast<int>(u.size()) != dimension())
    throw std::invalid_argument("PoleParameterization: expected " + std::to_string(dimension()) + " parameters, got " +
                                std::to_string(u.size()));
  std::vector<double> v(u.size());
  for (std::size_t j = 0; j < u.size(); ++j) {
    const ParamInfo& p = params_[j];
    const double s = std::clamp(u[j], 0.0, 1.0);
    v[j] = p.log_scale ? std::exp(std::log(p.lo) + s * (std::log(p.hi) - std::log(p.lo))) : p.lo + s * (p.hi - p.lo);
  }
  return v;
}

Poles PoleParameterization::poles(const std::vector<double>& u) const {
  const std::vector<double> v = values(u);
  Poles out(orders_.size());
  for (std::size_t i = 0; i < orders_.size(); ++i) {
    const int r = orders_[i];
    const ChainSpec& c = specs_[i];
    const int j = first_[i];
    ChainPoles& P = out[i];
    switch (c.mode) {
      case ChainMode::fixed: P = fixed_[i]; break;
      case ChainMode::repeated: P.assign(r, {-v[j], 0.0}); break;
      case ChainMode::spread: {
        const double rho = r > 1 ? v[j + 1] : 1.0;
        for (int k = 0; k < r; ++k) P.push_back({-v[j] * std::pow(rho, r > 1 ? static_cast<double>(k) / (r - 1) : 0.0), 0.0});
        break;
      }
      case ChainMode::complex: {
        const double w = v[j], z = r > 1 ? v[j + 1] : 1.0;
        const double im = w * std::sqrt(std::max(0.0, 1.0 - z * z));
        for (int k = 0; k < r / 2; ++k) {
          P.push_back({-z * w, im});
          P.push_back({-z * w, -im});
        }
        if (r % 2 == 1) P.push_back({-w, 0.0});
        break;
      }
    }
  }
  return out;
}

std::vector<double> PoleParameterization::project(const Poles& poles) const {
  if (poles.size() != orders_.size())
    throw std::invalid_argument("project: expected " + std::to_string(orders_.size()) + " chains of poles");
  std::vector<double> u(params_.size(), 0.5);
  auto to_unit = [&](int j, double value) {
    const ParamInfo& p = params_[j];
    double s;
    if (p.hi == p.lo)
      s = 0.0;
    else if (p.log_scale)
      s = (std::log(std::max(value, 1e-300)) - std::log(p.lo)) / (std::log(p.hi) - std::log(p.lo));
    else
      s = (value - p.lo) / (p.hi - p.lo);
    u[j] = std::clamp(std::isfinite(s) ? s : 0.5, 0.0, 1.0);
  };
  for (std::size_t i = 0; i < orders_.size(); ++i) {
    const ChainSpec& c = specs_[i];
    if (c.mode == ChainMode::fixed) continue;
    const ChainPoles& P = poles[i];
    if (P.empty()) throw std::invalid_argument("project: chain" + std::to_string(i) + " has no poles");
    const int j = first_[i];
    const int r = orders_[i];
    double mean = 0, slow = INFINITY, fast = 0, zeta = 1.0, mag = 0;
    for (const auto& p : P) {
      const double a = -p.real();
      mean += a / static_cast<double>(P.size());
      slow = std::min(slow, a);
      fast = std::max(fast, a);
      mag += std::abs(p) / static_cast<double>(P.size());
      if (std::abs(p) > 0) zeta = std::min(zeta, a / std::abs(p));
    }
    switch (c.mode) {
      case ChainMode::repeated: to_unit(j, mean); break;
      case ChainMode::spread:
        to_unit(j, slow);
        if (r > 1) to_unit(j + 1, slow > 0 ? fast / slow : 1.0);
        break;
      case ChainMode::complex:
        to_unit(j, mag);
        if (r > 1) to_unit(j + 1, zeta);
        break;
      case ChainMode::fixed: break;
    }
  }
  return u;
}

}  // namespace gain_opt
