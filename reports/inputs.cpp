#include "reports/inputs.hpp"

#include <nlohmann/json.hpp>

#include "core/json.hpp"
#include "core/text.hpp"
#include "reports/util.hpp"

#include "registry/registry.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>

namespace reports {

namespace fs = std::filesystem;
using core::h5::Reader;

namespace {

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

Reader open(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path + ": no such file");
  if (!fs::is_regular_file(path, ec)) throw InputError(path + ": not a regular file");
  try {
    return Reader(path);
  } catch (const core::h5::Error& e) {
    throw InputError(path + ": cannot be read as HDF5 (" + e.what() + ")");
  }
}

/// Optional string attribute ("" when absent or not a string).
std::string opt_string(const Reader& r, std::string_view obj, std::string_view name) {
  if (!r.exists(obj) || !r.has_attr(obj, name)) return {};
  try {
    return r.attr_string(obj, name);
  } catch (const core::h5::Error&) {
    return {};
  }
}

/// An attribute as display text: the string, or the number(s).
std::string attr_text(const Reader& r, std::string_view obj, std::string_view name) {
  try {
    return r.attr_string(obj, name);
  } catch (const core::h5::Error&) {
  }
  try {
    const std::vector<double> v = r.attr_doubles(obj, name);
    std::string s;
    for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + fmt_g(v[i], 8);
    return v.size() == 1 ? s : "[" + s + "]";
  } catch (const core::h5::Error&) {
  }
  return "(unreadable)";
}

std::vector<AttrText> root_attrs(const Reader& r) {
  std::vector<AttrText> out;
  for (const auto& n : r.attr_names("/")) out.push_back({n, attr_text(r, "/", n)});
  return out;
}

/// "label [units]" from a dataset's `label` and `units` string attributes, or `fallback`.
std::string axis_label(const Reader& r, const std::string& ds, const std::string& fallback) {
  std::string label = opt_string(r, ds, "label");
  if (label.empty()) label = fallback;
  const std::string units = opt_string(r, ds, "units");
  if (!units.empty()) label += " [" + units + "]";
  return label;
}

/// Refuses a dataset with a NaN or an infinity: a report never shows "nan" as a result.
void require_finite(const Reader& r, const std::string& path, const double* v, std::size_t n, std::size_t cols) {
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(v[i]))
      throw InputError(r.path() + ": dataset '" + path + "' has a value that is not finite (row " + std::to_string(i / cols) +
                       ", column " + std::to_string(i % cols) + "); the file is damaged or was not written by verify");
}

/// A dataset as a finite matrix with exactly `rows` rows (and `cols` columns when cols ≥ 0).
RowMatrix matrix_rows(const Reader& r, const std::string& path, std::size_t rows, long cols = -1) {
  if (!r.is_dataset(path)) throw InputError(r.path() + ": dataset " + path + " is missing (required by " + kRunFormat + ")");
  const core::h5::Array a = r.dataset(path);
  if (a.rank() != 2)
    throw InputError(r.path() + ": dataset '" + path + "' must be 2-D (samples x columns), has rank " + std::to_string(a.rank()));
  RowMatrix m = r.matrix(path);
  if (static_cast<std::size_t>(m.rows()) != rows || (cols >= 0 && m.cols() != cols))
    throw InputError(r.path() + ": dataset '" + path + "' is " + std::to_string(m.rows()) + " x " + std::to_string(m.cols()) +
                     ", expected " + std::to_string(rows) + " x " + (cols >= 0 ? std::to_string(cols) : std::string("any")) +
                     " (rows: the samples of /t)");
  require_finite(r, path, m.data(), static_cast<std::size_t>(m.size()), static_cast<std::size_t>(std::max<Eigen::Index>(1, m.cols())));
  return m;
}

std::vector<double> vector_of(const Reader& r, const std::string& path) {
  const core::h5::Array a = r.dataset(path);
  if (a.rank() != 1) throw InputError(r.path() + ": dataset " + path + " must be 1-D, has rank " + std::to_string(a.rank()));
  require_finite(r, path, a.data.data(), a.data.size(), 1);
  return a.data;
}

/// A non-negative integer root attribute (dimensions n, m written by verify), or -1 if absent.
long dim_attr(const Reader& r, const char* name) {
  if (!r.has_attr("/", name)) return -1;
  const double v = r.attr_double("/", name);
  if (!(v >= 0 && v <= 1e6) || v != std::floor(v))
    throw InputError(r.path() + ": root attribute '" + name + "' must be a dimension, got " + fmt_g(v));
  return static_cast<long>(v);
}


/// "a,b,c" → {"a", "b", "c"} (spaces around the commas trimmed).
std::vector<std::string> split_commas(const std::string& s) {
  std::vector<std::string> out;
  std::size_t a = 0;
  while (true) {
    const std::size_t b = s.find(',', a);
    std::string item = s.substr(a, b == std::string::npos ? std::string::npos : b - a);
    const auto first = item.find_first_not_of(' '), last = item.find_last_not_of(' ');
    out.push_back(first == std::string::npos ? std::string() : item.substr(first, last - first + 1));
    if (b == std::string::npos) return out;
    a = b + 1;
  }
}

