// core/jet.hpp — truncated Taylor series in one variable ("jets").
//
// A Jet<T, N> holds the first N+1 *normalized* Taylor coefficients of a function of one
// variable t around t = 0:
//
//     x(t) = a[0] + a[1] t + a[2] t^2 + ... + a[N] t^N + O(t^{N+1}),   a[k] = x^(k)(0) / k!
//
// Arithmetic on jets is arithmetic on truncated power series, so evaluating any expression
// built from + − × ÷, sin, cos, tan, sqrt, exp, log, integer powers and atan2 on a jet gives
// the exact Taylor coefficients of the composite function (to rounding). qsfv uses this to
// propagate the Taylor series of a closed-loop flow, ẋ = F(x):  x[k+1] = F(x)[k] / (k+1),
// which yields Lie derivatives and output derivatives of any order without symbolic algebra
// or finite differences (README "Architecture").
//
// Example — the first four derivatives of sin(exp(t)) at t = 0:
//
//     auto t = core::Jet<double, 4>::variable(0.0);   // t = 0 + 1·t
//     auto y = sin(exp(t));
//     double d3 = y.derivative(3);                   // = 3!·y[3]
//
// Design (after Ceres' jet.h): a plain fixed-size struct, no heap, no expression templates;
// explicit construction from scalars; one free function per elementary function with the
// coefficient recurrence it implements above it; comparisons look at the value part only
// (branches are therefore not differentiated). T may itself be a Jet (nested jets).
#pragma once

#include <Eigen/Core>

#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <concepts>
#include <limits>
#include <ostream>
#include <stdexcept>
#include <type_traits>

#if defined(__GNUC__)
#define CORE_JET_INLINE [[gnu::always_inline]] inline
#else
#define CORE_JET_INLINE inline
#endif

namespace core {

template <typename T, int N>
struct Jet;

template <typename X>
struct is_jet : std::false_type {};
template <typename T, int N>
struct is_jet<Jet<T, N>> : std::true_type {};
template <typename X>
inline constexpr bool is_jet_v = is_jet<X>::value;

/// The innermost double of a (possibly nested) jet or scalar.
inline double scalar_value(double x) { return x; }
template <typename T, int N>
double scalar_value(const Jet<T, N>& x) {
  return scalar_value(x.a[0]);
}

template <typename T, int N>
struct Jet {
  static_assert(N >= 0, "a Jet needs at least the value coefficient");
  using Scalar = T;
  static constexpr int order = N;

  std::array<T, N + 1> a{};  ///< normalized Taylor coefficients a[k] = x^(k)(0)/k!

  Jet() { a.fill(T(0)); }
  /// A constant: a[0] = v, higher coefficients zero.
  explicit Jet(const T& v) {
    a.fill(T(0));
    a[0] = v;
  }
  /// A constant from any arithmetic type (needed for nested jets: Jet<Jet<double>>(1.0)).
  template <typename S>
    requires(std::is_arithmetic_v<S> && !std::is_same_v<S, T>)
  explicit Jet(S v) {
    a.fill(T(0));
    a[0] = T(v);
  }
  /// The independent variable shifted to t0: x(t) = t0 + t.
  static Jet variable(const T& t0) {
    Jet j(t0);
    if constexpr (N >= 1) j.a[1] = T(1);
    return j;
  }

  const T& value() const { return a[0]; }
  T& operator[](int k) { return a[k]; }
  const T& operator[](int k) const { return a[k]; }
  /// k-th derivative at t = 0: k! · a[k].
  T derivative(int k) const {
    T f = a[k];
    for (int i = 2; i <= k; ++i) f = f * static_cast<double>(i);
    return f;
  }

