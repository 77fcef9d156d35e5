#include "verify/replay/log_map.hpp"

#include "core/errors.hpp"
#include "core/files.hpp"
#include "core/json.hpp"
#include "core/json_fields.hpp"
#include "core/text.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <sstream>
#include <string_view>

namespace verify {

namespace fs = std::filesystem;
using core::InputError;

double seconds_per(const std::string& unit, const std::string& where) {
  if (unit == "s") return 1.0;
  if (unit == "ms") return 1e-3;
  if (unit == "us" || unit == "\xC2\xB5s") return 1e-6;  // PX4's timestamps
  if (unit == "ns") return 1e-9;
  throw InputError(where + ": time unit " + core::printable(unit) + " (known: s, ms, us, ns)");
}

namespace {

using Fields = core::JsonFields<nlohmann::json>;

ColumnRef column_ref(const Fields& f, const nlohmann::json& j, const std::string& path) {
  if (j.is_string()) return ColumnRef{"", f.string(j, path)};
  f.object(j, path);
  f.known_keys(j, path, {"column", "scale", "offset"});
  ColumnRef r{"", f.string(f.required(j, "column", path), path + ".column")};
  if (const auto* s = Fields::find(j, "scale")) r.scale = f.number(*s, path + ".scale");
  if (const auto* o = Fields::find(j, "offset")) r.offset = f.number(*o, path + ".offset");
  return r;
}

QuaternionRef quaternion_ref(const Fields& f, const nlohmann::json& j, const std::string& path) {
  f.object(j, path);
  f.known_keys(j, path, {"columns", "euler_zyx"});
  const auto& c = f.array(f.required(j, "columns", path), path + ".columns");
  const auto& e = f.array(f.required(j, "euler_zyx", path), path + ".euler_zyx");
  if (c.size() != 4) f.fail(path + ".columns", "expected the 4 columns of (w, x, y, z), got " + std::to_string(c.size()));
  if (e.size() != 3) f.fail(path + ".euler_zyx", "expected the 3 coordinates of (phi, theta, psi), got " + std::to_string(e.size()));
  QuaternionRef q;
  for (std::size_t i = 0; i < 4; ++i) q.wxyz[i] = ColumnRef{"", f.string(c[i], core::indexed(path + ".columns", i))};
  for (std::size_t i = 0; i < 3; ++i) q.euler[i] = f.string(e[i], core::indexed(path + ".euler_zyx", i));
  return q;
}

LogMap map_from_json(const std::string& path) {
  const nlohmann::json j = core::parse_json(core::read_input_file(path), path);
  const Fields f(path);
  f.object(j, "");
  f.known_keys(j, "", {"format", "time", "time_unit", "time_base", "columns", "quaternion", "description"});
  if (const std::string fmt = f.string(f.required(j, "format", ""), "format"); fmt != "qsfv-log-map/1")
    f.fail("format", "expected \"qsfv-log-map/1\", got " + Fields::quote(fmt));
  LogMap m;
  m.where = path;
  if (const auto* t = Fields::find(j, "time")) {
    m.time = column_ref(f, *t, "time");
    if (!(m.time.scale > 0)) f.fail("time.scale", "must be positive (time runs forward), got " + core::fmt_g(m.time.scale));
  }
  if (const auto* u = Fields::find(j, "time_unit")) m.time_unit = f.string(*u, "time_unit");
  seconds_per(m.time_unit, f.where("time_unit"));
  if (const auto* b = Fields::find(j, "time_base")) {
    m.time_base = f.string(*b, "time_base");
    if (m.time_base.empty()) f.fail("time_base", "empty (name a topic of the map, or leave the field out)");
  }
  if (const auto* c = Fields::find(j, "columns")) {
    f.object(*c, "columns");
    for (auto it = c->begin(); it != c->end(); ++it) m.columns[it.key()] = column_ref(f, it.value(), "columns." + it.key());
  }
  if (const auto* q = Fields::find(j, "quaternion")) m.quaternion = quaternion_ref(f, *q, "quaternion");
  return m;
}

/// NAME=COLUMN,NAME=COLUMN; NAME t is the time.
LogMap map_from_text(const std::string& text) {
  LogMap m;
  std::istringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == item.size())
      throw InputError("--columns: " + core::printable(item) + " is not NAME=COLUMN (e.g. t=timestamp,thrust=T), or give a .json map");
    const std::string name = item.substr(0, eq), column = item.substr(eq + 1);
    if (name == "t") {
      m.time.column = column;
    } else if (!m.columns.emplace(name, ColumnRef{"", column}).second) {
      throw InputError("--columns: " + core::printable(name) + " is mapped twice");
    }
  }
  if (m.columns.empty() && m.time.column.empty()) throw InputError("--columns: empty (NAME=COLUMN,…)");
  return m;
}

}  // namespace