/// The `names` / `units` attributes of a dataset (qsfv-run/2), one per column; nullopt when it
/// has neither. A count that does not match the columns is a damaged file.
std::optional<Columns> file_columns(const Reader& r, const std::string& ds, std::size_t cols) {
  Columns c;
  for (const char* attr : {"names", "units"}) {
    if (!r.has_attr(ds, attr)) continue;
    std::vector<std::string> v = split_commas(opt_string(r, ds, attr));
    if (v.size() != cols)
      throw InputError(r.path() + ": attribute '" + attr + "' of " + ds + " has " + std::to_string(v.size()) +
                       " comma-separated entries for " + std::to_string(cols) + " columns");
    (std::string_view(attr) == "names" ? c.names : c.units) = std::move(v);
  }
  if (c.names.empty() && c.units.empty()) return std::nullopt;
  c.names.resize(cols);
  c.units.resize(cols);
  c.from_file = true;
  return c;
}

/// /controller/K (m × nz) and /controller/Acl (nz × nz), when present: the designed loop the
/// decay figure draws.
void read_controller_matrices(const Reader& r, RunFile& f, long nz) {
  if (r.is_dataset("/controller/Acl")) {
    f.Acl = r.matrix("/controller/Acl");
    if (f.Acl.rows() != f.Acl.cols() || (nz > 0 && f.Acl.rows() != nz))
      throw InputError(f.path + ": dataset '/controller/Acl' is " + std::to_string(f.Acl.rows()) + " x " +
                       std::to_string(f.Acl.cols()) + ", expected nz x nz with nz = sum(orders) = " + std::to_string(nz));
    require_finite(r, "/controller/Acl", f.Acl.data(), static_cast<std::size_t>(f.Acl.size()),
                   static_cast<std::size_t>(std::max<Eigen::Index>(1, f.Acl.cols())));
  }
  if (r.is_dataset("/controller/K")) f.K = r.matrix("/controller/K");
}

/// The qsfv-run/2 additions: /x0, /yd_derivatives and /bodies with its body names.
void read_run2_datasets(const Reader& r, RunFile& f, std::size_t N) {
  if (r.is_dataset("/x0")) {
    f.x0 = vector_of(r, "/x0");
    if (f.x0.size() != static_cast<std::size_t>(f.x.cols()))
      throw InputError(f.path + ": dataset /x0 has " + std::to_string(f.x0.size()) + " values, /x has " +
                       std::to_string(f.x.cols()) + " columns");
  }
  if (r.is_dataset("/yd_derivatives")) f.yd_derivatives = matrix_rows(r, "/yd_derivatives", N);
  if (r.is_dataset("/u_qsf")) f.u_qsf = matrix_rows(r, "/u_qsf", N, f.u.cols());
  if (!r.is_dataset("/bodies")) return;
  f.bodies = matrix_rows(r, "/bodies", N);
  if (f.bodies.cols() == 0 || f.bodies.cols() % 3 != 0)
    throw InputError(f.path + ": dataset /bodies has " + std::to_string(f.bodies.cols()) +
                     " columns, expected 3 per body");
  const std::size_t B = static_cast<std::size_t>(f.bodies.cols() / 3);
  f.body_names = r.has_attr("/bodies", "bodies") ? split_commas(opt_string(r, "/bodies", "bodies")) : std::vector<std::string>{};
  if (f.body_names.size() != B) {
    if (r.has_attr("/bodies", "bodies"))
      throw InputError(f.path + ": attribute 'bodies' of /bodies names " + std::to_string(f.body_names.size()) +
                       " bodies for " + std::to_string(B) + " (3 columns each)");
    f.body_names.clear();
    for (std::size_t b = 0; b < B; ++b) f.body_names.push_back("body " + std::to_string(b + 1));
  }
  f.bodies_from_file = true;
}

/// "m" from "position error [m]" ("" when there is no bracket).
std::string bracket_unit(const std::string& label) {
  const auto a = label.rfind('[');
  const auto b = label.find(']', a == std::string::npos ? 0 : a);
  if (a == std::string::npos || b == std::string::npos) return {};
  return label.substr(a + 1, b - a - 1);
}

Columns coordinate_columns(const std::vector<registry::Coordinate>& cs) {
  return {registry::names_of(cs), registry::units_of(cs), false};
}

/// The model of a run with the file's parameters and output (what the registry computes with).
template <typename M>
M model_of(const RunFile& f) {
  M model;
  for (const auto& [k, v] : f.params) {
    try {
      model = model.with_param(k, v);
    } catch (const std::exception&) {  // a parameter this build does not know: keep the default
    }
  }
  try {
    if (!f.output.empty()) model = registry::ModelTrait<M>::with_output(model, f.output);
  } catch (const std::exception&) {
  }
  return model;
}

