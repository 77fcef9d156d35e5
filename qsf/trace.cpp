#include "qsf/trace.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <initializer_list>
#include <set>
#include <string_view>
#include <stdexcept>

namespace qsf::trace {

namespace {

std::uint64_t bits_of(double v) {
  std::uint64_t b = 0;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

/// CSE key: op and both operand refs (commutative operands ordered).
std::uint64_t key_of(Op op, int a, int b) {
  if ((op == Op::add || op == Op::mul) && b < a) std::swap(a, b);
  const auto ua = static_cast<std::uint64_t>(static_cast<std::uint32_t>(a)) & 0x0fffffffULL;
  const auto ub = static_cast<std::uint64_t>(static_cast<std::uint32_t>(b)) & 0x0fffffffULL;
  const std::uint64_t sa = a < 0 ? 1 : 0, sb = b < 0 ? 1 : 0;
  return (static_cast<std::uint64_t>(op) << 58) | (sa << 57) | (sb << 56) | (ua << 28) | ub;
}

bool is_unary(Op op) {
  return op == Op::neg || op == Op::sin || op == Op::cos || op == Op::sqrt || op == Op::exp || op == Op::log;
}

}  // namespace

Tape*& Tape::active() {
  thread_local Tape* tape = nullptr;
  return tape;
}

int Tape::input(int index) {
  nodes_.push_back({Op::input, index, 0});
  return static_cast<int>(nodes_.size()) - 1;
}

int Tape::constant(double v) {
  if (v == 0.0) v = 0.0;  // −0 and +0 are one constant
  const std::uint64_t b = bits_of(v);
  auto it = const_index_.find(b);
  if (it != const_index_.end()) return it->second;
  constants_.push_back(v);
  const int ref = -static_cast<int>(constants_.size());
  const_index_.emplace(b, ref);
  return ref;
}

int Tape::record(Op op, int a, int b) {
  if (nodes_.size() >= (1u << 27)) throw std::length_error("qsf::trace: program too large to record");
  if (is_unary(op)) b = 0;
  const std::uint64_t k = key_of(op, a, b);
  auto it = cse_.find(k);
  if (it != cse_.end()) return it->second;
  nodes_.push_back({op, a, b});
  const int ref = static_cast<int>(nodes_.size()) - 1;
  cse_.emplace(k, ref);
  return ref;
}

// ---- operations with constant folding ---------------------------------------------------

namespace {

Tape& tape() { return *Tape::active(); }
Sym konst(double v) { return Sym(v); }
bool is(const Sym& x, double c) { return x.is_constant() && x.v == c; }

const Node* node_of(const Sym& x) { return x.is_constant() ? nullptr : &tape().nodes()[static_cast<std::size_t>(x.ref)]; }
/// x = −b recorded as a negation: b (its value is −x.v exactly).
bool negation_of(const Sym& x, Sym* b) {
  const Node* n = node_of(x);
  if (!n || n->op != Op::neg) return false;
  *b = Sym(-x.v, n->a);
  return true;
}
/// A power of two (scaling by it is exact in binary floating point, barring over- and underflow).
bool power_of_two(double c) {
  int e = 0;
  return std::isfinite(c) && c != 0.0 && std::abs(std::frexp(c, &e)) == 0.5;
}
/// x = z · d recorded with a constant factor d: z's ref and d.
bool scaled(const Sym& x, int* z, double* d) {
  const Node* n = node_of(x);
  if (!n || n->op != Op::mul) return false;
  if (n->a < 0) *z = n->b, *d = tape().constant_value(n->a);
  else if (n->b < 0) *z = n->a, *d = tape().constant_value(n->b);
  else return false;
  return true;
}
Sym record(Op op, double value, const Sym& x, const Sym& y) { return {value, tape().record(op, x.ref, y.ref)}; }

}  // namespace

// Besides folding constants, the operators rewrite by identities that hold bit for bit in IEEE
// arithmetic (round to nearest is symmetric in sign, a power-of-two factor is exact), so that the
// program rounds exactly as the double code it was recorded from but runs fewer operations, with
// fewer of them in its longest dependency chain:
//   x + (−b) = x − b,  (−a) + y = y − a,  x − (−b) = x + b,  (−a)·(−b) = a·b,  (−a)·c = a·(−c),
//   (−a)·y = −(a·y),
//   −(d·z) = (−d)·z,  (z·d)·c = z·(d c) when c or d is a power of two,  x / 2^k = x · 2^−k.
// Only the sign of an exact zero can differ, and only where it never reaches a division or a result.
Sym operator+(const Sym& x, const Sym& y) {
  if (x.is_constant() && y.is_constant()) return konst(x.v + y.v);
  if (is(x, 0.0)) return y;
  if (is(y, 0.0)) return x;
  Sym b;
  if (negation_of(y, &b)) return Sym(x.v + y.v, (x - b).ref);
  if (negation_of(x, &b)) return Sym(x.v + y.v, (y - b).ref);
  return record(Op::add, x.v + y.v, x, y);
}

Sym operator-(const Sym& x, const Sym& y) {
  if (x.is_constant() && y.is_constant()) return konst(x.v - y.v);
  if (is(y, 0.0)) return x;
  if (is(x, 0.0)) return -y;
  if (x.ref == y.ref) return konst(0.0);
  Sym b;
  if (negation_of(y, &b)) return Sym(x.v - y.v, (x + b).ref);
  return record(Op::sub, x.v - y.v, x, y);
}

Sym operator*(const Sym& x, const Sym& y) {
  if (x.is_constant() && y.is_constant()) return konst(x.v * y.v);
  if (is(x, 0.0) || is(y, 0.0)) return konst(0.0);
  if (is(x, 1.0)) return y;
  if (is(y, 1.0)) return x;
  if (is(x, -1.0)) return -y;
  if (is(y, -1.0)) return -x;
  if (!x.is_constant() && y.is_constant()) return y * x;  // the constant first: one form per product
  const double v = x.v * y.v;
  Sym a, b;
  const bool neg_x = negation_of(x, &a), neg_y = negation_of(y, &b);
  if (neg_x && neg_y) return Sym(v, (a * b).ref);
  if (neg_y) return Sym(v, (x.is_constant() ? konst(-x.v) * b : -(x * b)).ref);
  if (neg_x) return Sym(v, (-(a * y)).ref);  // the sign outside, where a sum or a factor absorbs it
  int z = 0;
  double d = 0.0;
  if (x.is_constant() && scaled(y, &z, &d) && (power_of_two(x.v) || power_of_two(d))) {
    const double cd = x.v * d;  // exact
    if (cd == 1.0) return Sym(v, z);
    return {v, tape().record(Op::mul, konst(cd).ref, z)};
  }
  return record(Op::mul, v, x, y);
}

Sym operator/(const Sym& x, const Sym& y) {
  if (x.is_constant() && y.is_constant()) return konst(x.v / y.v);
  if (is(x, 0.0) && !is(y, 0.0)) return konst(0.0);
  if (is(y, 1.0)) return x;
  if (y.is_constant() && power_of_two(y.v) && power_of_two(1.0 / y.v)) return Sym(x.v / y.v, (konst(1.0 / y.v) * x).ref);
  return record(Op::div, x.v / y.v, x, y);
}

Sym operator-(const Sym& x) {
  if (x.is_constant()) return konst(-x.v);
  Sym b;
  if (negation_of(x, &b)) return b;
  int z = 0;
  double d = 0.0;
  if (scaled(x, &z, &d)) return {-x.v, tape().record(Op::mul, konst(-d).ref, z)};  // −(d·z) = (−d)·z
  return {-x.v, tape().record(Op::neg, x.ref)};
}

Sym& Sym::operator+=(const Sym& o) { return *this = *this + o; }
Sym& Sym::operator-=(const Sym& o) { return *this = *this - o; }
Sym& Sym::operator*=(const Sym& o) { return *this = *this * o; }
Sym& Sym::operator/=(const Sym& o) { return *this = *this / o; }

#define QSF_SYM_UNARY(fn)                                          \
  Sym fn(const Sym& x) {                                           \
    if (x.is_constant()) return konst(std::fn(x.v));               \
    return {std::fn(x.v), tape().record(Op::fn, x.ref)};           \
  }
QSF_SYM_UNARY(sin)
QSF_SYM_UNARY(cos)
QSF_SYM_UNARY(sqrt)
QSF_SYM_UNARY(exp)
QSF_SYM_UNARY(log)
#undef QSF_SYM_UNARY

Sym atan2(const Sym& y, const Sym& x) {
  if (x.is_constant() && y.is_constant()) return konst(std::atan2(y.v, x.v));
  return {std::atan2(y.v, x.v), tape().record(Op::atan2, y.ref, x.ref)};
}

// ---- emission ------------------------------------------------------------------------------

namespace {

/// Concatenation by append: GCC 12 at -O3 warns (-Wrestrict, a false positive) on "lit" + string.
std::string cat(std::initializer_list<std::string_view> parts) {
  std::string s;
  for (std::string_view p : parts) s.append(p);
  return s;
}

std::string literal(double v, CReal real) {
  if (!std::isfinite(v)) throw std::domain_error("qsf::trace: a non-finite constant in the recorded program");
  char buf[40];
  if (real == CReal::f32 && !std::isfinite(static_cast<float>(v)))
    throw std::domain_error("qsf::trace: a constant beyond the range of float in the recorded program");
  if (real == CReal::f32)
    std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(static_cast<float>(v)));  // float's round trip
  else
    std::snprintf(buf, sizeof buf, "%.17g", v);
  std::string s(buf);
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  if (real == CReal::f32) s += "f";
  return v < 0 ? cat({"(", s, ")"}) : s;
}

/// With shared_trig: the input index whose sin/cos node n is (−1 if it is not one of them).
int shared_trig_input(const std::vector<Node>& nodes, const Node& n, int shared_trig) {
  if ((n.op != Op::sin && n.op != Op::cos) || n.a < 0) return -1;
  const Node& arg = nodes[static_cast<std::size_t>(n.a)];
  return arg.op == Op::input && arg.a < shared_trig ? arg.a : -1;
}
/// Rough latencies (cycles) for the schedule below.
int latency(Op op) {
  switch (op) {
    case Op::input: return 0;
    case Op::neg: return 1;
    case Op::add: case Op::sub: case Op::mul: return 3;
    case Op::div: return 13;
    default: return 20;  // sin, cos, sqrt, exp, log, atan2
  }
}

/// The live nodes in emission order: by their latest start in a schedule of unbounded width (the
/// longest latency chain from them to an output first). A recorded QSF is a few long dependency
/// chains (the Taylor flows, each Taylor order waiting for the last); emitted in tape order, the
/// independent flows follow one another and the processor's reordering window sees one chain at a
/// time — interleaved, it overlaps them (with the rewrites above, −21 % measured; docs/export.md).
/// Operands still come first: their chain is longer than their users'.
std::vector<std::size_t> latest_first_order(const std::vector<Node>& nodes, const std::vector<char>& live, int shared_trig) {
  std::vector<int> height(nodes.size(), 0);  // longest latency from the node's start to an output
  for (std::size_t i = nodes.size(); i-- > 0;) {
    if (!live[i]) continue;
    const Node& n = nodes[i];
    height[i] += shared_trig_input(nodes, n, shared_trig) >= 0 ? 0 : latency(n.op);
    if (n.op == Op::input || shared_trig_input(nodes, n, shared_trig) >= 0) continue;
    if (n.a >= 0) height[static_cast<std::size_t>(n.a)] = std::max(height[static_cast<std::size_t>(n.a)], height[i]);
    if (!is_unary(n.op) && n.b >= 0) height[static_cast<std::size_t>(n.b)] = std::max(height[static_cast<std::size_t>(n.b)], height[i]);
  }
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < nodes.size(); ++i)
    if (live[i]) order.push_back(i);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return height[a] > height[b]; });
  return order;
}

