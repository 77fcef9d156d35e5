#include "core/json.hpp"

#include "core/errors.hpp"
#include "core/text.hpp"

namespace core {

nlohmann::json parse_json(const std::string& text, const std::string& source) {
  using json = nlohmann::json;
  const json::parser_callback_t guard = [&](int depth, json::parse_event_t event, json&) {
    if ((event == json::parse_event_t::object_start || event == json::parse_event_t::array_start) &&
        depth >= kMaxJsonDepth)
      throw InputError(source + ": nesting deeper than " + std::to_string(kMaxJsonDepth) + " levels");
    return true;
  };
  try {
    return json::parse(text, guard);
  } catch (const json::parse_error& e) {
    // nlohmann reports "... at line L, column C: ..." in e.what().
    throw InputError(source + ": malformed JSON: " + json_error_message(e.what()));
  } catch (const json::exception& e) {  // e.g. out_of_range 406 "number overflow parsing '1e999'"
    throw InputError(source + ": unusable JSON: " + json_error_message(e.what()));
  }
}

}  // namespace core