/// /bodies of a qsfv-run/1 file: the trait's body_positions() at every sample of /x.
template <typename M>
void registry_bodies(RunFile& f) {
  using T = registry::ModelTrait<M>;
  if constexpr (requires { T::body_names(); }) {
    if (f.bodies_from_file || f.x.cols() != M::n) return;
    const M model = model_of<M>(f);
    f.body_names = T::body_names();
    const auto B = static_cast<Eigen::Index>(f.body_names.size());
    f.bodies.resize(f.x.rows(), 3 * B);
    std::vector<double> out(static_cast<std::size_t>(3 * B));
    for (Eigen::Index k = 0; k < f.x.rows(); ++k) {
      const typename T::X x = f.x.row(k).transpose();
      T::body_positions(model, x, out.data());
      for (Eigen::Index j = 0; j < 3 * B; ++j) f.bodies(k, j) = out[static_cast<std::size_t>(j)];
    }
    Columns c;
    for (const auto& b : f.body_names)
      for (int i = 1; i <= 3; ++i) c.names.push_back(b + "_" + std::to_string(i)), c.units.push_back("m");
    f.columns["/bodies"] = c;
  }
}

/// Names and units the file does not carry (qsfv-run/1), from the registry: states() for /x,
/// inputs() for /u, the tracking layout's axis units for /y and /yd; the bodies from /x.
void registry_columns(RunFile& f) {
  if (!registry::is_model(f.model)) return;
  registry::visit_model(f.model, [&]<typename M>(std::type_identity<M>) {
    using T = registry::ModelTrait<M>;
    if (f.x.cols() == M::n && !f.columns["/x"].from_file) f.columns["/x"] = coordinate_columns(T::states());
    if (f.u.cols() == M::m && !f.columns["/u"].from_file) f.columns["/u"] = coordinate_columns(T::inputs());
    if (f.y.cols() == M::m) {
      Columns y, yd;
      for (Eigen::Index i = 0; i < f.y.cols(); ++i) {
        std::string n = "y";  // appended, not "y" + …: GCC 12 sees a false -Wrestrict in the inlined operator+
        n += std::to_string(i + 1);
        y.names.push_back(n);
        yd.names.push_back(n + "_d");
      }
      y.units.resize(y.names.size());
      for (const auto& p : T::tracking_plot(f.output).panels)
        for (const auto& c : p.channels)
          if (c.index >= 0 && static_cast<std::size_t>(c.index) < y.units.size())
            y.units[static_cast<std::size_t>(c.index)] = bracket_unit(p.ylabel);
      yd.units = y.units;
      if (!f.columns["/y"].from_file) f.columns["/y"] = y;
      if (!f.columns["/yd"].from_file) f.columns["/yd"] = yd;
    }
    registry_bodies<M>(f);
  });
}

/// /controller's attributes (orders, poles, integral poles, designed rate) and /solver's settings.
void read_controller_and_solver(const Reader& r, RunFile& f) {
  if (r.is_group("/controller")) {
    if (r.has_attr("/controller", "orders")) f.orders = r.attr_ints("/controller", "orders");
    if (r.has_attr("/controller", "poles")) f.poles_re = r.attr_doubles("/controller", "poles");
    if (r.has_attr("/controller", "integral_poles")) f.integral_poles = r.attr_doubles("/controller", "integral_poles");
    if (r.has_attr("/controller", "poles_imag")) f.poles_im = r.attr_doubles("/controller", "poles_imag");
    if (r.has_attr("/controller", "designed_rate"))
      f.has_designed_rate = true, f.designed_rate = r.attr_double("/controller", "designed_rate");
    if (f.output.empty()) f.output = opt_string(r, "/controller", "output");
  }
  if (r.is_group("/solver")) {
    f.solver_method = opt_string(r, "/solver", "method");
    if (r.has_attr("/solver", "rtol")) f.rtol = r.attr_double("/solver", "rtol");
    if (r.has_attr("/solver", "atol")) f.atol = r.attr_double("/solver", "atol");
    if (r.has_attr("/solver", "steps")) f.steps = static_cast<long long>(r.attr_double("/solver", "steps"));
    if (r.has_attr("/solver", "rhs_evals")) f.rhs_evals = static_cast<long long>(r.attr_double("/solver", "rhs_evals"));
    if (r.has_attr("/solver", "wall_s")) f.wall_s = r.attr_double("/solver", "wall_s");
  }
}