LogMap parse_log_map(const std::string& text) {
  return text.ends_with(".json") ? map_from_json(text) : map_from_text(text);
}

std::array<double, 3> euler_zyx_of_quaternion(const std::array<double, 4>& q) {
  const double nrm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  const double w = q[0] / nrm, x = q[1] / nrm, y = q[2] / nrm, z = q[3] / nrm;
  // R(q) = R3(ψ)R2(θ)R1(φ): R32 = cθ sφ, R33 = cθ cφ, R31 = −sθ, R21 = cθ sψ, R11 = cθ cψ.
  const double sin_theta = std::clamp(2.0 * (w * y - x * z), -1.0, 1.0);
  return {std::atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)), std::asin(sin_theta),
          std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))};
}

namespace {

/// The cells of a CSV line, trimmed of blanks (a view of the line: no copies of long lines).
std::vector<std::string> split_csv(std::string_view line) {
  std::vector<std::string> v;
  for (std::size_t at = 0;;) {
    const std::size_t comma = std::min(line.find(',', at), line.size());
    std::string_view cell = line.substr(at, comma - at);
    const auto a = cell.find_first_not_of(" \t\r"), b = cell.find_last_not_of(" \t\r");
    v.emplace_back(a == std::string_view::npos ? std::string_view() : cell.substr(a, b - a + 1));
    if (comma == line.size()) break;
    at = comma + 1;
  }
  if (line.empty()) v.clear();
  return v;
}

/// A cell as a finite number; subnormals (1e-310) are numbers, underflow to 0 too.
bool parse_number(const std::string& cell, double& v) {
  if (cell.empty()) return false;
  char* end = nullptr;
  errno = 0;
  v = std::strtod(cell.c_str(), &end);
  if (end != cell.c_str() + cell.size() || cell.find_first_of("xX") != std::string::npos) return false;  // no hex floats
  return std::isfinite(v) && !(errno == ERANGE && std::abs(v) > 1.0);  // ERANGE with |v| ≤ 1: underflow
}

std::string header_list(const std::vector<std::string>& h) {
  std::string s;
  for (std::size_t i = 0; i < h.size() && i < 16; ++i) s += (i ? ", " : "") + core::printable(h[i], 30);
  return h.size() > 16 ? s + ", … (" + std::to_string(h.size()) + " columns)" : s;
}

/// A column of one table wanted for `purpose` ("state theta", "the time").
struct Wanted {
  std::string column, purpose;
};

/// A CSV file read once: its header, then the columns asked for.
struct CsvFile {
  std::string path, text;
  std::vector<std::string> header;
  std::size_t body = 0;  ///< offset of line 2
};

CsvFile open_csv(const std::string& path) {
  CsvFile f{path, core::read_input_file(path, std::size_t{256} << 20), {}, 0};
  if (f.text.rfind("\xEF\xBB\xBF", 0) == 0) f.text.erase(0, 3);  // a UTF-8 byte-order mark (spreadsheet exports)
  if (f.text.empty()) throw InputError(path + ": empty file (expected a header line)");
  const auto nl = f.text.find('\n');
  f.body = nl == std::string::npos ? f.text.size() : nl + 1;
  f.header = split_csv(std::string_view(f.text).substr(0, nl == std::string::npos ? f.text.size() : nl));
  return f;
}

/// Columns of a CSV file as numbers, in the order asked, with each row's line number; every row
/// has as many cells as the header; other columns may hold anything.
struct Columns {
  std::vector<std::vector<double>> values;
  std::vector<long> lines;
};

Columns read_columns(const CsvFile& f, const std::vector<Wanted>& wanted, const std::string& map_where) {
  std::vector<std::size_t> index;
  for (const auto& w : wanted) {
    const auto it = std::find(f.header.begin(), f.header.end(), w.column);
    if (it == f.header.end())
      throw InputError(f.path + ": line 1: no column " + core::printable(w.column) + " for " + w.purpose + "; the header has: " +
                       header_list(f.header) +
                       (map_where == "--columns" ? std::string(" (map one: --columns NAME=COLUMN)") : " (the map is " + map_where + ")"));
    if (std::find(it + 1, f.header.end(), w.column) != f.header.end())
      throw InputError(f.path + ": line 1: column " + core::printable(w.column) + " (for " + w.purpose + ") appears twice in the header");
    index.push_back(static_cast<std::size_t>(it - f.header.begin()));
  }
  Columns out{std::vector<std::vector<double>>(wanted.size()), {}};
  // Line by line over the text itself (no copy of a file of up to 256 MiB).
  for (std::size_t at = f.body, lineno = 2; at < f.text.size(); ++lineno) {
    const std::size_t nl = std::min(f.text.find('\n', at), f.text.size());
    const std::string_view line = std::string_view(f.text).substr(at, nl - at);
    at = nl + 1;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    if (static_cast<long>(out.lines.size()) >= kMaxLogSamples)
      throw InputError(f.path + ": more than " + std::to_string(kMaxLogSamples) + " samples");
    const auto cells = split_csv(line);
    if (cells.size() != f.header.size())
      throw InputError(f.path + ": line " + std::to_string(lineno) + ": expected " + std::to_string(f.header.size()) +
                       " numbers, got " + std::to_string(cells.size()));
    for (std::size_t c = 0; c < index.size(); ++c) {
      double v = 0;
      if (!parse_number(cells[index[c]], v))
        throw InputError(f.path + ": line " + std::to_string(lineno) + ", column " + std::to_string(index[c] + 1) + " (" +
                         core::printable(wanted[c].column, 30) + "): not a finite number: " + core::printable(cells[index[c]]));
      out.values[c].push_back(v);
    }
    out.lines.push_back(static_cast<long>(lineno));
  }
  if (out.lines.empty()) throw InputError(f.path + ": no samples after the header");
  return out;
}

/// One coordinate's source after the map: a column (with its scale) or a quaternion's angle.
struct Source {
  std::string purpose;  ///< "state theta"
  ColumnRef ref;
  int euler = -1;  ///< 0, 1, 2: φ, θ, ψ of the map's quaternion
};

/// Per coordinate (states, then inputs): where the map says it is; unmapped ones by their name.
std::vector<Source> resolve_sources(const LogMap& map, const std::vector<std::string>& xs, const std::vector<std::string>& us,
                                    const std::vector<std::string>& header_guess) {
  std::vector<Source> out;
  std::set<std::string> used;
  for (std::size_t i = 0; i < xs.size() + us.size(); ++i) {
    const bool state = i < xs.size();
    const std::string name = state ? xs[i] : us[i - xs.size()];
    const std::string generic = std::string(state ? "x" : "u") + std::to_string((state ? i : i - xs.size()) + 1);
    Source s{std::string(state ? "state " : "input ") + name, ColumnRef{"", name}, -1};
    const auto a = map.columns.find(name), b = map.columns.find(generic);
    if (a != map.columns.end() && b != map.columns.end())
      throw InputError(map.where + ": " + name + " is mapped twice (as '" + name + "' and as '" + generic + "')");
    if (a != map.columns.end()) s.ref = a->second, used.insert(name);
    else if (b != map.columns.end()) s.ref = b->second, used.insert(generic);
    else if (std::find(header_guess.begin(), header_guess.end(), generic) != header_guess.end()) s.ref.column = generic;
    if (map.quaternion && state)
      for (int k = 0; k < 3; ++k)
        if (map.quaternion->euler[static_cast<std::size_t>(k)] == name) {
          if (used.count(name) || used.count(generic))
            throw InputError(map.where + ": " + name + " comes from the quaternion and from a column");
          s.euler = k, used.insert(name);
        }
    out.push_back(s);
  }
  for (const auto& [key, ref] : map.columns)
    if (!used.count(key))
      throw InputError(map.where + ": " + core::printable(key) + " is not a coordinate of the model (states: " + header_list(xs) +
                       "; inputs: " + header_list(us) + ")");
  if (map.quaternion)
    for (const auto& e : map.quaternion->euler)
      if (!used.count(e)) throw InputError(map.where + ": quaternion.euler_zyx: " + core::printable(e) + " is not a state of the model");
  return out;
}

/// Angles made continuous along the log (a wrap of ψ at ±π is a jump of 2π, not a turn).
void unwrap(RowMatrix& x, Eigen::Index col) {
  for (Eigen::Index k = 1; k < x.rows(); ++k) {
    const double d = x(k, col) - x(k - 1, col);
    x(k, col) -= 2.0 * M_PI * std::round(d / (2.0 * M_PI));
  }
}

/// The columns a set of sources needs: the time, each column source, the quaternion's four.
std::vector<Wanted> wanted_columns(const std::string& time_column, const std::vector<Source>& src, const LogMap& map) {
  std::vector<Wanted> w{{time_column, "the time"}};
  for (const auto& s : src)
    if (s.euler < 0) w.push_back({s.ref.column, s.purpose});
  if (map.quaternion)
    for (std::size_t i = 0; i < 4; ++i) w.push_back({map.quaternion->wxyz[i].column, std::string("quaternion ") + "wxyz"[i]});
  return w;
}

/// x and u from columns aligned on the samples (in wanted_columns' order after the time).
void assemble(FlightLog& log, const std::vector<Source>& src, const std::vector<const std::vector<double>*>& cols, std::size_t n,
              const LogMap& map) {
  const auto N = static_cast<Eigen::Index>(log.t.size());
  log.x.resize(N, static_cast<Eigen::Index>(n));
  log.u.resize(N, static_cast<Eigen::Index>(src.size() - n));
  std::size_t c = 0;
  for (std::size_t j = 0; j < src.size(); ++j) {
    if (src[j].euler >= 0) continue;
    RowMatrix& dst = j < n ? log.x : log.u;
    const auto col = static_cast<Eigen::Index>(j < n ? j : j - n);
    for (Eigen::Index k = 0; k < N; ++k) {
      dst(k, col) = src[j].ref.scale * (*cols[c])[static_cast<std::size_t>(k)] + src[j].ref.offset;
      if (!std::isfinite(dst(k, col)))
        throw InputError(map.where + ": " + src[j].purpose + " = " + core::fmt_g(src[j].ref.scale) + " · " + core::printable(src[j].ref.text()) +
                         " + " + core::fmt_g(src[j].ref.offset) + " overflows at sample " + std::to_string(k) + " (t = " +
                         core::fmt_g(log.t[static_cast<std::size_t>(k)]) + " s)");
    }
    ++c;
  }
  if (!map.quaternion) return;
  for (Eigen::Index k = 0; k < N; ++k) {
    std::array<double, 4> q{};
    for (std::size_t i = 0; i < 4; ++i) q[i] = (*cols[c + i])[static_cast<std::size_t>(k)];
    // A unit quaternion as logged (its norm drifts in the last digits): far from 1 it is not one.
    const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (!(norm >= 0.5 && norm <= 2.0))
      throw InputError(log.path + ": sample " + std::to_string(k) + " (t = " + core::fmt_g(log.t[static_cast<std::size_t>(k)]) +
                       " s): the quaternion (" + core::fmt_g(q[0]) + ", " + core::fmt_g(q[1]) + ", " + core::fmt_g(q[2]) + ", " +
                       core::fmt_g(q[3]) + ") has norm " + core::fmt_g(norm) + ", not a rotation (a unit quaternion)");
    const auto e = euler_zyx_of_quaternion(q);
    for (std::size_t j = 0; j < n; ++j)
      if (src[j].euler >= 0) log.x(k, static_cast<Eigen::Index>(j)) = e[static_cast<std::size_t>(src[j].euler)];
  }
  for (std::size_t j = 0; j < n; ++j)
    if (src[j].euler >= 0) unwrap(log.x, static_cast<Eigen::Index>(j));
}

/// Times in seconds (unit · column + offset), strictly increasing, within ±1e9 s (a log of more
/// than 30 years is a wrong --time-unit), for the rows `rows` of the columns (all when empty).
std::vector<double> sample_times(const std::string& path, const Columns& c, double unit, double offset,
                                 const std::vector<std::size_t>& rows = {}) {
  const std::size_t N = rows.empty() ? c.values[0].size() : rows.size();
  std::vector<double> t(N);
  for (std::size_t k = 0; k < N; ++k) {
    const std::size_t r = rows.empty() ? k : rows[k];
    t[k] = c.values[0][r] * unit + offset;
    const std::string at = path + ": line " + std::to_string(c.lines[r]) + ": t = " + core::fmt_g(c.values[0][r]);
    if (!(std::abs(t[k]) <= 1e9)) throw InputError(at + " is " + core::fmt_g(t[k]) + " s, beyond ±1e9 s (check --time-unit)");
    if (k > 0 && !(t[k] > t[k - 1])) throw InputError(at + " does not increase");
  }
  return t;
}

FlightLog load_one_csv(const std::string& path, const LogMap& map, const std::vector<std::string>& xs,
                       const std::vector<std::string>& us) {
  const CsvFile f = open_csv(path);
  const std::vector<Source> src = resolve_sources(map, xs, us, f.header);
  const Columns c = read_columns(f, wanted_columns(map.time.column.empty() ? "t" : map.time.column, src, map), map.where);
  FlightLog log;
  log.path = path;
  if (!map.time_base.empty()) throw InputError(map.where + ": time_base applies to a directory of topics, not to one CSV");
  log.t = sample_times(path, c, seconds_per(map.time_unit, map.where) * map.time.scale, map.time.offset);
  std::vector<const std::vector<double>*> cols;
  for (std::size_t i = 1; i < c.values.size(); ++i) cols.push_back(&c.values[i]);
  assemble(log, src, cols, xs.size(), map);
  return log;
}

/// TOPIC.FIELD of a directory log.
ColumnRef split_topic(ColumnRef r, const std::string& purpose, const std::string& where) {
  const auto dot = r.column.find('.');
  if (dot == std::string::npos || dot == 0 || dot + 1 == r.column.size())
    throw InputError(where + ": " + purpose + ": " + core::printable(r.column) +
                     " is not TOPIC.FIELD (a directory log is one CSV per topic, e.g. vehicle_local_position.x)");
  r.topic = r.column.substr(0, dot), r.column = r.column.substr(dot + 1);
  return r;
}

/// The CSV of a topic in a ulog2csv directory: TOPIC.csv, else <log>_TOPIC_0.csv (instance 0), else
/// <log>_TOPIC.csv (TOPIC naming its instance, e.g. actuator_outputs_1); two candidates are an error.
std::string topic_file(const std::string& dir, const std::string& topic) {
  const std::array<std::string, 3> tiers{topic + ".csv", "_" + topic + "_0.csv", "_" + topic + ".csv"};
  std::vector<std::vector<std::string>> hits(3);
  std::size_t seen = 0;
  std::error_code ec;
  // Names only: whatever a matching entry is (FIFO, device, loop), reading it says so.
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (++seen > 100000) throw InputError(dir + ": more than 100000 entries");
    const std::string name = it->path().filename().string();
    if (name == tiers[0]) hits[0].push_back(name);
    else if (name.ends_with(tiers[1])) hits[1].push_back(name);
    else if (name.ends_with(tiers[2])) hits[2].push_back(name);
  }
  if (ec) throw InputError(dir + ": cannot list the directory: " + ec.message());
  for (auto& h : hits) {
    std::sort(h.begin(), h.end());
    if (h.size() > 1) throw InputError(dir + ": topic " + core::printable(topic) + " matches " + h[0] + " and " + h[1] + " (name the instance: " + topic + "_1.FIELD)");
    if (h.size() == 1) return (fs::path(dir) / h[0]).string();
  }
  throw InputError(dir + ": no CSV of topic " + core::printable(topic) + " (looked for " + core::printable(tiers[0], 80) + ", " +
                   core::printable("*" + tiers[1], 80) + ", " + core::printable("*" + tiers[2], 80) + ")");
}

