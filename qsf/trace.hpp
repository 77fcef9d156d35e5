// qsf/trace.hpp — recording the QSF as a straight-line program (the compiled QSF).
//
// The generic evaluator (qsf/evaluator.hpp) runs on jets of doubles. Run on jets of `Sym`
// instead, the same code records every scalar operation it performs in a `Tape`: a DAG of
// +, −, ×, ÷, sin, cos, … on the inputs (state, D̃_p⁻¹, v₁ coefficients). While recording, the
// tape
//   - folds constants (both operands known: computed now; x·0, x·1, x+0, … simplified),
//   - shares common subexpressions (an operation on the same operands is recorded once), which
//     is what removes the repeated work of the Taylor recursion: a truncated Taylor step of
//     order j recomputes the coefficients 0 … j−1 of every intermediate, and the second time
//     they are the same operations on the same operands;
// and after recording, only what the outputs need is kept (dead-code elimination: the state
// rows of the last Taylor step that no output reads, coefficients nobody uses). The tape is then
// emitted as C source (qsf/codegen.hpp), compiled in the build, and checked against the generic
// evaluator (tests/registry_compiled_qsf_test.cpp).
//
// A Sym also carries its numeric value at the recording point; comparisons (the branches of
// abs() or of a model's formulas) use it, so a branch on a state value is baked into the
// program. Shipped models have none in f, G, h; the agreement test at 10⁴ states would show one.
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

namespace qsf::trace {

enum class Op : std::uint8_t { input, add, sub, mul, div, neg, sin, cos, sqrt, exp, log, atan2 };

/// An operand: a node (ref ≥ 0) or a constant (ref < 0: constants[−ref − 1]).
struct Node {
  Op op;
  int a = 0, b = 0;  ///< operand refs (b unused for unary ops; a = input index for Op::input)
};

class Tape {
 public:
  int input(int index);
  int constant(double v);
  double constant_value(int ref) const { return constants_[static_cast<std::size_t>(-ref - 1)]; }
  /// Records op(a, b) unless an identical operation exists; returns its ref.
  int record(Op op, int a, int b = 0);

  const std::vector<Node>& nodes() const { return nodes_; }
  const std::vector<double>& constants() const { return constants_; }

  /// The tape that Sym operations record into (one per thread; set by Recording).
  static Tape*& active();

 private:
  std::vector<Node> nodes_;
  std::vector<double> constants_;
  std::unordered_map<std::uint64_t, int> const_index_;
  std::unordered_map<std::uint64_t, int> cse_;
};

/// Scope in which Sym operations record into `tape`.
class Recording {
 public:
  explicit Recording(Tape& tape) : prev_(Tape::active()) { Tape::active() = &tape; }
  ~Recording() { Tape::active() = prev_; }
  Recording(const Recording&) = delete;
  Recording& operator=(const Recording&) = delete;

 private:
  Tape* prev_;
};

/// A recorded scalar: its value at the recording point and its ref on the active tape.
struct Sym {
  double v = 0.0;
  int ref = 0;  ///< 0 never names a node here: constructors below always set it
  Sym() : Sym(0.0) {}
  explicit Sym(double c) : v(c), ref(Tape::active()->constant(c)) {}
  Sym(double value, int r) : v(value), ref(r) {}
  static Sym input(int index, double value) { return {value, Tape::active()->input(index)}; }
  bool is_constant() const { return ref < 0; }