/// /margins: one dataset per indicator, N samples each, with its description, unit and threshold.
void read_margins(const Reader& r, RunFile& f, std::size_t N) {
  if (r.is_group("/margins")) {
    for (const auto& n : r.children("/margins")) {
      const std::string p = "/margins/" + n;
      if (!r.is_dataset(p)) continue;
      MarginSeries m;
      m.name = n;
      m.values = vector_of(r, p);
      if (m.values.size() != N)
        throw InputError(f.path + ": dataset " + p + " has " + std::to_string(m.values.size()) +
                         " samples, but /t has " + std::to_string(N));
      m.description = opt_string(r, "/margins", "description_" + n);
      if (auto c = file_columns(r, p, 1)) m.unit = c->units[0];
      if (r.has_attr("/margins", "threshold_" + n))
        m.has_threshold = true, m.threshold = r.attr_double("/margins", "threshold_" + n);
      f.margins.push_back(std::move(m));
    }
  }
}

RunFile load_run(const Reader& r, const std::string& format) {
  RunFile f;
  f.path = r.path();
  f.format = format;
  f.frame = opt_string(r, "/", "frame");
  f.model = opt_string(r, "/", "model");
  f.scenario = opt_string(r, "/", "scenario");
  if (f.model.empty()) throw InputError(f.path + ": root attribute 'model' is missing (required by qsfv-run/1)");
  if (f.scenario.empty()) f.scenario = fs::path(f.path).stem().string();
  f.output = opt_string(r, "/", "output");
  f.qsfv_version = opt_string(r, "/", "qsfv_version");
  f.created = opt_string(r, "/", "created");
  f.stop_reason = opt_string(r, "/", "stop_reason");
  if (r.has_attr("/", "pass")) f.has_pass = true, f.pass = r.attr_double("/", "pass") != 0;
  if (r.has_attr("/", "completed")) f.has_completed = true, f.completed = r.attr_double("/", "completed") != 0;
  if (r.is_group("/params"))
    for (const auto& n : r.attr_names("/params")) f.params.emplace_back(n, r.attr_double("/params", n));
  read_controller_and_solver(r, f);
  if (!r.is_dataset("/t")) throw InputError(f.path + ": dataset /t is missing (required by qsfv-run/1)");
  f.t = vector_of(r, "/t");
  const std::size_t N = f.t.size();
  if (N == 0) throw InputError(f.path + ": dataset /t is empty");
  // Shapes against the schema: x is N x n, u, y, yd are N x m, z and z_lin N x sum(orders).
  const long n = dim_attr(r, "n"), m = dim_attr(r, "m");
  long nz = 0;
  for (int o : f.orders) nz += o;
  if (!f.integral_poles.empty()) nz += static_cast<long>(f.orders.size());  // ξ_i heads each chain of /z
  f.x = matrix_rows(r, "/x", N, n);
  f.u = matrix_rows(r, "/u", N, m >= 0 ? m : (f.orders.empty() ? -1 : static_cast<long>(f.orders.size())));
  f.y = matrix_rows(r, "/y", N, f.u.cols());
  f.yd = matrix_rows(r, "/yd", N, f.y.cols());
  if (r.is_dataset("/z")) f.z = matrix_rows(r, "/z", N, f.orders.empty() ? -1 : nz);
  if (r.is_dataset("/z_lin")) f.z_lin = matrix_rows(r, "/z_lin", N, f.z.cols());
  if (r.is_dataset("/rotor")) {
    const int rotors = registry::is_model(f.model) ? registry::rotor_count_of(f.model) : 0;
    f.rotor = matrix_rows(r, "/rotor", N, rotors > 0 ? rotors : -1);
  }
  read_controller_matrices(r, f, nz);
  read_run2_datasets(r, f, N);
  for (const char* ds : {"/t", "/x", "/u", "/y", "/yd", "/z", "/z_lin", "/rotor", "/bodies", "/yd_derivatives"})
    if (r.is_dataset(ds)) {
      const std::vector<std::size_t> shape = r.shape(ds);
      const std::size_t cols = shape.size() >= 2 ? shape[1] : 1;
      if (auto c = file_columns(r, ds, cols)) f.columns[ds] = std::move(*c);
    }
  read_margins(r, f, N);
  f.checks = read_checks(r);
  registry_columns(f);
  return f;
}

double opt_double(const Reader& r, const std::string& obj, const std::string& name, double fallback = std::nan("")) {
  if (!r.has_attr(obj, name)) return fallback;
  try {
    return r.attr_double(obj, name);
  } catch (const core::h5::Error&) {
    return fallback;
  }
}

