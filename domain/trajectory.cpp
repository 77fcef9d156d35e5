#include "domain/trajectory.hpp"

#include "domain/space.hpp"
#include "domain/traits.hpp"
#include "core/files.hpp"
#include "core/process.hpp"
#include "core/h5io.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

namespace domain {

TrajectoryResult analyse_trajectory(const std::string& path) {
  if (!std::filesystem::exists(path)) throw InputError(path + ": no such file");
  TrajectoryResult r;
  r.source = path;
  try {
    core::h5::Reader f(path);
    const std::string format = f.has_attr("/", "format") ? f.attr_string("/", "format") : "";
    if (format != "qsfv-run/1" && format != "qsfv-run/2")  // /2 adds names, units, x0, bodies: same margins
      throw InputError(path + ": attribute /format: not a qsfv-run/1 or /2 file (written by verify)");
    r.header.model = f.attr_string("/", "model");
    r.header.output = f.has_attr("/", "output") ? f.attr_string("/", "output") : "";
    r.scenario = f.has_attr("/", "scenario") ? f.attr_string("/", "scenario") : "";
    r.header.mode = "trajectory";
    if (f.is_group("/params"))
      for (const auto& k : f.attr_names("/params")) r.header.params.push_back({k, f.attr_double("/params", k)});
    for (const char* ds : {"/t", "/x"})
      if (!f.is_dataset(ds)) throw InputError(path + ": dataset " + ds + " missing");
    if (!f.is_group("/margins")) throw InputError(path + ": group /margins missing");
    r.t = f.dataset("/t").data;
    const auto X = f.dataset("/x");
    if (X.rank() != 2 || X.rows() != r.t.size()) throw InputError(path + ": /x must be (N x n) with N = size of /t");
    r.n = X.cols();
    r.x = X.data;
    if (r.t.empty()) throw InputError(path + ": /t is empty");
    for (const auto& name : f.children("/margins")) {
      MarginTrace m;
      m.name = name;
      if (!f.has_attr("/margins", "threshold_" + name))
        throw InputError(path + ": /margins: attribute threshold_" + name + " missing");
      m.threshold = f.attr_double("/margins", "threshold_" + name);
      m.description = f.has_attr("/margins", "description_" + name) ? f.attr_string("/margins", "description_" + name) : "";
      m.value = f.dataset("/margins/" + name).data;
      if (m.value.size() != r.t.size()) throw InputError(path + ": /margins/" + name + " has a different length than /t");
      if (!(m.threshold > 0)) throw InputError(path + ": threshold_" + name + " must be positive");
      r.margins.push_back(std::move(m));
    }
  } catch (const core::h5::Error& e) {
    throw InputError(e.what());
  }
  if (r.margins.empty()) throw InputError(path + ": /margins has no indicators");
  double best = std::numeric_limits<double>::infinity();
  r.pass = true;
  for (std::size_t i = 0; i < r.margins.size(); ++i) {
    auto& m = r.margins[i];
    m.ratio.resize(m.value.size());
    m.min_ratio = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < m.value.size(); ++k) {
      m.ratio[k] = m.value[k] / m.threshold;
      if (m.ratio[k] < m.min_ratio || (std::isnan(m.ratio[k]) && !std::isnan(m.min_ratio))) {
        m.min_ratio = m.ratio[k];
        m.k_min = k;
      }
    }
    m.t_min = r.t[m.k_min];
    m.value_at_min = m.value[m.k_min];
    if (!(m.min_ratio >= 1.0)) r.pass = false;
    if (m.min_ratio < best || r.closest < 0) best = m.min_ratio, r.closest = static_cast<int>(i);
    r.header.conditions.push_back({m.name, m.description, "verify margin", "margin", m.threshold, 0.0, true});
  }
  return r;
}

nlohmann::json trajectory_summary(const TrajectoryResult& r) {
  nlohmann::json j;
  j["format"] = "qsfv-domain-summary/1";
  j["mode"] = "trajectory";
  j["source"] = r.source;
  j["model"] = r.header.model;
  j["output"] = r.header.output;
  j["scenario"] = r.scenario;
  j["pass"] = r.pass;
  j["samples"] = r.t.size();
  j["t_end"] = r.t.back();
  nlohmann::json ms = nlohmann::json::object();
  for (const auto& m : r.margins)
    ms[m.name] = {{"threshold", m.threshold},
                  {"min_value", m.value_at_min},
                  {"min_ratio", std::isfinite(m.min_ratio) ? nlohmann::json(m.min_ratio) : nlohmann::json(nullptr)},
                  {"t_min", m.t_min}};
  j["margins"] = ms;
  if (r.closest >= 0) {
    const auto& m = r.margins[static_cast<std::size_t>(r.closest)];
    std::vector<double> x(r.x.begin() + static_cast<long>(m.k_min * r.n), r.x.begin() + static_cast<long>((m.k_min + 1) * r.n));
    j["closest"] = {{"indicator", m.name}, {"t", m.t_min}, {"value", m.value_at_min}, {"ratio", m.min_ratio}, {"x", x}};
  }
  return j;
}

