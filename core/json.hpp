// core/json.hpp — the one JSON reader of the input files (scenarios, gains, objectives,
// baselines, campaigns): one policy for all of them.
//
// nlohmann's parser is iterative, but a parsed value is destroyed, copied and dumped (error
// messages echo it) recursively: a 200 KB file of 10⁵ nested brackets overflowed the stack. The
// reader refuses, while parsing and before any such value exists, nesting deeper than a limit,
// objects with more keys than a limit (ordered_json inserts by linear search: 10⁵ keys would take
// minutes) and duplicate keys (nlohmann would silently keep the last value).
#pragma once

#include <nlohmann/json.hpp>

#include <cstddef>
#include <string>

namespace core {

inline constexpr int kMaxJsonDepth = 64;  ///< the deepest input qsfv reads is 4 levels

/// What a reader accepts; errors echo at most `max_echo` characters of a token or key.
struct JsonLimits {
  std::size_t max_depth = kMaxJsonDepth;
  std::size_t max_object_keys = 100000;
  std::size_t max_echo = 60;
};

/// Parse `text`. Throws core::InputError naming `source`: "malformed JSON: … at line L, column C …",
/// "unusable JSON: …" (a number out of range), "nesting deeper than N levels",
/// "field 'PATH': duplicate key \"k\"" or "field 'PATH': more than N keys" (PATH: the enclosing keys;
/// "top level" for the document itself).
nlohmann::json parse_json(const std::string& text, const std::string& source, const JsonLimits& limits = {});
/// The same, keeping the file's key order.
nlohmann::ordered_json parse_ordered_json(const std::string& text, const std::string& source,
                                          const JsonLimits& limits = {});

}  // namespace core
