#include "domain/space.hpp"

#include <cmath>
#include <cstdlib>

namespace domain {

double parse_number(const std::string& text, const std::string& where) {
  if (text.empty()) throw InputError(where + ": empty value, expected a number");
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size() || !std::isfinite(v))
    throw InputError(where + ": '" + text + "' is not a finite number");
  return v;
}

Range parse_range(const std::string& text, const std::string& where) {
  // Split at the ':' that separates two numbers (a leading '-' belongs to a number).
  const auto colon = text.find(':');
  if (colon == std::string::npos) throw InputError(where + ": '" + text + "': expected LO:HI");
  Range r;
  r.lo = parse_number(text.substr(0, colon), where + " (LO)");
  r.hi = parse_number(text.substr(colon + 1), where + " (HI)");
  if (!(r.lo < r.hi))
    throw InputError(where + ": '" + text + "' is an empty range (need LO < HI)");
  return r;
}

std::pair<std::string, double> parse_assignment(const std::string& text, const std::string& where) {
  const auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0) throw InputError(where + ": '" + text + "': expected NAME=VALUE");
  return {text.substr(0, eq), parse_number(text.substr(eq + 1), where + " '" + text + "'")};
}

std::pair<std::string, Range> parse_box_entry(const std::string& text, const std::string& where) {
  const auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0) throw InputError(where + ": '" + text + "': expected NAME=LO:HI");
  const std::string name = text.substr(0, eq);
  return {name, parse_range(text.substr(eq + 1), where + " " + name)};
}

}  // namespace domain