/// `return` of a Returns::finite function: Σ (t − t) == 0 over the distinct temporaries among the
/// outputs (constants are finite), as balanced sums of eight per line.
std::string finite_return(const std::vector<Sym>& outputs, const std::vector<int>& id, const char* type) {
  std::vector<std::string> terms;
  std::set<int> seen;
  for (const Sym& o : outputs)
    if (o.ref >= 0 && seen.insert(o.ref).second) {
      const std::string t = cat({"t", std::to_string(id[static_cast<std::size_t>(o.ref)])});
      terms.push_back(cat({"(", t, " - ", t, ")"}));
    }
  if (terms.empty()) return "  return 1;\n";
  const auto balanced = [](const auto& self, const std::vector<std::string>& v, std::size_t lo, std::size_t hi) -> std::string {
    if (hi - lo == 1) return v[lo];
    const std::size_t mid = lo + (hi - lo) / 2;
    return cat({"(", self(self, v, lo, mid), " + ", self(self, v, mid, hi), ")"});
  };
  std::string body;
  std::vector<std::string> sums;
  for (std::size_t lo = 0; lo < terms.size(); lo += 8) {
    sums.push_back(cat({"f", std::to_string(sums.size())}));
    body.append("  const ").append(type).append(" ").append(sums.back()).append(" = ");
    body.append(balanced(balanced, terms, lo, std::min(lo + 8, terms.size()))).append(";\n");
  }
  return body + cat({"  return ", balanced(balanced, sums, 0, sums.size()), " == 0;\n"});
}

}  // namespace