/// /soundness/NAME of a `domain check` file: the verdict and the measured approach per condition.
void read_soundness(const Reader& r, DomainFile& f) {
  if (!r.is_group("/soundness")) return;
  for (const auto& n : r.children("/soundness")) {
    const std::string g = "/soundness/" + n;
    SoundnessRow s;
    s.name = n;
    s.kind = opt_string(r, g, "kind");
    s.detail = opt_string(r, g, "detail");
    s.statement = opt_string(r, g, "statement");
    s.pass = opt_double(r, g, "pass", 0) != 0;
    s.samples = static_cast<long>(opt_double(r, g, "samples", 0));
    s.on_singular = static_cast<long>(opt_double(r, g, "on_singular", 0));
    s.off_regular = static_cast<long>(opt_double(r, g, "off_regular", 0));
    s.exponent = opt_double(r, g, "exponent");
    s.exponent_min = opt_double(r, g, "exponent_min");
    s.on_sigma_max = opt_double(r, g, "on_sigma_max");
    s.off_sigma_min = opt_double(r, g, "off_sigma_min");
    if (r.is_dataset(g + "/distance") && r.is_dataset(g + "/sigma_rel")) {
      s.distance = r.dataset(g + "/distance").data;
      s.sigma_rel = r.matrix(g + "/sigma_rel");
      if (static_cast<std::size_t>(s.sigma_rel.cols()) != s.distance.size())
        throw InputError(f.path + ": " + g + "/sigma_rel has " + std::to_string(s.sigma_rel.cols()) + " columns for " +
                         std::to_string(s.distance.size()) + " distances");
    }
    CheckRow c;
    c.name = "soundness." + n;
    c.value = s.exponent;
    c.has_pass = true;
    c.pass = s.pass;
    c.detail = s.statement.empty() ? s.detail : s.statement;
    f.checks.push_back(c);
    f.soundness.push_back(std::move(s));
  }
  if (r.is_group("/search") && r.has_attr("/", "unlisted_singularity")) {
    CheckRow c;
    c.name = "completeness";
    c.value = opt_double(r, "/search", "best_sigma_rel");
    c.has_pass = true;
    c.pass = opt_double(r, "/", "unlisted_singularity", 0) == 0;
    c.detail = "smallest σ_rel the search found away from every listed condition" +
               std::string(c.pass ? "" : " — an unlisted singularity");
    f.checks.push_back(c);
  }
}

/// /t and /margins_rel/NAME of a `domain trajectory` file (indicator / threshold along a run).
void read_trajectory(const Reader& r, DomainFile& f) {
  if (!r.is_dataset("/t") || !r.is_group("/margins_rel")) return;
  f.t = vector_of(r, "/t");
  for (const auto& n : r.children("/margins_rel")) {
    const std::string p = "/margins_rel/" + n;
    if (!r.is_dataset(p)) continue;
    MarginSeries m;
    m.name = n;
    m.values = r.dataset(p).data;  // NaN where the QSF was undefined: drawn as a gap
    if (m.values.size() != f.t.size())
      throw InputError(f.path + ": " + p + " has " + std::to_string(m.values.size()) + " samples, /t has " +
                       std::to_string(f.t.size()));
    m.has_threshold = true;
    m.threshold = 1.0;
    m.description = opt_string(r, "/conditions", "description_" + n);
    CheckRow c;
    c.name = "margin." + n;
    c.value = opt_double(r, "/margins_rel", "min_" + n);
    c.has_limit = c.has_pass = true;
    c.limit = 1.0;
    c.pass = c.value >= 1.0;
    c.detail = "min of " + n + " / threshold " + fmt_g(opt_double(r, "/margins_rel", "threshold_" + n), 4) + " at t = " +
               fmt_g(opt_double(r, "/margins_rel", "t_min_" + n), 6) + " s";
    f.checks.push_back(c);
    f.margins_rel.push_back(std::move(m));
  }
}

/// /curves/NAME of a slice: rows (x0, y0, x1, y1), pieces of the indicator's zero set.
void read_curves(const Reader& r, DomainFile& f) {
  if (!r.is_group("/curves")) return;
  for (const auto& n : r.children("/curves")) {
    const std::string p = "/curves/" + n;
    if (!r.is_dataset(p)) continue;
    SliceCurve c{n, r.matrix(p)};
    if (c.segments.cols() != 4) throw InputError(f.path + ": " + p + " must have 4 columns (x0, y0, x1, y1)");
    f.curves.push_back(std::move(c));
  }
}

/// The unit of a domain coordinate (a state, an input, or an alias of one) from the registry.
std::string coordinate_unit(const std::string& model, const std::string& name) {
  if (!registry::is_model(model)) return {};
  return registry::visit_model(model, [&]<typename M>(std::type_identity<M>) -> std::string {
    using T = registry::ModelTrait<M>;
    std::vector<registry::Coordinate> all = T::states();
    for (const auto& c : T::inputs()) all.push_back(c);
    auto find = [&](const std::string& n) -> std::optional<std::string> {
      for (const auto& c : all)
        if (c.name == n) return c.unit;
      return std::nullopt;
    };
    if (auto u = find(name)) return *u;
    for (const auto& [alias, canonical] : T::aliases())  // "u0" is the input "thrust"
      if (canonical == name || alias == name)
        if (auto u = find(alias == name ? canonical : alias)) return *u;
    if (name.size() > 1 && name[0] == 'u') {  // u<i>: input i
      const std::size_t i = static_cast<std::size_t>(std::atoi(name.c_str() + 1));
      const auto in = T::inputs();
      if (name.find_first_not_of("0123456789", 1) == std::string::npos && i < in.size()) return in[i].unit;
    }
    return {};
  });
}

