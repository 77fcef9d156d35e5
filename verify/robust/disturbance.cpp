#include "verify/robust/disturbance.hpp"
#include "core/text.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace verify {

using core::InputError;

namespace {

/// Range of one field: [lo, hi] and its unit (README "Robustness runs").
struct FieldRange {
  const char* name;
  double lo, hi;
  const char* unit;
};
constexpr FieldRange kFields[] = {
    {"wind_speed", 0, 50, "m/s"},   {"wind_direction", -360, 360, "deg"}, {"gust_w20", 0, 50, "m/s"},
    {"gust_altitude", 1, 300, "m"}, {"drag_drone", 0, 10, "kg/m"},        {"drag_load", 0, 10, "kg/m"},
    {"noise_std", 0, 10, "state units"},  {"seed", 0, 9007199254740992.0, ""},
    {"gusts", 0, 1, "(0 or 1)"},
};

}  // namespace

bool DisturbanceSpec::noise() const {
  for (double s : noise_std)
    if (s > 0) return true;
  return false;
}

const std::vector<std::string>& disturbance_fields() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v;
    for (const auto& f : kFields) v.emplace_back(f.name);
    return v;
  }();
  return names;
}

void set_disturbance_field(DisturbanceSpec& d, const std::string& name, double value, const std::string& where) {
  const FieldRange* f = nullptr;
  for (const auto& k : kFields)
    if (name == k.name) f = &k;
  if (name == "rotor_drag")
    throw InputError(where + ": rotor_drag is a model parameter now (plant.rotor_drag): the plant's with "
                     "--plant-param rotor_drag=D or the campaign variable plant.rotor_drag (drag the controller does "
                     "not know), plant and controller's with --param rotor_drag=D or the scenario's \"params\" "
                     "(a drag-aware QSF)");
  if (!f) {
    std::string known;
    for (const auto& k : kFields) known += (known.empty() ? "" : ", ") + std::string(k.name);
    throw InputError(where + ": unknown disturbance field '" + name.substr(0, 40) + "' (known: " + known + ")");
  }
  if (!std::isfinite(value) || value < f->lo || value > f->hi)
    throw InputError(where + ": " + name + " must be in [" + core::fmt_g(f->lo) + ", " + core::fmt_g(f->hi) + "] " + f->unit +
                     ", got " + core::fmt_g(value));
  if (name != "seed") d.enabled = true;  // a seed alone configures nothing
  if (name == "wind_speed") d.wind_speed = value;
  if (name == "wind_direction") d.wind_direction = value;
  if (name == "gust_w20") d.gust_w20 = value;
  if (name == "gusts") {
    if (value != 0 && value != 1) throw InputError(where + ": gusts must be 0 or 1, got " + core::fmt_g(value));
    d.gusts = value;
  }
  if (name == "gust_altitude") d.gust_altitude = value;
  if (name == "drag_drone") d.drag_drone = value;
  if (name == "drag_load") d.drag_load = value;
  if (name == "noise_std") d.noise_std.assign(1, value);
  if (name == "seed") {
    if (value != std::floor(value)) throw InputError(where + ": seed must be an integer, got " + core::fmt_g(value));
    d.seed = static_cast<std::uint64_t>(value);
  }
}

void check_noise_size(const DisturbanceSpec& d, int n, const std::string& where) {
  const std::size_t k = d.noise_std.size();
  if (k > 1 && k != static_cast<std::size_t>(n))
    throw InputError(where + ": noise_std: expected one value or " + std::to_string(n) + " (one per state), got " +
                     std::to_string(k));
  for (double s : d.noise_std)
    if (!(std::isfinite(s) && s >= 0 && s <= 10))
      throw InputError(where + ": noise_std: each value must be in [0, 10], got " + core::fmt_g(s));
}

double dryden_w20_from_wind(double wind_speed, double altitude_m) {
  const double z0 = 0.15, h_ft = std::clamp(altitude_m / 0.3048, 10.0, 1000.0);
  return wind_speed * std::log(20.0 / z0) / std::log(h_ft / z0);
}

double effective_w20(const DisturbanceSpec& d) {
  if (d.gust_w20 > 0) return d.gust_w20;
  return d.gusts == 1 ? dryden_w20_from_wind(d.wind_speed, d.gust_altitude) : 0.0;
}

WindField::WindField(const DisturbanceSpec& d, double duration, double airspeed) {
  const double chi = d.wind_direction * M_PI / 180.0;
  along_ = Eigen::Vector3d(std::cos(chi), std::sin(chi), 0.0);
  right_ = Eigen::Vector3d(-std::sin(chi), std::cos(chi), 0.0);
  mean_ = d.wind_speed * along_;
  const double w20 = effective_w20(d);
  if (w20 > 0) {
    // Frozen turbulence flown through at the airspeed (Taylor): the drone's speed relative to the
    // mean wind, the mean wind speed for a hover; floored at 1 m/s (README "Robustness runs").
    const double V = std::max(1.0, airspeed > 0 ? airspeed : d.wind_speed);
    const DrydenParams p = dryden_low_altitude(d.gust_altitude, w20, V);
    // 100 Hz resolves the Dryden bandwidth V/L (< 1 rad/s at these heights); at most 10⁶ samples.
    gusts_ = GustSeries(p, std::max(0.01, duration / 1e6), duration, core::stream_seed(d.seed, 0, 1));
  }
}

Eigen::Vector3d WindField::at(double t) const {
  const Eigen::Vector3d g = gusts_.at(t);  // (u along, v right, w down)
  return mean_ + g(0) * along_ + g(1) * right_ + Eigen::Vector3d(0, 0, g(2));
}

MeasurementNoise::MeasurementNoise(const DisturbanceSpec& d, int n)
    : std_(static_cast<std::size_t>(n), d.noise_std.size() == 1 ? d.noise_std[0] : 0.0),
      rng_(core::stream_seed(d.seed, 0, 2)) {
  if (d.noise_std.size() == static_cast<std::size_t>(n)) std_ = d.noise_std;
}

void MeasurementNoise::corrupt(double* x, int n) {
  for (int i = 0; i < n; ++i) {
    const double nu = rng_.normal();  // drawn for every state: the stream does not depend on which are noisy
    x[i] += std_[static_cast<std::size_t>(i)] * nu;
  }
}

}  // namespace verify
