#include "domain/slice.hpp"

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

void write_slice_h5(const SliceResult& r, const std::string& path) {
  core::h5::Writer w(path);
  write_header(w, r.header);
  w.attr("/", "heatmap", "sigma_rel");
  w.attr("/", "x", r.x_canonical);
  w.attr("/", "y", r.y_canonical);
  w.attr("/", "x_label", r.x);
  w.attr("/", "y_label", r.y);
  w.attr("/", "x_unit", r.x_unit);  // "" when the registry does not know it
  w.attr("/", "y_unit", r.y_unit);
  w.attr("/", "resolution", static_cast<long>(r.nx));
  w.attr("/", "near", r.near);
  w.attr("/", "sigma_ref", r.sigma_ref);
  w.attr("/", "row_scale", std::span<const double>(r.row_scale));
  w.attr("/", "normalization",
         "sigma_rel = sigma_min(S D) / sigma_min(S D_ref), S = diag(1/row norms of D_ref), D_ref = D at the reference "
         "generalized state; cond_rel = cond(S D)");
  w.attr("/", "wall_s", r.wall_s);
  w.attr("/", "threads", static_cast<long>(r.threads));
  w.dataset("/axis_x", std::span<const double>(r.axis_x));
  w.dataset("/axis_y", std::span<const double>(r.axis_y));
  auto grid = [&](const std::string& name, const std::vector<double>& v) { w.dataset(name, r.ny, r.nx, std::span<const double>(v)); };
  grid("/sigma_rel", r.sigma);
  grid("/cond_rel", r.cond);
  grid("/sigma_raw", r.sigma_raw);
  grid("/cond_raw", r.cond_raw);
  grid("/status", r.status);
  w.attr("/status", "codes", "0 regular, 1 singular to working precision, 2 outside the chart, 3 QSF error");
  grid("/explained", r.explained);
  std::string labels;
  for (const auto& c : r.header.conditions) labels += (labels.empty() ? "" : ",") + c.name;
  w.attr("/explained", "codes",
         "-1 not near-singular (sigma_rel >= near); -2 near-singular and unexplained; k >= 0: condition k of attribute "
         "'labels' with the smallest rho = |indicator| / |indicator at the reference| (attribute 'scales'), when "
         "rho < 2 sqrt(near), or jointly with /explained_with when the two smallest rho have a product < 4 near");
  w.attr("/explained", "scales", std::span<const double>(r.indicator_scale));
  w.attr("/explained", "labels", labels);
  grid("/explained_with", r.explained_with);
  w.attr("/explained_with", "codes", "-1 or the second condition k when conditions /explained and k explain a point jointly "
                                     "(see /explained)");
  for (std::size_t c = 0; c < r.header.conditions.size(); ++c) {
    const auto& ci = r.header.conditions[c];
    grid("/indicators/" + ci.name, r.indicators[c]);
    w.attr("/indicators/" + ci.name, "threshold", ci.threshold);
    w.attr("/indicators/" + ci.name, "description", ci.description);
    const auto& segs = r.curves[c];
    w.attr("/curves", "segments_" + ci.name, static_cast<long>(segs.size()));
    if (!segs.empty()) {
      std::vector<double> flat;
      for (const auto& s : segs) flat.insert(flat.end(), {s.x0, s.y0, s.x1, s.y1});
      w.dataset("/curves/" + ci.name, segs.size(), 4, std::span<const double>(flat));
    }
  }
  w.attr("/curves", "layout", "rows of (x0, y0, x1, y1): straight pieces of the zero set of each indicator");
  for (const auto& [k, v] : r.fixed) w.attr("/fixed", k, v);
  w.commit();
}

nlohmann::json slice_summary(const SliceResult& r) {
  nlohmann::json j;
  j["format"] = "qsfv-domain-summary/1";
  j["mode"] = "slice";
  j["model"] = r.header.model;
  j["output"] = r.header.output;
  j["x"] = r.x;
  j["structure"] = structure_json(r.header);
  j["y"] = r.y;
  j["x_range"] = {r.axis_x.front(), r.axis_x.back()};
  j["y_range"] = {r.axis_y.front(), r.axis_y.back()};
  j["resolution"] = r.nx;
  const std::size_t npts = r.nx * r.ny;
  j["points"] = npts;
  j["wall_s"] = r.wall_s;
  j["threads"] = r.threads;
  j["points_per_s"] = r.wall_s > 0 ? static_cast<double>(npts) / r.wall_s : 0.0;
  j["points_per_s_per_core"] = r.wall_s > 0 ? static_cast<double>(npts) / r.wall_s / r.threads : 0.0;
  long counts[4] = {0, 0, 0, 0}, near = 0, unexplained = 0, jointly = 0;
  double smin = std::numeric_limits<double>::infinity();
  std::size_t kmin = 0;
  for (std::size_t k = 0; k < npts; ++k) {
    const int st = static_cast<int>(r.status[k]);
    if (st >= 0 && st < 4) ++counts[st];
    if (r.explained[k] != -1) ++near;
    if (r.explained[k] == -2) ++unexplained;
    if (r.explained_with[k] >= 0) ++jointly;
    if (std::isfinite(r.sigma[k]) && r.sigma[k] < smin) smin = r.sigma[k], kmin = k;
  }
  j["regular"] = counts[0];
  j["singular"] = counts[1];
  j["outside_chart"] = counts[2];
  j["qsf_error"] = counts[3];
  j["near_singular"] = near;
  j["near_threshold"] = r.near;
  j["unexplained_near_singular"] = unexplained;
  j["near_singular_explained_jointly"] = jointly;
  if (std::isfinite(smin)) {
    j["sigma_rel_min"] = smin;
    j["sigma_rel_min_at"] = {{r.x, r.axis_x[kmin % r.nx]}, {r.y, r.axis_y[kmin / r.nx]}};
  }
  nlohmann::json curves = nlohmann::json::object();
  nlohmann::json expl = nlohmann::json::object();
  for (std::size_t c = 0; c < r.header.conditions.size(); ++c) {
    curves[r.header.conditions[c].name] = r.curves[c].size();
    long cnt = 0;
    for (std::size_t k = 0; k < npts; ++k) cnt += r.explained[k] == static_cast<double>(c);
    expl[r.header.conditions[c].name] = cnt;
  }
  j["curve_segments"] = curves;
  j["near_singular_explained_by"] = expl;
  nlohmann::json fixed = nlohmann::json::object();
  for (const auto& [k, v] : r.fixed)
    if (k != r.x_canonical && k != r.y_canonical) fixed[k] = v;
  j["fixed"] = fixed;
  return j;
}

