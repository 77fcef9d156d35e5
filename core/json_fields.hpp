// core/json_fields.hpp — typed access to the fields of a parsed input file (scenario, gains,
// gain_opt objective, campaign spec), with one message format for every error:
//
//   SOURCE: field 'PATH': WHAT          e.g.  camp.json: field 'vary.plant.L.std': must be >= 0, got -1
//
// PATH is the chain of keys and indices ("reference[1].sinusoids[0].omega"); a value echoed in a
// message is bounded (strings quoted and cut after 40 characters, containers named by type), so
// a hostile file cannot make a message huge or put control characters on the terminal. Parsing
// itself (depth, key count, duplicate keys) is core/json.hpp's; core::field_where (core/text.hpp)
// gives the same "SOURCE: field 'PATH'" to the checks after parsing.
#pragma once

#include "core/errors.hpp"
#include "core/text.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <complex>
#include <initializer_list>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace core {

/// Json: nlohmann::json or nlohmann::ordered_json (a campaign's grid follows the file's key order).
template <class Json>
class JsonFields {
 public:
  static constexpr std::size_t kEchoChars = 40;

  explicit JsonFields(std::string source) : source_(std::move(source)) {}

  /// field_where(source, path): also the `where` of the checks that throw their own messages.
  std::string where(const std::string& path) const { return field_where(source_, path); }
  [[noreturn]] void fail(const std::string& path, const std::string& what) const {
    throw InputError(where(path) + ": " + what);
  }

  /// A string for a message: JSON-quoted and escaped, cut after 40 characters.
  static std::string quote(std::string_view s) {
    const std::string head(s.substr(0, kEchoChars));
    // replace: a cut inside a UTF-8 sequence becomes U+FFFD instead of an exception.
    std::string out = Json(head).dump(-1, ' ', false, Json::error_handler_t::replace);
    if (s.size() > kEchoChars) out += "...";
    return out;
  }
  /// A value for a message; containers by type only (dumping one could be huge).
  static std::string echo(const Json& j) {
    if (j.is_string()) return quote(j.template get_ref<const std::string&>());
    if (j.is_primitive()) return j.dump();
    return std::string("an ") + j.type_name();
  }
  static std::string join(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }
  static const Json* find(const Json& obj, const char* key) {
    const auto it = obj.find(key);
    return it == obj.end() ? nullptr : &*it;
  }

  const Json& object(const Json& j, const std::string& path) const {
    if (!j.is_object()) fail(path, "expected an object, got " + echo(j));
    return j;
  }
  const Json& array(const Json& j, const std::string& path) const {
    if (!j.is_array()) fail(path, "expected an array, got " + echo(j));
    return j;
  }
  const Json& required(const Json& obj, const char* key, const std::string& path) const {
    const Json* j = find(obj, key);
    if (!j) fail(join(path, key), "missing");
    return *j;
  }
  /// Unknown keys are errors: a typo ("stdd") must not silently fall back to a default.
  /// `kind` qualifies the message: "unknown field for a normal distribution (known: …)".
  void known_keys(const Json& obj, const std::string& path, std::initializer_list<const char*> known,
                  const std::string& kind = "") const {
    known_keys<std::initializer_list<const char*>>(obj, path, known, kind);
  }
  /// The same for a list of names (e.g. a std::vector<std::string>).
  template <class Names>
  void known_keys(const Json& obj, const std::string& path, const Names& known, const std::string& kind = "") const {
    for (auto it = obj.begin(); it != obj.end(); ++it) {
      bool ok = false;
      std::string list;
      for (const auto& k : known) {
        ok = ok || it.key() == k;
        list += list.empty() ? "" : ", ";
        list += k;
      }
      if (!ok) fail(join(path, it.key()), "unknown field" + kind + " (known: " + list + ")");
    }
  }

  double number(const Json& j, const std::string& path) const {
    if (!j.is_number()) fail(path, "expected a number, got " + echo(j));
    const double v = j.template get<double>();
    if (!std::isfinite(v)) fail(path, "must be finite, got " + echo(j));
    return v;
  }
  double positive(const Json& j, const std::string& path) const {
    const double v = number(j, path);
    if (!(v > 0)) fail(path, "must be positive, got " + echo(j));
    return v;
  }
  double nonnegative(const Json& j, const std::string& path) const {
    const double v = number(j, path);
    if (v < 0) fail(path, "must not be negative, got " + echo(j));
    return v;
  }
  std::string string(const Json& j, const std::string& path) const {
    if (!j.is_string()) fail(path, "expected a string, got " + echo(j));
    return j.template get<std::string>();
  }
  std::vector<double> numbers(const Json& j, const std::string& path) const {
    array(j, path);
    std::vector<double> v;
    v.reserve(j.size());
    for (std::size_t i = 0; i < j.size(); ++i) v.push_back(number(j[i], indexed(path, i)));
    return v;
  }
  /// [lo, hi] with lo ≤ hi (and 0 < lo when `positive`).
  std::pair<double, double> range(const Json& j, const std::string& path, bool positive) const {
    if (!j.is_array() || j.size() != 2) fail(path, "expected [lo, hi], got " + echo(j));
    const double lo = number(j[0], indexed(path, 0)), hi = number(j[1], indexed(path, 1));
    if (positive && !(lo > 0)) fail(path, "bounds must be positive, got [" + fmt_g(lo) + ", " + fmt_g(hi) + "]");
    if (!(hi >= lo)) fail(path, "need lo <= hi, got [" + fmt_g(lo) + ", " + fmt_g(hi) + "]");
    return {lo, hi};
  }
  /// A pole: a number (real) or [re, im].
  std::complex<double> pole(const Json& j, const std::string& path) const {
    if (j.is_number()) return {number(j, path), 0.0};
    if (j.is_array() && j.size() == 2) return {number(j[0], indexed(path, 0)), number(j[1], indexed(path, 1))};
    fail(path, "a pole is a number or a pair [re, im], got " + echo(j));
  }

 private:
  std::string source_;
};

}  // namespace core
