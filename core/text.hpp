// core/text.hpp — text from the user, made safe to echo in a message.
#pragma once

#include <cstdio>
#include <string>
#include <string_view>
#include <vector>
#include <cmath>

namespace core {

/// `text` single-quoted for a message: control characters (ESC, BEL, NUL, …) and DEL as \xHH, so
/// nothing from an input file reaches the terminal as a control sequence, and cut after
/// `max_chars` bytes with "…" (a 10 MB token gives a short message).
inline std::string printable(std::string_view text, std::size_t max_chars = 40) {
  std::string out = "'";
  for (std::size_t i = 0; i < text.size() && i < max_chars; ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c < 0x20 || c == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      out += buf;
    } else {
      out += static_cast<char>(c);
    }
  }
  out += text.size() > max_chars ? "…'" : "'";
  return out;
}

/// "SOURCE: field 'PATH'", or "SOURCE: top level" for the empty path: where an error in an input
/// file is, in one format for the parsers (core/json_fields.hpp) and the checks after parsing
/// (poles against the chain orders, x0 against the chart).
inline std::string field_where(const std::string& source, const std::string& path) {
  return source + (path.empty() ? std::string(": top level") : ": field " + printable(path, 80));
}

/// "PATH[i]".
inline std::string indexed(const std::string& path, std::size_t i) {
  std::string p = path;
  p += '[';
  p += std::to_string(i);
  p += ']';
  return p;
}

/// nlohmann's parse message ("… at line L, column C: …; last read: 'TOKEN'") with the token cut
/// after `max_token` bytes, the whole after 400, and every byte outside printable ASCII as '?':
/// the token can be most of a 10 MB file, and it may hold control characters.
inline std::string json_error_message(const std::string& what, std::size_t max_token = 60) {
  std::string m;  // every single-quoted token ("last read: '…'", "parsing '…'") cut after max_token
  bool quoted = false;
  std::size_t run = 0;
  for (std::size_t i = 0; i < what.size() && m.size() < 400; ++i) {
    const char c = what[i];
    if (c == '\'') {
      quoted = !quoted, run = 0;
    } else if (quoted && ++run > max_token) {
      if (run == max_token + 1) m += "...";
      continue;
    }
    m += c;
  }
  if (m.size() >= 400) m += "...";
  for (char& c : m)
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) c = '?';
  return m;
}

/// v with `digits` significant digits (printf %g); "nan", "inf", "-inf" spelled out. The one
/// number formatter of messages, tables and figure labels.
inline std::string fmt_g(double v, int digits = 6) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

/// The strings of `v` with `sep` between them.
inline std::string join(const std::vector<std::string>& v, std::string_view sep = ", ") {
  std::string s;
  for (const auto& x : v) {
    if (!s.empty()) s += sep;
    s += x;
  }
  return s;
}

}  // namespace core