DomainFile load_domain(const Reader& r) {
  DomainFile f;
  f.path = r.path();
  f.id = fs::path(f.path).stem().string();
  f.attrs = root_attrs(r);
  f.mode = opt_string(r, "/", "mode");
  f.model = opt_string(r, "/", "model");
  f.checks = read_checks(r);
  read_soundness(r, f);
  read_trajectory(r, f);
  read_curves(r, f);
  f.heatmap = opt_string(r, "/", "heatmap");
  if (f.heatmap.empty()) return f;  // a check or trajectory file: no heat map
  if (!r.is_dataset(f.heatmap))
    throw InputError(f.path + ": attribute 'heatmap' names '" + f.heatmap + "', which is not a dataset in the file");
  const core::h5::Array a = r.dataset(f.heatmap);
  if (a.rank() != 2)
    throw InputError(f.path + ": heat-map dataset " + f.heatmap + " must be 2-D, has rank " + std::to_string(a.rank()));
  f.map = r.matrix(f.heatmap);
  const auto rows = static_cast<std::size_t>(f.map.rows()), cols = static_cast<std::size_t>(f.map.cols());
  if (r.is_dataset("/axis_x")) f.axis_x = vector_of(r, "/axis_x");
  if (r.is_dataset("/axis_y")) f.axis_y = vector_of(r, "/axis_y");
  const bool have_x = !f.axis_x.empty(), have_y = !f.axis_y.empty();
  const bool fits = (!have_x || f.axis_x.size() == cols) && (!have_y || f.axis_y.size() == rows);
  const bool fits_t = (!have_x || f.axis_x.size() == rows) && (!have_y || f.axis_y.size() == cols);
  if (!fits && fits_t) {
    const RowMatrix tr = f.map.transpose();
    f.map = tr;
  } else if (!fits) {
    throw InputError(f.path + ": heat-map dataset " + f.heatmap + " is " + std::to_string(rows) + " x " +
                     std::to_string(cols) + ", which matches neither len(/axis_y) x len(/axis_x) = " +
                     std::to_string(f.axis_y.size()) + " x " + std::to_string(f.axis_x.size()) + " nor its transpose");
  }
  if (!have_x)
    for (Eigen::Index j = 0; j < f.map.cols(); ++j) f.axis_x.push_back(static_cast<double>(j));
  if (!have_y)
    for (Eigen::Index i = 0; i < f.map.rows(); ++i) f.axis_y.push_back(static_cast<double>(i));
  const std::string rx = opt_string(r, "/", "x_label"), ry = opt_string(r, "/", "y_label");
  f.xlabel = have_x ? axis_label(r, "/axis_x", rx.empty() ? "x" : rx) : "column index";
  f.ylabel = have_y ? axis_label(r, "/axis_y", ry.empty() ? "y" : ry) : "row index";
  // A slice names its axes by coordinate only: the unit is the file's (x_unit, written by domain),
  // else the registry's states().
  auto add_unit = [&](std::string& label, const char* ds, const std::string& name, const char* canonical) {
    if (label.find('[') != std::string::npos || !r.is_dataset(ds) || name.empty()) return;
    std::string u = opt_string(r, "/", std::string(canonical) + "_unit");
    if (u == "-") return;
    if (u.empty()) u = coordinate_unit(f.model, name);
    if (u.empty()) u = coordinate_unit(f.model, opt_string(r, "/", canonical));
    if (!u.empty()) label += " [" + u + "]";
  };
  add_unit(f.xlabel, "/axis_x", rx, "x");
  add_unit(f.ylabel, "/axis_y", ry, "y");
  f.zlabel = axis_label(r, f.heatmap, fs::path(f.heatmap).filename().string());
  return f;
}

GainoptFile load_gainopt(const Reader& r) {
  GainoptFile f;
  f.path = r.path();
  f.id = fs::path(f.path).stem().string();
  f.attrs = root_attrs(r);
  if (!r.is_dataset("/history/objective"))
    throw InputError(f.path + ": dataset /history/objective is missing (required by " + kGainoptFormat + ")");
  f.objective = vector_of(r, "/history/objective");
  if (r.is_dataset("/history/feasible")) {
    f.feasible = vector_of(r, "/history/feasible");
    if (f.feasible.size() != f.objective.size())
      throw InputError(f.path + ": /history/feasible has " + std::to_string(f.feasible.size()) +
                       " values, /history/objective " + std::to_string(f.objective.size()));
  }
  f.ylabel = axis_label(r, "/history/objective", "objective");
  f.checks = read_checks(r);
  return f;
}

