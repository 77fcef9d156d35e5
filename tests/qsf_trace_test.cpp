// The recording tape (qsf/trace.hpp) against its defining property: a recorded program rounds bit for
// bit like the double code it was recorded from. An interpreter of the tape's nodes (independent of
// the emitted C) runs the program on 10⁴ random operands of both signs over 600 decades.
//   RewritesRoundLikeTheDoubleCode  each exact rewrite (x + (−b) = x − b, (−a)(−b) = ab, −(d z) = (−d) z,
//                                   power-of-two factors merged, x/2^k = x·2^−k) keeps the bits and
//                                   records the operations counted; (3a)/3 and (3a)·(1/3) are left
//                                   alone — a rewrite to a would change the bits (shown)
//   EmittedOrderIsValidAndLongestChainFirst  operands before use; of two independent chains the longer
//                                   one's first operation comes first (the latency-first schedule)
#include "qsf/trace.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <functional>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace {

using qsf::trace::Node;
using qsf::trace::Op;
using qsf::trace::Sym;
using qsf::trace::Tape;

/// The value of `ref` on inputs `in` (nodes in tape order: operands precede users).
double interpret(const Tape& t, int ref, const std::vector<double>& in) {
  if (ref < 0) return t.constant_value(ref);
  std::vector<double> v(t.nodes().size());
  for (std::size_t i = 0; i <= static_cast<std::size_t>(ref); ++i) {
    const Node& n = t.nodes()[i];
    auto at = [&](int r) { return r < 0 ? t.constant_value(r) : v[static_cast<std::size_t>(r)]; };
    switch (n.op) {
      case Op::input: v[i] = in[static_cast<std::size_t>(n.a)]; break;
      case Op::add: v[i] = at(n.a) + at(n.b); break;
      case Op::sub: v[i] = at(n.a) - at(n.b); break;
      case Op::mul: v[i] = at(n.a) * at(n.b); break;
      case Op::div: v[i] = at(n.a) / at(n.b); break;
      case Op::neg: v[i] = -at(n.a); break;
      default: ADD_FAILURE() << "unexpected op"; break;
    }
  }
  return v[static_cast<std::size_t>(ref)];
}

/// The operations (non-input nodes) the result depends on.
int operations(const Tape& t, int ref) {
  std::set<int> seen;
  std::function<void(int)> visit = [&](int r) {
    if (r < 0 || !seen.insert(r).second) return;
    const Node& n = t.nodes()[static_cast<std::size_t>(r)];
    if (n.op == Op::input) return;
    visit(n.a);
    if (n.op != Op::neg) visit(n.b);
  };
  visit(ref);
  int ops = 0;
  for (int r : seen) ops += t.nodes()[static_cast<std::size_t>(r)].op != Op::input;
  return ops;
}

struct Case {
  const char* name;
  std::function<Sym(Sym, Sym)> sym;
  std::function<double(double, double)> dbl;
  int ops;  // operations recorded
};

/// Random operands: sign ±, exponent uniform over 10^−300 … 10^300 (no subnormals: a power-of-two
/// scaling is exact only above them).
double operand(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> e(-300, 300), m(1, 10);
  std::bernoulli_distribution neg(0.5);
  return (neg(rng) ? -1 : 1) * m(rng) * std::pow(10.0, e(rng));
}

/// Bits differing between the recorded program and the double code over 10⁴ operand pairs.
int differing(const Case& c, std::mt19937_64& rng, int* ops) {
  Tape t;
  qsf::trace::Recording rec(t);
  const Sym out = c.sym(Sym::input(0, 1.5), Sym::input(1, -2.5));
  *ops = operations(t, out.ref);
  int diff = 0;
  for (int k = 0; k < 10000; ++k) {
    const double a = operand(rng), b = operand(rng);
    const double want = c.dbl(a, b), got = interpret(t, out.ref, {a, b});
    if (std::isfinite(want) && std::bit_cast<std::uint64_t>(want) != std::bit_cast<std::uint64_t>(got)) ++diff;
  }
  return diff;
}

