// core/json.hpp — the one JSON reader of the input files (scenarios, gains, objectives, baselines).
//
// nlohmann's parser is iterative, but a parsed value is destroyed, copied and dumped (error
// messages echo it) recursively: a 200 KB file of 10⁵ nested brackets overflowed the stack. The
// reader refuses nesting deeper than kMaxJsonDepth while parsing, before any such value exists
// (the campaign parser has the same guard, with its key checks, in verify/campaign/campaign_spec.cpp).
#pragma once

#include <nlohmann/json.hpp>

#include <string>

namespace core {

inline constexpr int kMaxJsonDepth = 64;  ///< the deepest input qsfv reads is 4 levels

/// Parse `text`. Throws core::InputError naming `source`: "malformed JSON: … at line L, column C …",
/// "unusable JSON: …" (a number out of range) or "nesting deeper than 64 levels".
nlohmann::json parse_json(const std::string& text, const std::string& source);

}  // namespace core