  Jet& operator+=(const Jet& o) {
    for (int k = 0; k <= N; ++k) a[k] += o.a[k];
    return *this;
  }
  Jet& operator-=(const Jet& o) {
    for (int k = 0; k <= N; ++k) a[k] -= o.a[k];
    return *this;
  }
  Jet& operator*=(const Jet& o) { return *this = *this * o; }
  Jet& operator/=(const Jet& o) { return *this = *this / o; }
  Jet& operator+=(const T& s) {
    a[0] += s;
    return *this;
  }
  Jet& operator-=(const T& s) {
    a[0] -= s;
    return *this;
  }
  Jet& operator*=(const T& s) {
    for (auto& c : a) c *= s;
    return *this;
  }
  Jet& operator/=(const T& s) { return *this = *this / s; }
};

namespace detail {
/// Division needs a non-zero constant term; a zero one is a pole, reported, never NaN.
[[noreturn, gnu::cold]] inline void throw_pole(const char* what) {
  throw std::domain_error(std::string("core::Jet: ") + what + " with zero constant term");
}
CORE_JET_INLINE void require_nonzero(double b0, const char* what) {
  if (b0 == 0.0) [[unlikely]]
    throw_pole(what);
}
/// Any other coefficient type (nested jets, recorded scalars): by its innermost value.
template <typename T>
void require_nonzero(const T& b0, const char* what) {
  require_nonzero(scalar_value(b0), what);
}
}  // namespace detail

// ---- unary and additive --------------------------------------------------------------
template <typename T, int N>
Jet<T, N> operator+(const Jet<T, N>& x) {
  return x;
}
template <typename T, int N>
CORE_JET_INLINE Jet<T, N> operator-(const Jet<T, N>& x) {
  Jet<T, N> r;
  for (int k = 0; k <= N; ++k) r.a[k] = -x.a[k];
  return r;
}
template <typename T, int N>
CORE_JET_INLINE Jet<T, N> operator+(Jet<T, N> x, const Jet<T, N>& y) {
  return x += y;
}
template <typename T, int N>
CORE_JET_INLINE Jet<T, N> operator-(Jet<T, N> x, const Jet<T, N>& y) {
  return x -= y;
}

// (x·y)[k] = Σ_{j=0..k} x[j] y[k−j]   (Cauchy product)
template <typename T, int N>
CORE_JET_INLINE Jet<T, N> operator*(const Jet<T, N>& x, const Jet<T, N>& y) {
  Jet<T, N> r;
  for (int k = 0; k <= N; ++k) {
    T s = x.a[0] * y.a[k];
    for (int j = 1; j <= k; ++j) s += x.a[j] * y.a[k - j];
    r.a[k] = s;
  }
  return r;
}

// q = x/y  ⇔  q·y = x:  q[k] = (x[k] − Σ_{j=1..k} y[j] q[k−j]) / y[0]
template <typename T, int N>
CORE_JET_INLINE Jet<T, N> operator/(const Jet<T, N>& x, const Jet<T, N>& y) {
  detail::require_nonzero(y.a[0], "division by a jet");
  Jet<T, N> q;
  const T inv = T(1) / y.a[0];
  for (int k = 0; k <= N; ++k) {
    T s = x.a[k];
    for (int j = 1; j <= k; ++j) s -= y.a[j] * q.a[k - j];
    q.a[k] = s * inv;
  }
  return q;
}

// ---- with a coefficient-type scalar T -------------------------------------------------
template <typename T, int N>
Jet<T, N> operator+(Jet<T, N> x, const T& s) {
  return x += s;
}
template <typename T, int N>
Jet<T, N> operator+(const T& s, Jet<T, N> x) {
  return x += s;
}
template <typename T, int N>
Jet<T, N> operator-(Jet<T, N> x, const T& s) {
  return x -= s;
}
template <typename T, int N>
Jet<T, N> operator-(const T& s, const Jet<T, N>& x) {
  Jet<T, N> r = -x;
  r.a[0] += s;
  return r;
}
template <typename T, int N>
Jet<T, N> operator*(Jet<T, N> x, const T& s) {
  return x *= s;
}
template <typename T, int N>
Jet<T, N> operator*(const T& s, Jet<T, N> x) {
  return x *= s;
}
template <typename T, int N>
Jet<T, N> operator/(const Jet<T, N>& x, const T& s) {
  detail::require_nonzero(s, "division of a jet by a scalar");
  const T inv = T(1) / s;
  Jet<T, N> r = x;
  for (auto& c : r.a) c = c * inv;
  return r;
}
template <typename T, int N>
Jet<T, N> operator/(const T& s, const Jet<T, N>& x) {
  return Jet<T, N>(s) / x;
}

// ---- with plain arithmetic scalars when T is itself a jet (nested jets) ---------------
template <typename T, int N, typename S>
  requires(std::is_arithmetic_v<S> && !std::is_same_v<S, T>)
Jet<T, N> operator+(const Jet<T, N>& x, S s) {
  return x + T(s);
}
template <typename T, int N, typename S>
  requires(std::is_arithmetic_v<S> && !std::is_same_v<S, T>)
Jet<T, N> operator+(S s, const Jet<T, N>& x) {
  return x + T(s);
}
template <typename T, int N, typename S>
  requires(std::is_arithmetic_v<S> && !std::is_same_v<S, T>)
Jet<T, N> operator-(const Jet<T, N>& x, S s) {
  return x - T(s);
}
template <typename T, int N, typename S>
  requires(std::is_arithmetic_v<S> && !std::is_same_v<S, T>)
Jet<T, N> operator-(S s, const Jet<T, N>& x) {
  return T(s) - x;
}
template <typename T, int N, typename S>
  requires(std::is_arithmetic_v<S> && !std::is_same_v<S, T>)
Jet<T, N> operator*(const Jet<T, N>& x, S s) {
  return x * T(s);
}
template <typename T, int N, typename S>
  requires(std::is_arithmetic_v<S> && !std::is_same_v<S, T>)
Jet<T, N> operator*(S s, const Jet<T, N>& x) {
  return x * T(s);
}
template <typename T, int N, typename S>
  requires(std::is_arithmetic_v<S> && !std::is_same_v<S, T>)
Jet<T, N> operator/(const Jet<T, N>& x, S s) {
  return x / T(s);
}
template <typename T, int N, typename S>
  requires(std::is_arithmetic_v<S> && !std::is_same_v<S, T>)
Jet<T, N> operator/(S s, const Jet<T, N>& x) {
  return T(s) / x;
}

// ---- comparisons: value part only ----------------------------------------------------
#define QSF_JET_COMPARE(op)                                                                 \
  template <typename T, int N>                                                             \
  bool operator op(const Jet<T, N>& x, const Jet<T, N>& y) {                               \
    return scalar_value(x) op scalar_value(y);                                             \
  }                                                                                        \
  template <typename T, int N, typename S>                                                 \
    requires(std::is_arithmetic_v<S>)                                                      \
  bool operator op(const Jet<T, N>& x, S y) {                                              \
    return scalar_value(x) op static_cast<double>(y);                                      \
  }                                                                                        \
  template <typename T, int N, typename S>                                                 \
    requires(std::is_arithmetic_v<S>)                                                      \
  bool operator op(S x, const Jet<T, N>& y) {                                              \
    return static_cast<double>(x) op scalar_value(y);                                      \
  }
QSF_JET_COMPARE(<)
QSF_JET_COMPARE(<=)
QSF_JET_COMPARE(>)
QSF_JET_COMPARE(>=)
QSF_JET_COMPARE(==)
QSF_JET_COMPARE(!=)
#undef QSF_JET_COMPARE

// ---- elementary functions -------------------------------------------------------------
using std::abs;
using std::atan2;
using std::cos;
using std::exp;
using std::isfinite;
using std::log;
using std::sin;
using std::sqrt;
using std::tan;

/// Derivative series d/dt: (x')[k] = (k+1) x[k+1]; the top coefficient (unknown) is 0.
template <typename T, int N>
Jet<T, N> derivative_series(const Jet<T, N>& x) {
  Jet<T, N> d;
  for (int k = 0; k < N; ++k) d.a[k] = x.a[k + 1] * static_cast<double>(k + 1);
  return d;
}

/// Antiderivative with constant c: (∫x)[0] = c, (∫x)[k] = x[k−1]/k. Uses x[0..N−1] only.
template <typename T, int N>
Jet<T, N> integral_series(const Jet<T, N>& x, const T& c) {
  Jet<T, N> r;
  r.a[0] = c;
  for (int k = 1; k <= N; ++k) r.a[k] = x.a[k - 1] / static_cast<double>(k);
  return r;
}

// s = sin x, c = cos x together:  s' = c x',  c' = −s x'
//   s[k] = (1/k) Σ_{j=1..k} j x[j] c[k−j],   c[k] = −(1/k) Σ_{j=1..k} j x[j] s[k−j]
template <typename T, int N>
void sincos(const Jet<T, N>& x, Jet<T, N>* s, Jet<T, N>* c) {
  s->a[0] = sin(x.a[0]);
  c->a[0] = cos(x.a[0]);
  for (int k = 1; k <= N; ++k) {
    T ss = x.a[1] * c->a[k - 1];
    T cc = x.a[1] * s->a[k - 1];
    for (int j = 2; j <= k; ++j) {
      ss += static_cast<double>(j) * x.a[j] * c->a[k - j];
      cc += static_cast<double>(j) * x.a[j] * s->a[k - j];
    }
    const double inv_k = 1.0 / static_cast<double>(k);  // a multiplication: no division on the flows' chains
    s->a[k] = ss * inv_k;
    c->a[k] = -cc * inv_k;
  }
}
template <typename T, int N>
Jet<T, N> sin(const Jet<T, N>& x) {
  Jet<T, N> s, c;
  sincos(x, &s, &c);
  return s;
}
template <typename T, int N>
Jet<T, N> cos(const Jet<T, N>& x) {
  Jet<T, N> s, c;
  sincos(x, &s, &c);
  return c;
}
/// For plain doubles, so that templated code can call sincos unqualified. Remembered per thread
/// (64 entries, direct-mapped on the argument's bits): one closed-loop right-hand side asks for the
/// sines of the same angles several times — the SLS plant, its power and its drag and wind each
/// rebuild the rod direction and the thrust axis from the state (sincos was 15 % of a campaign
/// run, two thirds of it repeats). The values are std::sin's and std::cos's, bit for bit; x = 0
/// (the zero-initialised key) is never looked up.
inline void sincos(double x, double* s, double* c) {
  struct Entry {
    std::uint64_t bits;
    double s, c;
  };
  thread_local std::array<Entry, 64> memo{};  // constant-initialised: no TLS guard on access
  const auto bits = std::bit_cast<std::uint64_t>(x);
  Entry& e = memo[static_cast<std::size_t>((bits * 0x9E3779B97F4A7C15ull) >> 58)];
  if (e.bits != bits || bits == 0) e = {bits, std::sin(x), std::cos(x)};
  *s = e.s;
  *c = e.c;
}

// tan x = sin x / cos x (a pole where cos x = 0 is reported by the division)
template <typename T, int N>
Jet<T, N> tan(const Jet<T, N>& x) {
  Jet<T, N> s, c;
  sincos(x, &s, &c);
  return s / c;
}

// e = exp x:  e' = e x'  ⇒  e[k] = (1/k) Σ_{j=1..k} j x[j] e[k−j]
template <typename T, int N>
Jet<T, N> exp(const Jet<T, N>& x) {
  Jet<T, N> e;
  e.a[0] = exp(x.a[0]);
  for (int k = 1; k <= N; ++k) {
    T s = x.a[1] * e.a[k - 1];
    for (int j = 2; j <= k; ++j) s += static_cast<double>(j) * x.a[j] * e.a[k - j];
    e.a[k] = s / static_cast<double>(k);
  }
  return e;
}

// l = log x:  x l' = x'  ⇒  l[k] = (x[k] − (1/k) Σ_{j=1..k−1} j l[j] x[k−j]) / x[0]
template <typename T, int N>
Jet<T, N> log(const Jet<T, N>& x) {
  if (scalar_value(x.a[0]) <= 0.0) throw std::domain_error("core::Jet: log of a non-positive value");
  Jet<T, N> l;
  l.a[0] = log(x.a[0]);
  for (int k = 1; k <= N; ++k) {
    T s = x.a[k];
    for (int j = 1; j < k; ++j) s -= static_cast<double>(j) / static_cast<double>(k) * l.a[j] * x.a[k - j];
    l.a[k] = s / x.a[0];
  }
  return l;
}

// r = √x:  r² = x  ⇒  r[k] = (x[k] − Σ_{j=1..k−1} r[j] r[k−j]) / (2 r[0])
template <typename T, int N>
Jet<T, N> sqrt(const Jet<T, N>& x) {
  const double v = scalar_value(x.a[0]);
  if (v < 0.0 || (v == 0.0 && N > 0)) throw std::domain_error("core::Jet: sqrt of a non-positive value");
  Jet<T, N> r;
  r.a[0] = sqrt(x.a[0]);
  const T inv2 = T(0.5) / r.a[0];
  for (int k = 1; k <= N; ++k) {
    T s = x.a[k];
    for (int j = 1; j < k; ++j) s -= r.a[j] * r.a[k - j];
    r.a[k] = s * inv2;
  }
  return r;
}

/// |x| by the sign of the value part (not differentiable at 0, like any branch).
template <typename T, int N>
Jet<T, N> abs(const Jet<T, N>& x) {
  return scalar_value(x) < 0.0 ? -x : x;
}

/// x^p for integer p by repeated squaring; p < 0 is 1/x^|p| (a zero x[0] is reported).
template <typename T, int N>
Jet<T, N> pow(const Jet<T, N>& x, int p) {
  if (p < 0) return Jet<T, N>(T(1)) / pow(x, -p);
  Jet<T, N> result(T(1)), base = x;
  while (p > 0) {
    if (p & 1) result = result * base;
    p >>= 1;
    if (p) base = base * base;
  }
  return result;
}

// θ = atan2(y, x):  θ' = (x y' − y x') / (x² + y²),  θ[0] = atan2(y[0], x[0])
template <typename T, int N>
Jet<T, N> atan2(const Jet<T, N>& y, const Jet<T, N>& x) {
  const Jet<T, N> r2 = x * x + y * y;
  const Jet<T, N> rate = (x * derivative_series(y) - y * derivative_series(x)) / r2;
  return integral_series(rate, T(atan2(y.a[0], x.a[0])));
}

template <typename T, int N>
bool isfinite(const Jet<T, N>& x) {
  for (const auto& c : x.a)
    if (!isfinite(c)) return false;
  return true;
}

template <typename T, int N>
std::ostream& operator<<(std::ostream& os, const Jet<T, N>& x) {
  os << "[";
  for (int k = 0; k <= N; ++k) os << (k ? ", " : "") << x.a[k];
  return os << "]";
}

/// Square, for readability in model code.
template <typename X>
X square(const X& x) {
  return x * x;
}

}  // namespace core