std::string axis_label(const std::string& name, const std::string& unit) {
  return unit.empty() || unit == "-" ? name : name + " [" + unit + "]";
}

std::string slice_script(const SliceResult& r, const std::string& heat, const std::string& curves,
                         const std::vector<std::size_t>& drawn) {
  // Colour range: down to the smallest finite value on the grid (at most 12 decades).
  double lmin = 0;
  for (double s : r.sigma)
    if (std::isfinite(s)) lmin = std::min(lmin, std::log10(std::max(s, 1e-300)));
  const double cb_lo = std::max(-12.0, std::floor(lmin));
  static const char* colours[] = {"#00bfff", "#00c853", "#2962ff", "#ffffff", "#00e5ff", "#76ff03", "#d500f9", "#1de9b6"};
  std::ostringstream gp;
  gp << "set terminal pngcairo size 960,800 font 'DejaVu Sans,11'\n"
     << "set output outfile\n"
     << "set title " << core::gnuplot_quote(r.header.model + " (output " + r.header.output + "): log10 sigma_rel of D°; lines: known singular sets") << " noenhanced\n"
     << "set xlabel " << core::gnuplot_quote(axis_label(r.x, r.x_unit)) << " noenhanced\nset ylabel "
     << core::gnuplot_quote(axis_label(r.y, r.y_unit)) << " noenhanced\n"
     << "set xrange [" << r.axis_x.front() << ":" << r.axis_x.back() << "]\n"
     << "set yrange [" << r.axis_y.front() << ":" << r.axis_y.back() << "]\n"
     << "set cbrange [" << cb_lo << ":1]\nset cblabel 'log10 sigma_rel (1 = reference)' noenhanced\n"
     << "set palette defined (-12 '#000004', -9 '#3b0f70', -6 '#8c2981', -4 '#de4968', -2 '#fe9f6d', 0 '#fcfdbf', 1 '#ffffff')\n"
     << "set key outside top center horizontal noenhanced box opaque fillcolor rgb '#b8b8b8'\n"  // grey: a white curve shows
     << "set size square\n"
     << "plot " << core::gnuplot_quote(heat) << " nonuniform matrix with image notitle";
  for (std::size_t k = 0; k < drawn.size(); ++k) {
    const auto& ci = r.header.conditions[drawn[k]];
    gp << ", " << core::gnuplot_quote(curves) << " index " << k << " with lines lw 2 dt " << (ci.kind == "chart" ? 2 : 1)
       << " lc rgb '" << colours[drawn[k] % 8] << "' title " << core::gnuplot_quote(ci.name + " = 0");
  }
  gp << "\n";
  return gp.str();
}

std::string plot_slice(const SliceResult& r, const std::string& png) {
  // Data files are hidden temporaries beside the PNG; gnuplot runs in that folder and sees
  // them by their (quoted) plain names.
  const core::TempPath heat_file(png + ".heat.dat"), curves_file(png + ".curves.dat");
  const std::string heat = heat_file.path().filename().string(), curves = curves_file.path().filename().string();
  {
    std::ostringstream f;
    f.precision(9);
    f << r.nx;
    for (double x : r.axis_x) f << ' ' << x;
    f << '\n';
    for (std::size_t iy = 0; iy < r.ny; ++iy) {
      f << r.axis_y[iy];
      for (std::size_t ix = 0; ix < r.nx; ++ix) {
        const double s = r.sigma[iy * r.nx + ix];
        if (std::isfinite(s))
          f << ' ' << std::clamp(std::log10(std::max(s, 1e-300)), -12.0, 1.0);
        else
          f << " NaN";
      }
      f << '\n';
    }
    core::write_file_atomic(heat_file.path(), f.str());
  }
  std::vector<std::size_t> drawn;
  {
    std::ostringstream f;
    f.precision(9);
    for (std::size_t c = 0; c < r.curves.size(); ++c) {
      if (r.curves[c].empty()) continue;
      for (const auto& s : r.curves[c]) f << s.x0 << ' ' << s.y0 << '\n' << s.x1 << ' ' << s.y1 << "\n\n";
      f << "\n";  // two blank lines end a gnuplot data block (index)
      drawn.push_back(c);
    }
    core::write_file_atomic(curves_file.path(), f.str());
  }
  return core::render_gnuplot(png, slice_script(r, heat, curves, drawn));
}

nlohmann::json write_slice(const SliceResult& r, const std::string& dir, const std::string& stem, bool plot) {
  std::filesystem::create_directories(dir);
  const std::string base = dir + "/" + stem;
  write_slice_h5(r, base + ".h5");
  nlohmann::json j = slice_summary(r);
  j["h5"] = base + ".h5";
  if (plot) {
    const std::string why = plot_slice(r, base + ".png");
    if (why.empty())
      j["png"] = base + ".png";
    else
      j["plot_error"] = why;
  }
  write_json(base + ".json", j);
  return j;
}

}  // namespace domain
