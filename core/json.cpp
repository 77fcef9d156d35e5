#include "core/json.hpp"

#include "core/errors.hpp"
#include "core/text.hpp"

#include <set>
#include <string_view>
#include <vector>

namespace core {

namespace {

/// A key for a message: quoted, escaped, cut to `max` characters (a hostile file cannot make a
/// message huge or put control characters on the terminal).
std::string quote_key(std::string_view s, std::size_t max) {
  // replace: a cut inside a UTF-8 sequence becomes U+FFFD instead of an exception.
  std::string out = nlohmann::json(std::string(s.substr(0, max))).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  if (s.size() > max) out += "...";
  return out;
}

/// The parser callback: nesting depth, keys per object and duplicate keys, checked as they are read.
template <typename Json>
class KeyGuard {
 public:
  KeyGuard(const std::string& source, const JsonLimits& limits) : source_(source), limits_(limits) {}

  bool operator()(typename Json::parse_event_t event, const Json& parsed) {
    using E = typename Json::parse_event_t;
    switch (event) {
      case E::object_start:
      case E::array_start:
        if (frames_.size() >= limits_.max_depth)
          throw InputError(source_ + ": nesting deeper than " + std::to_string(limits_.max_depth) + " levels");
        frames_.push_back({});
        break;
      case E::object_end:
      case E::array_end:
        frames_.pop_back();
        break;
      case E::key:
        add_key(parsed.template get_ref<const std::string&>());
        break;
      case E::value:
        break;
    }
    return true;
  }

 private:
  struct Frame {
    std::set<std::string> keys;
    std::string last;
  };

  void add_key(const std::string& key) {
    Frame& f = frames_.back();
    if (f.keys.size() >= limits_.max_object_keys)
      throw InputError(source_ + ": " + where() + ": more than " + std::to_string(limits_.max_object_keys) + " keys");
    if (!f.keys.insert(key).second)
      throw InputError(source_ + ": " + where() + ": duplicate key " + quote_key(key, limits_.max_echo));
    f.last = key;
  }

  /// The dotted path of the innermost open object (its enclosing keys, at most 4).
  std::string where() const {
    std::string path;
    for (std::size_t k = 0; k + 1 < frames_.size() && k < 4; ++k) {
      if (frames_[k].last.empty()) continue;
      path += (path.empty() ? "" : ".") + frames_[k].last.substr(0, limits_.max_echo);
    }
    return path.empty() ? std::string("top level") : "field " + printable(path, 80);
  }

  const std::string& source_;
  const JsonLimits& limits_;
  std::vector<Frame> frames_;
};

template <typename Json>
Json parse_guarded(const std::string& text, const std::string& source, const JsonLimits& limits) {
  KeyGuard<Json> guard(source, limits);
  try {
    return Json::parse(text, [&guard](int, typename Json::parse_event_t e, Json& parsed) { return guard(e, parsed); });
  } catch (const typename Json::parse_error& e) {
    // nlohmann reports "... at line L, column C: ..." in e.what().
    throw InputError(source + ": malformed JSON: " + json_error_message(e.what(), limits.max_echo));
  } catch (const typename Json::exception& e) {  // e.g. out_of_range 406 "number overflow parsing '1e999'"
    throw InputError(source + ": unusable JSON: " + json_error_message(e.what(), limits.max_echo));
  }
}

}  // namespace

nlohmann::json parse_json(const std::string& text, const std::string& source, const JsonLimits& limits) {
  return parse_guarded<nlohmann::json>(text, source, limits);
}

nlohmann::ordered_json parse_ordered_json(const std::string& text, const std::string& source, const JsonLimits& limits) {
  return parse_guarded<nlohmann::ordered_json>(text, source, limits);
}

}  // namespace core