// ---- Eigen interoperability ------------------------------------------------------------
namespace Eigen {
template <typename T, int N>
struct NumTraits<core::Jet<T, N>> {
  using Real = core::Jet<T, N>;
  using NonInteger = core::Jet<T, N>;
  using Nested = core::Jet<T, N>;
  using Literal = core::Jet<T, N>;
  enum {
    IsComplex = 0,
    IsInteger = 0,
    IsSigned = 1,
    RequireInitialization = 1,
    ReadCost = (N + 1) * NumTraits<T>::ReadCost,
    AddCost = (N + 1) * NumTraits<T>::AddCost,
    MulCost = (N + 1) * (N + 2) / 2 * NumTraits<T>::MulCost
  };
  static inline Real epsilon() { return Real(NumTraits<T>::epsilon()); }
  static inline Real dummy_precision() { return Real(NumTraits<T>::dummy_precision()); }
  static inline Real highest() { return Real(NumTraits<T>::highest()); }
  static inline Real lowest() { return Real(NumTraits<T>::lowest()); }
  static inline int digits10() { return NumTraits<T>::digits10(); }
  static inline Real infinity() { return Real(NumTraits<T>::infinity()); }
  static inline Real quiet_NaN() { return Real(NumTraits<T>::quiet_NaN()); }
};

template <typename T, int N, typename BinaryOp>
struct ScalarBinaryOpTraits<core::Jet<T, N>, T, BinaryOp> {
  using ReturnType = core::Jet<T, N>;
};
template <typename T, int N, typename BinaryOp>
struct ScalarBinaryOpTraits<T, core::Jet<T, N>, BinaryOp> {
  using ReturnType = core::Jet<T, N>;
};
// Jets over another coefficient type (recorded scalars, nested jets) also take double factors.
template <typename T, int N, typename BinaryOp>
  requires(!std::is_same_v<T, double>)
struct ScalarBinaryOpTraits<core::Jet<T, N>, double, BinaryOp> {
  using ReturnType = core::Jet<T, N>;
};
template <typename T, int N, typename BinaryOp>
  requires(!std::is_same_v<T, double>)
struct ScalarBinaryOpTraits<double, core::Jet<T, N>, BinaryOp> {
  using ReturnType = core::Jet<T, N>;
};
}  // namespace Eigen