Emitted emit_c_function(const Tape& tp, const std::vector<Sym>& outputs, const std::string& name, CReal real,
                        int shared_trig, Returns returns) {
  const char* fs = real == CReal::f32 ? "f" : "";  // sinf, cosf, …
  const char* type = real == CReal::f32 ? "float" : "double";
  const auto& nodes = tp.nodes();
  std::vector<char> live(nodes.size(), 0);
  for (const Sym& o : outputs)
    if (o.ref >= 0) live[static_cast<std::size_t>(o.ref)] = 1;
  for (std::size_t i = nodes.size(); i-- > 0;) {
    if (!live[i] || nodes[i].op == Op::input) continue;
    const Node& n = nodes[i];
    if (shared_trig_input(nodes, n, shared_trig) >= 0) continue;  // reads ts, not its operand
    if (n.a >= 0) live[static_cast<std::size_t>(n.a)] = 1;
    if (!is_unary(n.op) && n.b >= 0) live[static_cast<std::size_t>(n.b)] = 1;
  }
  const std::vector<std::size_t> order = latest_first_order(nodes, live, shared_trig);
  Emitted e;
  e.recorded = static_cast<int>(nodes.size());
  std::vector<int> id(nodes.size(), -1);
  auto operand = [&](int ref) {
    return ref < 0 ? literal(tp.constant_value(ref), real) : cat({"t", std::to_string(id[static_cast<std::size_t>(ref)])});
  };
  std::string body;
  body.reserve(nodes.size() * 32);
  int next = 0;
  for (const std::size_t i : order) {
    const Node& n = nodes[i];
    id[i] = next++;
    std::string rhs;
    if (const int k = shared_trig_input(nodes, n, shared_trig); k >= 0) {
      (n.op == Op::sin ? e.sin_of : e.cos_of).push_back(k);
      body.append("  const ").append(type).append(" t").append(std::to_string(id[i])).append(" = ts[");
      body.append(std::to_string(2 * k + (n.op == Op::cos ? 1 : 0))).append("];\n");
      continue;
    }
    switch (n.op) {
      case Op::input:
        rhs = cat({"in[", std::to_string(n.a), "]"});
        e.inputs_read.push_back(n.a);
        break;
      case Op::add: rhs = cat({operand(n.a), " + ", operand(n.b)}); break;
      case Op::sub: rhs = cat({operand(n.a), " - ", operand(n.b)}); break;
      case Op::mul: rhs = cat({operand(n.a), " * ", operand(n.b)}); break;
      case Op::div: rhs = cat({operand(n.a), " / ", operand(n.b)}); break;
      case Op::neg: rhs = cat({"-", operand(n.a)}); break;
      case Op::sin: rhs = cat({"sin", fs, "(", operand(n.a), ")"}); break;
      case Op::cos: rhs = cat({"cos", fs, "(", operand(n.a), ")"}); break;
      case Op::sqrt: rhs = cat({"sqrt", fs, "(", operand(n.a), ")"}); break;
      case Op::exp: rhs = cat({"exp", fs, "(", operand(n.a), ")"}); break;
      case Op::log: rhs = cat({"log", fs, "(", operand(n.a), ")"}); break;
      case Op::atan2: rhs = cat({"atan2", fs, "(", operand(n.a), ", ", operand(n.b), ")"}); break;
    }
    if (n.op != Op::input) ++e.operations;
    if (n.op >= Op::sin) ++e.transcendental;
    body.append("  const ").append(type).append(" t").append(std::to_string(id[i])).append(" = ").append(rhs).append(";\n");
  }
  for (std::size_t k = 0; k < outputs.size(); ++k)
    body.append("  out[").append(std::to_string(k)).append("] = ").append(operand(outputs[k].ref)).append(";\n");
  if (returns == Returns::finite) body += finite_return(outputs, id, type);
  if (shared_trig > 0 && e.sin_of.empty() && e.cos_of.empty()) body.insert(0, "  (void)ts;\n");
  if (e.inputs_read.empty()) body.insert(0, "  (void)in;\n");  // a program of constants (C warns of the unused parameter)
  const std::string ts = shared_trig > 0 ? cat({"const ", type, "* ts, "}) : std::string();
  e.code = cat({returns == Returns::finite ? "static int " : "static void ", name, "(const ", type, "* in, ", ts, type,
                "* out) {\n", body, "}\n"});
  return e;
}

}  // namespace qsf::trace