/// One topic of a directory log: its file and the columns wanted from it (the time first).
struct Topic {
  std::string file;
  std::vector<Wanted> wanted;
  Columns cols;
};

/// Per sample of the base topic, the row of every topic held at it (latest not after it); samples
/// before some topic's first row are dropped. Returns the kept base rows; rows[topic][kept].
std::vector<std::size_t> hold_rows(const std::map<std::string, Topic>& topics, const std::string& base,
                                   std::map<std::string, std::vector<std::size_t>>& rows) {
  const std::vector<double>& tb = topics.at(base).cols.values[0];
  std::vector<std::size_t> kept;
  std::map<std::string, long> at;
  for (const auto& [name, T] : topics) at[name] = -1, rows[name].clear();
  for (std::size_t k = 0; k < tb.size(); ++k) {
    bool started = true;
    for (const auto& [name, T] : topics) {
      const auto& tt = T.cols.values[0];
      long& p = at[name];
      while (p + 1 < static_cast<long>(tt.size()) && tt[static_cast<std::size_t>(p + 1)] <= tb[k]) ++p;
      started = started && p >= 0;
    }
    if (!started) continue;
    kept.push_back(k);
    for (const auto& [name, T] : topics) rows[name].push_back(static_cast<std::size_t>(at[name]));
  }
  return kept;
}