  Sym& operator+=(const Sym& o);
  Sym& operator-=(const Sym& o);
  Sym& operator*=(const Sym& o);
  Sym& operator/=(const Sym& o);
};

Sym operator+(const Sym& x, const Sym& y);
Sym operator-(const Sym& x, const Sym& y);
Sym operator*(const Sym& x, const Sym& y);
Sym operator/(const Sym& x, const Sym& y);
Sym operator-(const Sym& x);
inline Sym operator+(const Sym& x) { return x; }
inline Sym operator+(const Sym& x, double c) { return x + Sym(c); }
inline Sym operator+(double c, const Sym& x) { return Sym(c) + x; }
inline Sym operator-(const Sym& x, double c) { return x - Sym(c); }
inline Sym operator-(double c, const Sym& x) { return Sym(c) - x; }
inline Sym operator*(const Sym& x, double c) { return x * Sym(c); }
inline Sym operator*(double c, const Sym& x) { return Sym(c) * x; }
inline Sym operator/(const Sym& x, double c) { return x / Sym(c); }
inline Sym operator/(double c, const Sym& x) { return Sym(c) / x; }

Sym sin(const Sym& x);
Sym cos(const Sym& x);
Sym sqrt(const Sym& x);
Sym exp(const Sym& x);
Sym log(const Sym& x);
Sym atan2(const Sym& y, const Sym& x);
inline Sym tan(const Sym& x) { return sin(x) / cos(x); }
inline Sym abs(const Sym& x) { return x.v < 0 ? -x : x; }  // branch baked in (see the header)
inline void sincos(const Sym& x, Sym* s, Sym* c) {
  *s = sin(x);
  *c = cos(x);
}
inline bool isfinite(const Sym& x) { return std::isfinite(x.v); }
inline double scalar_value(const Sym& x) { return x.v; }

#define QSF_SYM_COMPARE(op)                                                        \
  inline bool operator op(const Sym& x, const Sym& y) { return x.v op y.v; }      \
  inline bool operator op(const Sym& x, double y) { return x.v op y; }            \
  inline bool operator op(double x, const Sym& y) { return x op y.v; }
QSF_SYM_COMPARE(<)
QSF_SYM_COMPARE(<=)
QSF_SYM_COMPARE(>)
QSF_SYM_COMPARE(>=)
QSF_SYM_COMPARE(==)
QSF_SYM_COMPARE(!=)
#undef QSF_SYM_COMPARE

/// The program that computes `outputs` from the tape's inputs, with everything the outputs do
/// not need removed, as the body of a C function
///     static void NAME(const double* in, double* out)   (float with CReal::f32; int with Returns::finite)
/// (plain C99: the same text compiles as C++ and in an autopilot's C build).
struct Emitted {
  std::string code;
  int operations = 0;     ///< arithmetic operations kept
  int transcendental = 0; ///< sin/cos/sqrt/exp/log/atan2 kept
  int recorded = 0;       ///< operations recorded before elimination
  std::vector<int> inputs_read;  ///< the input indices the kept program reads, in tape order
  std::vector<int> sin_of, cos_of;  ///< with shared_trig: the inputs whose sin / cos it reads from ts
};
/// The C type a program computes in: double, or float (the exported QSF's --export-float: every
/// constant rounded to float, sinf/cosf/…, float in and out).
enum class CReal { f64, f32 };
/// What the emitted function returns: nothing, or 1 when every output is finite and 0 otherwise —
/// tested on the outputs while they are still in registers (the sum of t − t: 0 when finite, NaN for
/// ±inf and NaN), since reading them back from `out` right after the stores made a short exported
/// program wait for store-to-load forwarding (docs/export.md).
enum class Returns { nothing, finite };
/// shared_trig = k > 0: sin and cos of the inputs 0 … k−1 are not computed here but read from a second
/// argument, ts[2 i] = sin(in[i]), ts[2 i + 1] = cos(in[i]) — NAME(const double* in, const double* ts,
/// double* out) — so that several programs on the same state call each of them once (the export).
Emitted emit_c_function(const Tape& tape, const std::vector<Sym>& outputs, const std::string& name,
                        CReal real = CReal::f64, int shared_trig = 0, Returns returns = Returns::nothing);

}  // namespace qsf::trace

namespace Eigen {
template <>
struct NumTraits<qsf::trace::Sym> : NumTraits<double> {
  using Real = qsf::trace::Sym;
  using NonInteger = qsf::trace::Sym;
  using Nested = qsf::trace::Sym;
  using Literal = qsf::trace::Sym;
  enum { IsComplex = 0, IsInteger = 0, IsSigned = 1, RequireInitialization = 1, ReadCost = 1, AddCost = 1, MulCost = 1 };
};
template <typename BinaryOp>
struct ScalarBinaryOpTraits<qsf::trace::Sym, double, BinaryOp> {
  using ReturnType = qsf::trace::Sym;
};
template <typename BinaryOp>
struct ScalarBinaryOpTraits<double, qsf::trace::Sym, BinaryOp> {
  using ReturnType = qsf::trace::Sym;
};
}  // namespace Eigen
