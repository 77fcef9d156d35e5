// tests/json_fields_test.cpp — the one field layer of every JSON input (core/json_fields.hpp):
// its message format "SOURCE: field 'PATH': WHAT", bounded echoes, unknown keys, typed reads.
#include "core/json_fields.hpp"

#include <gtest/gtest.h>

#include <string>

namespace {

using nlohmann::json;
using Fields = core::JsonFields<json>;

template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(JsonFields, MessagesNameTheSourceAndTheFieldPath) {
  const Fields F("s.json");
  EXPECT_EQ(error_of([&] { F.fail("reference[1].sinusoids[0].omega", "missing"); }),
            "s.json: field 'reference[1].sinusoids[0].omega': missing");
  EXPECT_EQ(error_of([&] { F.fail("", "expected an object, got an array"); }),
            "s.json: top level: expected an object, got an array");
  EXPECT_EQ(error_of([&] { F.object(json::array(), ""); }), "s.json: top level: expected an object, got an array");
  EXPECT_EQ(F.where("x0"), "s.json: field 'x0'");
  EXPECT_EQ(core::field_where("g.json", core::indexed("poles", 3)), "g.json: field 'poles[3]'");
}

TEST(JsonFields, EchoesAreBounded) {
  EXPECT_EQ(Fields::echo(json(1.5)), "1.5");
  EXPECT_EQ(Fields::echo(json(nullptr)), "null");
  EXPECT_EQ(Fields::echo(json("fast")), "\"fast\"");
  EXPECT_EQ(Fields::echo(json(std::string(100, 'a'))), "\"" + std::string(40, 'a') + "\"...");
  EXPECT_EQ(Fields::echo(json::array({1, 2, 3})), "an array");
  EXPECT_EQ(Fields::echo(json::object()), "an object");
  EXPECT_EQ(Fields::echo(json("\x1b[31mred")), "\"\\u001b[31mred\"");  // no escape sequence reaches a terminal
  // A path with control characters or of any length is printable and cut.
  const Fields F("s.json");
  EXPECT_EQ(error_of([&] { F.fail("\x1b[2J", "unknown field"); }), "s.json: field '\\x1b[2J': unknown field");
  EXPECT_EQ(error_of([&] { F.fail(std::string(500, 'k'), "x"); }).size(),
            std::string("s.json: field '").size() + 80 + std::string("…': x").size());
}

TEST(JsonFields, TypedReadsRefuseWhatTheyCannotUse) {
  const Fields F("f.json");
  EXPECT_EQ(F.number(json(2.5), "a"), 2.5);
  EXPECT_EQ(error_of([&] { F.number(json("2"), "a"); }), "f.json: field 'a': expected a number, got \"2\"");
  EXPECT_EQ(error_of([&] { F.positive(json(0), "duration"); }), "f.json: field 'duration': must be positive, got 0");
  EXPECT_EQ(error_of([&] { F.nonnegative(json(-1), "w"); }), "f.json: field 'w': must not be negative, got -1");
  EXPECT_EQ(error_of([&] { F.string(json(3), "model"); }), "f.json: field 'model': expected a string, got 3");
  EXPECT_EQ(error_of([&] { F.numbers(json::array({0.5, "a"}), "x0"); }), "f.json: field 'x0[1]': expected a number, got \"a\"");
  EXPECT_EQ(error_of([&] { F.required(json::object(), "poles", "chains"); }), "f.json: field 'chains.poles': missing");
  EXPECT_EQ(error_of([&] { F.range(json::array({2, 1}), "lambda", true); }), "f.json: field 'lambda': need lo <= hi, got [2, 1]");
  EXPECT_EQ(error_of([&] { F.range(json::array({0, 1}), "lambda", true); }),
            "f.json: field 'lambda': bounds must be positive, got [0, 1]");
  EXPECT_EQ(F.pole(json::array({-1, 2}), "p"), std::complex<double>(-1, 2));
  EXPECT_EQ(error_of([&] { F.pole(json::array({-1, 2, 3}), "p"); }),
            "f.json: field 'p': a pole is a number or a pair [re, im], got an array");
}

TEST(JsonFields, UnknownKeysAreErrorsThatListTheKnownOnes) {
  const Fields F("c.json");
  const json ok = {{"rate", 100}, {"delay", 1}};
  EXPECT_EQ(error_of([&] { F.known_keys(ok, "control", {"rate", "delay"}); }), "no error");
  EXPECT_EQ(error_of([&] { F.known_keys(json{{"rte", 100}}, "control", {"rate", "delay"}); }),
            "c.json: field 'control.rte': unknown field (known: rate, delay)");
  EXPECT_EQ(error_of([&] { F.known_keys(json{{"stdd", 1}}, "vary.L", {"dist", "std"}, " for a normal distribution"); }),
            "c.json: field 'vary.L.stdd': unknown field for a normal distribution (known: dist, std)");
  // ordered_json (campaigns keep the file's key order): the same layer, the same messages.
  const core::JsonFields<nlohmann::ordered_json> O("c.json");
  EXPECT_EQ(error_of([&] { O.known_keys(nlohmann::ordered_json{{"sede", 3}}, "", {"seed"}); }),
            "c.json: field 'sede': unknown field (known: seed)");
}

}  // namespace