/// Read every topic a reference names; times must not decrease within a topic.
std::map<std::string, Topic> read_topics(const std::string& dir, const std::vector<ColumnRef>& refs,
                                         const std::vector<std::string>& purposes, const LogMap& map,
                                         std::vector<std::pair<std::string, std::size_t>>& slot) {
  const std::string time = map.time.column.empty() ? "timestamp" : map.time.column;
  std::map<std::string, Topic> topics;
  for (std::size_t i = 0; i < refs.size(); ++i) {
    Topic& T = topics[refs[i].topic];
    if (T.wanted.empty()) T.wanted.push_back({time, "the time"});
    slot.emplace_back(refs[i].topic, T.wanted.size());
    T.wanted.push_back({refs[i].column, purposes[i]});
  }
  for (auto& [name, T] : topics) {
    T.file = topic_file(dir, name);
    T.cols = read_columns(open_csv(T.file), T.wanted, map.where);
    const auto& tt = T.cols.values[0];
    for (std::size_t k = 1; k < tt.size(); ++k)
      if (tt[k] < tt[k - 1])
        throw InputError(T.file + ": line " + std::to_string(T.cols.lines[k]) + ": " + time + " = " + core::fmt_g(tt[k]) + " goes back in time");
  }
  return topics;
}

FlightLog load_topic_dir(const std::string& dir, const LogMap& map, const std::vector<std::string>& xs,
                         const std::vector<std::string>& us) {
  if (map.columns.empty() && !map.quaternion)
    throw InputError(dir + " is a directory, not a file; as a log (one CSV per topic, as pyulog's ulog2csv writes) it needs "
                           "--columns MAP.json naming a TOPIC.FIELD for every coordinate (docs/verify.md, \"Replaying a log\")");
  std::vector<Source> src = resolve_sources(map, xs, us, {});
  std::vector<ColumnRef> refs;
  std::vector<std::string> purposes;
  for (auto& s : src)
    if (s.euler < 0) s.ref = split_topic(s.ref, s.purpose, map.where), refs.push_back(s.ref), purposes.push_back(s.purpose);
  if (map.quaternion)
    for (std::size_t i = 0; i < 4; ++i)
      refs.push_back(split_topic(map.quaternion->wxyz[i], "quaternion", map.where)), purposes.push_back(std::string("quaternion ") + "wxyz"[i]);
  std::vector<std::pair<std::string, std::size_t>> slot;
  const std::map<std::string, Topic> topics = read_topics(dir, refs, purposes, map, slot);
  const std::string base = map.time_base.empty() ? src[xs.size()].ref.topic : map.time_base;  // default: where u comes from
  if (!topics.count(base)) throw InputError(map.where + ": time_base " + core::printable(base) + " is not a topic of the map");
  const Topic& B = topics.at(base);
  std::map<std::string, std::vector<std::size_t>> rows;
  const std::vector<std::size_t> kept = hold_rows(topics, base, rows);
  if (kept.empty()) throw InputError(dir + ": no sample of " + base + " comes after the first sample of every topic");
  FlightLog log;
  log.path = dir;
  log.t = sample_times(B.file, B.cols, seconds_per(map.time_unit, map.where) * map.time.scale, map.time.offset, kept);
  const std::size_t base_samples = B.cols.values[0].size();
  std::vector<std::vector<double>> aligned(refs.size());
  std::vector<const std::vector<double>*> cols;
  for (std::size_t i = 0; i < refs.size(); ++i) {
    const auto& [topic, c] = slot[i];
    for (std::size_t r : rows.at(topic)) aligned[i].push_back(topics.at(topic).cols.values[c][r]);
    cols.push_back(&aligned[i]);
  }
  assemble(log, src, cols, xs.size(), map);
  std::string names;
  for (const auto& [name, T] : topics) names += (names.empty() ? "" : ", ") + name;
  log.notes.push_back("merged " + std::to_string(topics.size()) + " topics (" + names + ") on the " + std::to_string(base_samples) +
                      " samples of " + base + ", each topic held at its latest sample not after them");
  if (kept.size() < base_samples)
    log.notes.push_back("dropped the first " + std::to_string(base_samples - kept.size()) + " samples of " + base +
                        ", before every topic had started");
  return log;
}

}  // namespace

FlightLog load_mapped_log(const std::string& path, const LogMap& map, const std::vector<std::string>& xs,
                          const std::vector<std::string>& us) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return load_topic_dir(path, map, xs, us);
  return load_one_csv(path, map, xs, us);
}

}  // namespace verify