/// A JSON array of strings stored as a string attribute (the campaign's `names`).
std::vector<std::string> names_attr(const Reader& r, const std::string& object, std::size_t expect) {
  std::vector<std::string> v;
  try {
    v = core::parse_json(r.attr_string(object, "names"), r.path() + ": " + object + ": attribute names").get<std::vector<std::string>>();
  } catch (const std::exception&) {
    throw InputError(r.path() + ": " + object + ": attribute 'names' must be a JSON array of strings");
  }
  if (v.size() != expect)
    throw InputError(r.path() + ": " + object + ": 'names' has " + std::to_string(v.size()) + " entries for " +
                     std::to_string(expect));
  return v;
}

/// The fields of a campaign's statistics that the report reads, with the types it reads them as:
/// a tampered file is refused naming the field, never read as the wrong type.
void check_statistics(const nlohmann::json& st, const std::string& where) {
  using nlohmann::json;
  auto fail = [&](const std::string& field, const char* want) {
    throw InputError(core::field_where(where, field) + ": expected " + want);
  };
  auto number = [&](const json& o, const std::string& at, const char* key) {
    if (o.contains(key) && !o[key].is_number() && !o[key].is_null()) fail(at + key, "a number");
  };
  if (!st.is_object()) fail("", "an object");
  if (st.contains("failing_fraction") && !st["failing_fraction"].is_number()) fail("failing_fraction", "a number");
  for (const char* k : {"failing_count", "not_completed"})
    if (st.contains(k) && !st[k].is_number_integer()) fail(k, "an integer");
  if (st.contains("worst_run")) {
    const json& w = st["worst_run"];
    if (!w.is_object()) fail("worst_run", "an object");
    if (w.contains("index") && !w["index"].is_number_integer()) fail("worst_run.index", "an integer");
    if (w.contains("stop_reason") && !w["stop_reason"].is_string()) fail("worst_run.stop_reason", "a string");
    if (w.contains("draws")) {
      if (!w["draws"].is_object()) fail("worst_run.draws", "an object of numbers");
      for (auto it = w["draws"].begin(); it != w["draws"].end(); ++it)
        if (!it.value().is_number()) fail("worst_run.draws." + it.key().substr(0, 60), "a number");
    }
  }
  for (const char* group : {"metrics", "checks"}) {
    if (!st.contains(group)) continue;
    if (!st[group].is_object()) fail(group, "an object");
    for (auto it = st[group].begin(); it != st[group].end(); ++it) {
      const std::string at = std::string(group) + "." + it.key().substr(0, 60) + ".";
      if (!it.value().is_object()) fail(at.substr(0, at.size() - 1), "an object");
      for (const char* k : {"mean", "p05", "p50", "p95", "max", "argmax", "missing", "failing_fraction"}) number(it.value(), at, k);
      if (it.value().contains("failing") && !it.value()["failing"].is_number_integer()) fail(at + "failing", "an integer");
    }
  }
}

/// The failing fraction of each verify check, from the statistics, as check rows (limit 0).
std::vector<CheckRow> campaign_checks(const CampaignFile& f) {
  std::vector<CheckRow> out;
  // Malformed, too deep or with a duplicate key: an InputError naming the file and the attribute.
  const nlohmann::json st = core::parse_json(f.statistics_json, f.path + ": root attribute statistics_json");
  check_statistics(st, f.path + ": root attribute statistics_json");
  if (!st.contains("checks") || !st["checks"].is_object()) return out;
  const double n = static_cast<double>(f.pass.size());
  for (auto it = st["checks"].begin(); it != st["checks"].end(); ++it) {
    CheckRow c;
    c.name = it.key() + "_failing";
    c.value = it.value().value("failing_fraction", 0.0);
    c.has_limit = c.has_pass = true;
    c.limit = 0;
    c.pass = c.value == 0;
    c.detail = std::to_string(it.value().value("failing", 0L)) + " of " + std::to_string(static_cast<long>(n)) +
               " runs fail " + it.key();
    out.push_back(std::move(c));
  }
  return out;
}