TEST(QsfTrace, RewritesRoundLikeTheDoubleCode) {
  const std::vector<Case> cases = {
      {"a + (-b)", [](Sym a, Sym b) { return a + (-b); }, [](double a, double b) { return a + (-b); }, 1},
      {"(-a) + b", [](Sym a, Sym b) { return (-a) + b; }, [](double a, double b) { return (-a) + b; }, 1},
      {"a - (-b)", [](Sym a, Sym b) { return a - (-b); }, [](double a, double b) { return a - (-b); }, 1},
      {"(-a) * (-b)", [](Sym a, Sym b) { return (-a) * (-b); }, [](double a, double b) { return (-a) * (-b); }, 1},
      {"(-a) * 3", [](Sym a, Sym) { return (-a) * 3.0; }, [](double a, double) { return (-a) * 3.0; }, 1},
      {"-(3 a)", [](Sym a, Sym) { return -(3.0 * a); }, [](double a, double) { return -(3.0 * a); }, 1},
      {"2 (0.5 a)", [](Sym a, Sym) { return 2.0 * (0.5 * a); }, [](double a, double) { return 2.0 * (0.5 * a); }, 0},
      {"(a 0.25) 3", [](Sym a, Sym) { return (a * 0.25) * 3.0; }, [](double a, double) { return (a * 0.25) * 3.0; }, 1},
      {"(a 3) 0.5", [](Sym a, Sym) { return (a * 3.0) * 0.5; }, [](double a, double) { return (a * 3.0) * 0.5; }, 1},
      {"a / 4", [](Sym a, Sym) { return a / 4.0; }, [](double a, double) { return a / 4.0; }, 1},
      {"(a / 4) * (-8)", [](Sym a, Sym) { return (a / 4.0) * -8.0; }, [](double a, double) { return (a / 4.0) * -8.0; }, 1},
      {"(3 a) / 3", [](Sym a, Sym) { return (3.0 * a) / 3.0; }, [](double a, double) { return (3.0 * a) / 3.0; }, 2},
      {"(3 a) (1/3)", [](Sym a, Sym) { return (3.0 * a) * (1.0 / 3.0); }, [](double a, double) { return (3.0 * a) * (1.0 / 3.0); }, 2},
  };
  std::mt19937_64 rng(7);
  for (const Case& c : cases) {
    int ops = -1;
    EXPECT_EQ(differing(c, rng, &ops), 0) << c.name;
    EXPECT_EQ(ops, c.ops) << c.name;
  }
  // Why (3a)/3 and (3a)(1/3) stay: folded to a, they would round differently from the double code.
  int changed = 0;
  for (int k = 0; k < 10000; ++k) {
    const double a = operand(rng);
    changed += (3.0 * a) * (1.0 / 3.0) != a;
  }
  std::printf("(3a)(1/3) != a for %d of 10000 operands\n", changed);
  EXPECT_GT(changed, 1000);
}

TEST(QsfTrace, EmittedOrderIsValidAndLongestChainFirst) {
  Tape t;
  std::vector<Sym> out;
  {
    qsf::trace::Recording rec(t);
    const Sym a = Sym::input(0, 0.3), b = Sym::input(1, 0.7);
    Sym shortc = (a - b) * b;  // recorded first, 2 operations
    Sym longc = b;
    for (int k = 0; k < 12; ++k) longc = longc * a + Sym(1.0 + k);  // 24 operations
    out = {shortc, longc};
  }
  const qsf::trace::Emitted e = qsf::trace::emit_c_function(t, out, "f");
  std::istringstream lines(e.code);
  std::set<std::string> defined;
  std::vector<std::string> order;
  for (std::string line; std::getline(lines, line);) {
    const auto eq = line.find(" = ");
    if (line.rfind("  const double t", 0) != 0 || eq == std::string::npos) continue;
    const std::string name = line.substr(15, eq - 15), rhs = line.substr(eq + 3, line.size() - eq - 4);  // without ';' 
    for (std::size_t p = rhs.find('t'); p != std::string::npos; p = rhs.find('t', p + 1)) {
      std::size_t q = p + 1;
      while (q < rhs.size() && std::isdigit(static_cast<unsigned char>(rhs[q]))) ++q;
      if (q > p + 1) {
        EXPECT_TRUE(defined.count(rhs.substr(p, q - p))) << rhs.substr(p, q - p) << " used before it is defined";
      }
    }
    defined.insert(name);
    order.push_back(rhs);
  }
  ASSERT_EQ(e.operations, 26);
  // Tape order would emit the short chain first; the schedule starts the long one (b * a, right
  // after the two input loads) and puts the short chain's subtraction after it.
  ASSERT_GE(order.size(), 3u);
  EXPECT_EQ(order[2], "t1 * t0");
  std::size_t sub = 0;
  while (sub < order.size() && order[sub].find(" - ") == std::string::npos) ++sub;
  EXPECT_GT(sub, 2u);
  EXPECT_LT(sub, order.size());
}

}  // namespace