std::string trajectory_table(const TrajectoryResult& r) {
  std::ostringstream os;
  char line[400];
  os << "\n" << r.header.model << "/" << r.scenario << " (" << r.source << ")  domain trajectory  "
     << (r.pass ? "PASS" : "FAIL: below a threshold") << "\n";
  std::snprintf(line, sizeof line, "  %-12s %12s %12s %12s %10s\n", "indicator", "threshold", "min value", "min/thr", "at t");
  os << line;
  for (const auto& m : r.margins) {
    std::snprintf(line, sizeof line, "  %-12s %12.4g %12.4g %12.4g %10.4g\n", m.name.c_str(), m.threshold, m.value_at_min,
                  m.min_ratio, m.t_min);
    os << line;
  }
  if (r.closest >= 0) {
    const auto& m = r.margins[static_cast<std::size_t>(r.closest)];
    os << "  closest approach: " << m.name << " at t = " << m.t_min << ", x =";
    for (std::size_t i = 0; i < r.n; ++i) os << " " << r.x[m.k_min * r.n + i];
    os << "\n";
  }
  return os.str();
}

nlohmann::json write_trajectory(const TrajectoryResult& r, const std::string& dir, const std::string& stem, bool plot) {
  std::filesystem::create_directories(dir);
  const std::string base = dir + "/" + stem;
  {
    core::h5::Writer w(base + ".h5");
    write_header(w, r.header);
    w.attr("/", "source", r.source);
    w.attr("/", "scenario", r.scenario);
    w.attr("/", "pass", r.pass ? 1 : 0);
    w.dataset("/t", std::span<const double>(r.t));
    for (const auto& m : r.margins) {
      w.dataset("/margins_rel/" + m.name, std::span<const double>(m.ratio));
      w.attr("/margins_rel", "threshold_" + m.name, m.threshold);
      w.attr("/margins_rel", "min_" + m.name, m.min_ratio);
      w.attr("/margins_rel", "t_min_" + m.name, m.t_min);
    }
    if (r.closest >= 0) {
      const auto& m = r.margins[static_cast<std::size_t>(r.closest)];
      w.attr("/closest", "indicator", m.name);
      w.attr("/closest", "t", m.t_min);
      w.attr("/closest", "ratio", m.min_ratio);
      std::vector<double> x(r.x.begin() + static_cast<long>(m.k_min * r.n), r.x.begin() + static_cast<long>((m.k_min + 1) * r.n));
      w.dataset("/closest/x", std::span<const double>(x));
    }
    w.commit();
  }
  nlohmann::json j = trajectory_summary(r);
  j["h5"] = base + ".h5";
  if (plot) {
    const std::string png = base + ".png";
    const core::TempPath dat_file(png + ".dat");
    const std::string dat = dat_file.path().filename().string();
    {
      std::ostringstream f;
      f.precision(9);
      for (std::size_t k = 0; k < r.t.size(); ++k) {
        f << r.t[k];
        for (const auto& m : r.margins) f << ' ' << (std::isfinite(m.ratio[k]) ? std::max(m.ratio[k], 1e-3) : 1e-3);
        f << '\n';
      }
      core::write_file_atomic(dat_file.path(), f.str());
    }
    std::ostringstream gp;
    gp << "set terminal pngcairo size 960,600 font 'DejaVu Sans,11'\nset output outfile\n"
       << "set title " << core::gnuplot_quote(r.header.model + "/" + r.scenario + ": domain margins (value / threshold; 1 = threshold)") << " noenhanced\n"
       << "set xlabel 't [s]'\nset ylabel 'margin / threshold (clipped at 1e-3)'\nset logscale y\nset grid\n"
       << "set key outside right noenhanced\n"
       << "plot 1 with lines lw 2 lc rgb 'black' dt 2 title 'threshold'";
    // Own dash and marker per indicator: several cosines sit at the same ratio (~10) and coincide.
    const std::size_t every = std::max<std::size_t>(1, r.t.size() / 12);
    for (std::size_t i = 0; i < r.margins.size(); ++i)
      gp << ", " << core::gnuplot_quote(dat) << " using 1:" << i + 2 << " with linespoints lw 1.5 dt " << i % 5 + 1
         << " pt " << i % 7 + 1 << " pi " << every << " title " << core::gnuplot_quote(r.margins[i].name);
    gp << "\n";
    const std::string why = core::render_gnuplot(png, gp.str());
    if (why.empty())
      j["png"] = png;
    else
      j["plot_error"] = why;
  }
  write_json(base + ".json", j);
  return j;
}

}  // namespace domain