CampaignFile load_campaign(const Reader& r) {
  CampaignFile f;
  f.path = r.path();
  f.name = opt_string(r, "/", "name");
  f.id = f.name.empty() ? fs::path(f.path).stem().string() : f.name + ".campaign";
  f.model = opt_string(r, "/", "model");
  f.scenario = opt_string(r, "/", "scenario");
  for (auto& a : root_attrs(r))
    if (a.name != "campaign_json" && a.name != "statistics_json") f.attrs.push_back(std::move(a));
  if (!r.is_dataset("/runs/pass")) throw InputError(f.path + ": dataset /runs/pass is missing (required by " + kCampaignFormat + ")");
  f.pass = vector_of(r, "/runs/pass");
  const std::size_t N = f.pass.size();
  if (r.is_dataset("/runs/draws")) {
    f.draws = r.matrix("/runs/draws");
    if (static_cast<std::size_t>(f.draws.rows()) != N) throw InputError(f.path + ": /runs/draws must have one row per run");
    f.variables = names_attr(r, "/runs/draws", static_cast<std::size_t>(f.draws.cols()));
    f.relative.assign(f.variables.size(), false);
    if (r.has_attr("/runs/draws", "relative")) {
      const nlohmann::json rel = nlohmann::json::parse(r.attr_string("/runs/draws", "relative"), nullptr, false);
      for (std::size_t i = 0; rel.is_array() && i < rel.size() && i < f.relative.size(); ++i)
        f.relative[i] = rel[i].is_boolean() && rel[i].get<bool>();
    }
  }
  if (r.is_dataset("/runs/metrics")) {
    f.values = r.matrix("/runs/metrics");
    if (static_cast<std::size_t>(f.values.cols()) != N) throw InputError(f.path + ": /runs/metrics must have one column per run");
    f.metrics = names_attr(r, "/runs/metrics", static_cast<std::size_t>(f.values.rows()));
  }
  f.statistics_json = opt_string(r, "/", "statistics_json");
  f.checks = campaign_checks(f);
  if (r.is_dataset("/runs/severity")) f.severity = vector_of(r, "/runs/severity");
  if (f.severity.size() != N) f.severity.clear();
  // The spec's limits, for the figures' limit lines (a damaged spec only costs the lines).
  const nlohmann::json spec = nlohmann::json::parse(opt_string(r, "/", "campaign_json"), nullptr, false);
  if (spec.is_object() && spec.contains("limits") && spec["limits"].is_object())
    for (const auto& [k, v] : spec["limits"].items())
      if (v.is_number()) f.limits.emplace_back(k, v.get<double>());
  return f;
}

}  // namespace

std::vector<CheckRow> read_checks(const Reader& r) {
  std::vector<CheckRow> out;
  if (!r.is_group("/checks")) return out;
  const std::string suffix = "_value";
  for (const auto& a : r.attr_names("/checks")) {
    if (!ends_with(a, suffix)) continue;
    CheckRow c;
    c.name = a.substr(0, a.size() - suffix.size());
    c.value = r.attr_double("/checks", a);
    if (r.has_attr("/checks", c.name + "_limit")) c.has_limit = true, c.limit = r.attr_double("/checks", c.name + "_limit");
    if (r.has_attr("/checks", c.name + "_pass")) c.has_pass = true, c.pass = r.attr_double("/checks", c.name + "_pass") != 0;
    c.detail = opt_string(r, "/checks", c.name + "_detail");
    c.unit = opt_string(r, "/checks", c.name + "_unit");
    out.push_back(std::move(c));
  }
  return out;
}

std::string file_format(const std::string& path) {
  const Reader r = open(path);
  if (!r.has_attr("/", "format"))
    throw InputError(path + ": no 'format' attribute on the root group — not a qsfv result file (supported: " +
                     kRunFormat + ", " + kDomainFormat + ", " + kGainoptFormat + ")");
  try {
    return r.attr_string("/", "format");
  } catch (const core::h5::Error&) {
    throw InputError(path + ": the root attribute 'format' is not a string — not a qsfv result file");
  }
}

Input load_input(const std::string& path) {
  const std::string format = file_format(path);
  const Reader r = open(path);
  try {
    if (format == kRunFormat || format == kRunFormat2) return load_run(r, format);
    if (format == kDomainFormat) return load_domain(r);
    if (format == kGainoptFormat) return load_gainopt(r);
    if (format == kCampaignFormat) return load_campaign(r);
  } catch (const core::h5::Error& e) {
    throw InputError(path + ": " + e.what());
  }
  throw InputError(path + ": unsupported format '" + format + "' (supported: " + kRunFormat + ", " + kRunFormat2 + ", " + kDomainFormat +
                   ", " + kGainoptFormat + ", " + kCampaignFormat + ")");
}

std::string RunFile::unit(const std::string& dataset, std::size_t col) const {
  const auto it = columns.find(dataset);
  return it != columns.end() && col < it->second.units.size() ? it->second.units[col] : std::string();
}

std::string RunFile::name(const std::string& dataset, std::size_t col, const std::string& fallback) const {
  const auto it = columns.find(dataset);
  if (it == columns.end() || col >= it->second.names.size() || it->second.names[col].empty()) return fallback;
  return it->second.names[col];
}

const std::string& input_path(const Input& in) {
  return std::visit([](const auto& f) -> const std::string& { return f.path; }, in);
}

std::string input_kind(const Input& in) {
  if (std::holds_alternative<RunFile>(in)) return "run";
  if (std::holds_alternative<DomainFile>(in)) return "domain";
  if (std::holds_alternative<CampaignFile>(in)) return "campaign";
  return "gainopt";
}

std::string input_id(const Input& in) {
  if (const auto* r = std::get_if<RunFile>(&in)) return r->id();
  if (const auto* d = std::get_if<DomainFile>(&in)) return d->id;
  if (const auto* c = std::get_if<CampaignFile>(&in)) return c->id;
  return std::get<GainoptFile>(in).id;
}

}  // namespace reports
