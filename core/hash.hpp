// core/hash.hpp — a stable 64-bit FNV-1a hash, printed as 16 hex digits: identifies the
// configuration that produced a result file (same input text → same hash on every machine).
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

namespace core {

inline std::string fnv1a64_hex(std::string_view text) {
  std::uint64_t h = 1469598103934665603ULL;
  for (const unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

}  // namespace core
