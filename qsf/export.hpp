// qsf/export.hpp — the whole QSF of a model as one standalone C99 file (`verify --export DIR`).
//
// The compiled engine (qsf/codegen.hpp) records only the two flow stages and leaves G(x), the
// linear algebra, z̃, v and the singularity tests to the C++ evaluator. The export records G(x)
// and the chart values as well, and writes the rest — the steps of QsfEvaluator::evaluate() — as
// fixed C around the recorded functions, in the evaluator's operation order:
//   chart test → drift stage (D̃, ã) → LU of D̃_p with partial pivoting (as Eigen::PartialPivLU) →
//   z̃ and v₁^(k) by the error recursion (5.24)–(5.26), (6.17) → constrained stage → B, v₂ (5.22),
//   (6.16) → LU of B, B w = v₂ − a → u = u(0) + (∂u/∂w) w.
// Model parameters and gains are baked in as constants. The file needs only <math.h> and
// <stdint.h>, allocates nothing, has no mutable globals, and returns a status instead of NaN.
// Its ABI entry points (qsfv/external_controller.h, version 1) make `cc -shared` of it a
// `verify --controller` library; verify_export_test checks agreement with the evaluator.
#pragma once

#include "qsf/codegen.hpp"

#include <algorithm>
#include <cctype>
#include <initializer_list>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace qsf {

struct ExportOptions {
  std::string output_name;              ///< the registry output the QSF controls
  bool single = false;                  ///< float throughout (PX4 computes in float32)
  std::string version;                  ///< qsfv version / git describe, recorded in the files
  std::vector<std::string> provenance;  ///< lines for the header comment (command line, scenario, poles)
  std::vector<std::string> states, inputs;  ///< names with units, for the header's comments
};

struct ExportedQsf {
  std::string stem;              ///< qsf_<model>: the file names and the C prefix
  std::string header, source;    ///< qsf_<model>.h and qsf_<model>.c
  int operations = 0, transcendental = 0;  ///< in the recorded functions
  int nyd = 0, nz = 0;           ///< reference derivatives per output read; z̃ entries
};

namespace export_detail {

/// Replaces every "@KEY@" of `text` by its value.
inline std::string fill(std::string text, const std::vector<std::pair<std::string, std::string>>& values) {
  for (const auto& [k, v] : values)
    for (std::size_t at = text.find(k); at != std::string::npos; at = text.find(k, at + v.size())) text.replace(at, k.size(), v);
  return text;
}

inline std::string number(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  std::string s(buf);
  if (s.find_first_of(".en") == std::string::npos) s += ".0";
  return s;
}

/// A C array initializer; C99 has no empty arrays, so an empty list gives one unused 0.
template <typename T, typename F>
std::string c_list(const std::vector<T>& v, F&& fmt) {
  std::string s = "{";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + fmt(v[i]);
  return s + (v.empty() ? "0}" : "}");
}
using codegen_detail::int_array;  // the same C initializer for ints ({0} when empty)
inline std::string reals(const std::vector<double>& v, bool single) {
  return c_list(v, [&](double x) { return number(x) + (single ? "f" : ""); });
}
inline std::string size_of(std::size_t k) { return std::to_string(k ? k : 1); }

/// The fixed C around the recorded functions: the steps of QsfEvaluator::evaluate() (its comments
/// name them); @…@ are filled per model.
inline const char* const kGlue = R"C(
/* LU with partial pivoting of the k × k top-left block of the column-major NU × NU matrix a, as
 * Eigen::PartialPivLU does it (the largest |a| of the column, the first on ties; whole rows swap).
 * row_at[i] = the original row now at i. Returns the smallest |pivot| (HUGE_VAL for k = 0). */
static @R@ lu_factor(@R@* a, int k, int* row_at) {
  @R@ pmin = (@R@)HUGE_VAL;
  int i, j, c;
  for (i = 0; i < k; ++i) row_at[i] = i;
  for (c = 0; c < k; ++c) {
    int p = c;
    @R@ big = fabs@F@(a[c * NU + c]);
    for (i = c + 1; i < k; ++i)
      if (fabs@F@(a[c * NU + i]) > big) big = fabs@F@(a[c * NU + i]), p = i;
    if (p != c) {
      const int t = row_at[p];
      row_at[p] = row_at[c], row_at[c] = t;
      for (j = 0; j < k; ++j) {
        const @R@ s = a[j * NU + p];
        a[j * NU + p] = a[j * NU + c], a[j * NU + c] = s;
      }
    }
    if (big != 0)
      for (i = c + 1; i < k; ++i) a[c * NU + i] /= a[c * NU + c];
    for (j = c + 1; j < k; ++j)
      for (i = c + 1; i < k; ++i) a[j * NU + i] -= a[c * NU + i] * a[j * NU + c];
  }
  for (i = 0; i < k; ++i)
    if (fabs@F@(a[i * NU + i]) < pmin) pmin = fabs@F@(a[i * NU + i]);
  return pmin;
}

/* The largest |v[i * stride + j]| over i < rows, j < cols (the scale of a decoupling block). */
static @R@ max_abs(const @R@* v, int rows, int cols, int stride) {
  @R@ big = 0;
  int i, j;
  for (j = 0; j < cols; ++j)
    for (i = 0; i < rows; ++i)
      if (fabs@F@(v[j * stride + i]) > big) big = fabs@F@(v[j * stride + i]);
  return big;
}

/* x = A⁻¹ b from lu_factor's result: permutation, unit-lower then upper substitution (Eigen's order). */
static void lu_solve(const @R@* a, const int* row_at, int k, const @R@* b, @R@* x) {
  int i, r;
  for (i = 0; i < k; ++i) x[i] = b[row_at[i]];
  for (i = 0; i < k; ++i)
    for (r = i + 1; r < k; ++r) x[r] -= x[i] * a[i * NU + r];
  for (i = k - 1; i >= 0; --i) {
    x[i] /= a[i * NU + i];
    for (r = 0; r < i; ++r) x[r] -= x[i] * a[i * NU + r];
  }
}

/* 1 when every v[i] is finite: v − v is 0 for a finite v and NaN for ±inf or NaN (IEEE; not under
 * -ffinite-math-only, which also folds isfinite away) — the test the recorded stages apply to their
 * outputs in registers; here for u. */
static int all_finite(const @R@* v, int k) {
  @R@ s = 0;
  int i;
  for (i = 0; i < k; ++i) s += v[i] - v[i];
  return s == 0;
}

/* Steps 1–2: D̃_p into the LU slot of in[] and factored, P as a 0/1 matrix, z̃ of the independent
 * rows and the v₁ coefficients v₁^(k)/k! (v₁^(k) = y_d^(r+k) + K A^k z̃, the companion recursion).
 * *pmin: D̃_p's smallest pivot, *scale: the largest |D̃| of the independent rows. */
static int independent_rows(const @R@* dv, const @R@* yd, const @R@* xi, @R@* in, @R@* z, @R@* pmin, @R@* scale) {
  @R@* P = in + NX + NX * NU;
  @R@* lu = P + NU * NU;
  @R@* v1n = lu + NU * NU;
  int row_at[NU], a, b;
  /* Only what the recorded stage reads is written (the exporter checks its inputs): P's and D̃_p's
   * S0 × S0 blocks, v₁'s S0 × NV1 (zeroing all of them cost a small model's call 7 %). */
  for (a = 0; a < S0; ++a)
    for (b = 0; b < S0; ++b) P[b * NU + a] = 0;
  for (a = 0; a < S0; ++a)
    for (b = 0; b < S0; ++b) lu[b * NU + a] = dv[NU * (NJ + 1) + k_pivot[b] * NU + a];
  *scale = max_abs(dv + NU * (NJ + 1), S0, NU, NU);
  if ((*pmin = lu_factor(lu, S0, row_at)) == 0) return @PU@_SINGULAR_PIVOT;
  for (a = 0; a < S0; ++a) P[row_at[a] * NU + a] = 1;  /* (P b)(a) = b(row_at[a]) */
  v1_coefficients(dv, yd, xi, z, v1n);
  return @PU@_OK;
}

/* Steps 4–5: the dependent chains' z̃, B w = v₂ − a (v₂ = y_d^(ρ) + K z̃), u = u(0) + (∂u/∂w) w.
 * D° = [[D̃_p, D̃_f], [0, B]] is singular to working precision when a pivot of D̃_p or of B is
 * below 1e-13 of D°'s largest entry (the evaluator's σ_min/σ_max test, by pivots: no SVD here). */
static int dependent_rows(const @R@* cv, const @R@* yd, const @R@* xi, @R@* z, @R@* u, @R@ pmin, @R@ scale) {
  const @R@* y = cv;
  const @R@* top = cv + NU * (NJ + 1);
  const @R@* uc = top + NU * NU;
  @R@ B[NU * NU], rhs[NU], w[NU], bscale, bmin;
  int row_at[NU], a, f, k, j;
  for (a = 0; a < NDEP; ++a) {
    const int i = k_dep[a], r = k_rho[i];
    @R@ kz = 0;
    for (f = 0; f < NFREE; ++f) B[f * NU + a] = (top[f * NU + a] - y[r * NU + a]) * k_fact[r];
    for (k = 0; k < r; ++k) z[k_zoff[i] + k] = y[k * NU + a] * k_fact[k] - yd[i * NYD + k];
    for (k = 0; k < r; ++k) kz += k_gain[i][k] * z[k_zoff[i] + k];
    rhs[a] = ((yd[i * NYD + r] + kz) + k_int[i] * (xi ? xi[i] : 0)) - y[r * NU + a] * k_fact[r];  /* v₂ − a, in the evaluator's order */
  }
  bscale = max_abs(B, NDEP, NFREE, NU);
  if (bscale > scale) scale = bscale;
  if (!(pmin > (@R@)1e-13 * scale)) return @PU@_SINGULAR_PIVOT;
  bmin = lu_factor(B, NDEP, row_at);
  if (!(bmin > (@R@)1e-13 * scale)) return @PU@_SINGULAR_DECOUPLING;
  lu_solve(B, row_at, NDEP, rhs, w);
  for (j = 0; j < NU; ++j) {
    u[j] = uc[j];
    for (f = 0; f < NFREE; ++f) u[j] += (uc[(1 + f) * NU + j] - uc[j]) * w[f];
  }
  return all_finite(u, NU) ? @PU@_OK : @PU@_NON_FINITE;
}

int @P@_eval(const @R@* x, const @R@* yd, const @R@* xi, @R@* u, @R@* z_out) {
  @R@ ts[2 * NX], dv[NDRIFT], in[NCIN], cv[NCOUT], z[NZ], pmin, scale;
  int status, k;
  trig(x, ts);
  if ((status = chart_test(x, ts)) != @PU@_OK) return status;
  if (!@P@_drift(x, ts, dv)) return @PU@_NON_FINITE;  /* 0: an output is not finite */
  if ((status = independent_rows(dv, yd, xi, in, z, &pmin, &scale)) != @PU@_OK) return status;
  for (k = 0; k < NX; ++k) in[k] = x[k];
  @P@_g(x, ts, in + NX);
  if (!@P@_constrained(in, ts, cv)) return @PU@_NON_FINITE;
  if ((status = dependent_rows(cv, yd, xi, z, u, pmin, scale)) != @PU@_OK) return status;
  if (z_out)
    for (k = 0; k < NZ; ++k) z_out[k] = z[k];
  return @PU@_OK;
}

const char* @P@_status_text(int status) {
  switch (status) {
    case @PU@_OK: return "ok";
    case @PU@_CHART: return "state outside the model's chart";
    case @PU@_SINGULAR_PIVOT: return "decoupling block of the independent outputs singular to working precision";
    case @PU@_SINGULAR_DECOUPLING: return "decoupling matrix of the dependent outputs singular to working precision";
    case @PU@_NON_FINITE: return "a non-finite value (a pole of the QSF's formulas)";
    default: return "unknown status";
  }
}
)C";

/// The part of the ABI entry points (qsfv/external_controller.h) both versions share: the info and
/// the check that the parameters and gains verify passes are the baked ones (exactly: the file
/// records them to 17 digits). @ABI@ is 1 (stateless) or 2 (integral action: ξ in a context).
inline const char* const kAbiCommon = R"C(
#ifndef @PU@_NO_ABI
/* The external-controller ABI of qsfv, version @ABI@ (verify --controller): cc -shared -fPIC of this
 * file is a controller library. Define @PU@_NO_ABI to leave it out (e.g. two models in one binary). */
#ifndef QSFV_EXTERNAL_CONTROLLER_H
typedef struct qsfv_controller_info_t {
  int abi;
  const char* model;
  const char* output;
  int n, m;
  const char* version;
} qsfv_controller_info_t;
#endif
const qsfv_controller_info_t* qsfv_controller_info(void);

static const qsfv_controller_info_t k_info = {@ABI@, "@MODEL@", "@OUTPUT@", NX, NU, "@VERSION@"};
static const double k_abi_params[] = @ABI_PARAMS@;
static const double k_abi_gains[] = @ABI_GAINS@;

const qsfv_controller_info_t* qsfv_controller_info(void) { return &k_info; }

static int baked_design(const double* params, int np, const double* gains, int ng) {
  int k;
  if (np != NP) return @PU@_ABI_PARAMS;
  for (k = 0; k < NP; ++k)
    if (params[k] != k_abi_params[k]) return @PU@_ABI_PARAMS;
  if (ng != NG) return @PU@_ABI_GAINS;
  for (k = 0; k < NG; ++k)
    if (gains[k] != k_abi_gains[k]) return @PU@_ABI_GAINS;
  return @PU@_OK;
}
)C";

/// Version 1: qsfv_controller_eval.
inline const char* const kAbi = R"C(
int qsfv_controller_eval(double t, const double* x, int n, const double* yd, int nyd, const double* params, int np,
                         const double* gains, int ng, double* u, int m);

int qsfv_controller_eval(double t, const double* x, int n, const double* yd, int nyd, const double* params, int np,
                         const double* gains, int ng, double* u, int m) {
  @R@ xr[NX], ydr[NU * NYD], ur[NU];
  int i, k, status;
  (void)t;
  if (n != NX || m != NU || nyd < NYD) return @PU@_ABI_DIMENSIONS;
  if ((status = baked_design(params, np, gains, ng)) != @PU@_OK) return status;
  for (i = 0; i < NX; ++i) xr[i] = (@R@)x[i];
  for (i = 0; i < NU; ++i)
    for (k = 0; k < NYD; ++k) ydr[i * NYD + k] = (@R@)yd[i * nyd + k];
  if ((status = @P@_eval(xr, ydr, 0, ur, 0)) != @PU@_OK) return status;
  for (i = 0; i < NU; ++i) u[i] = ur[i];
  return 0;
}
#endif
)C";

/// With integral action: ξ's update after each control sample, and the ABI-2 entry points that keep
/// ξ in a context (the only heap use of the file, and only in the ABI part).
inline const char* const kIntegrate = R"C(
void @P@_integrate(@R@* xi, const @R@* z, @R@ dt) {
  int i;
  for (i = 0; i < NU; ++i)
    if (k_has_int[i]) xi[i] += dt * z[k_zoff[i]];  /* ξ_{k+1} = ξ_k + T e_k: forward Euler, as PX4's integrators */
}
)C";

inline const char* const kIntegrateDecl = R"C(
/* Integral action: after eval at a control sample, xi += dt · e (e_i = z[first entry of chain i]) on
 * the chains with integral action — forward Euler, the rectangle rule of PX4's integrators and of
 * qsfv's sampled loop. Keep xi (and z) between samples; set xi to 0 when the controller starts. */
void @P@_integrate(@R@* xi, const @R@* z, @R@ dt);
)C";

inline const char* const kAbiStateful = R"C(
#include <stdlib.h>
int qsfv_controller_init(const double* params, int np, const double* gains, int ng, void** context);
int qsfv_controller_reset(void* context);
int qsfv_controller_step(void* context, double t, double dt, const double* x, int n, const double* yd, int nyd, double* u,
                         int m);
void qsfv_controller_destroy(void* context);

typedef struct {
  @R@ xi[NU], z_prev[NZ];
  int has_prev;
} context_t;

int qsfv_controller_init(const double* params, int np, const double* gains, int ng, void** context) {
  context_t* c;
  const int status = baked_design(params, np, gains, ng);
  if (status != @PU@_OK) return status;
  if (!(c = (context_t*)malloc(sizeof *c))) return @PU@_ABI_NO_MEMORY;
  *context = c;
  return qsfv_controller_reset(c);
}

int qsfv_controller_reset(void* context) {
  context_t* c = (context_t*)context;
  int i;
  for (i = 0; i < NU; ++i) c->xi[i] = 0;
  c->has_prev = 0;
  return 0;
}

void qsfv_controller_destroy(void* context) { free(context); }

int qsfv_controller_step(void* context, double t, double dt, const double* x, int n, const double* yd, int nyd, double* u,
                         int m) {
  context_t* c = (context_t*)context;
  @R@ xr[NX], ydr[NU * NYD], ur[NU];
  int i, k, status;
  (void)t;
  if (n != NX || m != NU || nyd < NYD || !(dt >= 0)) return @PU@_ABI_DIMENSIONS;
  if (c->has_prev) @P@_integrate(c->xi, c->z_prev, (@R@)dt);  /* ξ_k = ξ_{k−1} + dt e_{k−1} */
  for (i = 0; i < NX; ++i) xr[i] = (@R@)x[i];
  for (i = 0; i < NU; ++i)
    for (k = 0; k < NYD; ++k) ydr[i * NYD + k] = (@R@)yd[i * nyd + k];
  if ((status = @P@_eval(xr, ydr, c->xi, ur, c->z_prev)) != @PU@_OK) return status;
  c->has_prev = 1;
  for (i = 0; i < NU; ++i) u[i] = ur[i];
  return 0;
}
#endif
)C";

inline const char* const kHeader = R"C(
#ifndef @PU@_H
#define @PU@_H

#ifdef __cplusplus
extern "C" {
#endif

#define @PU@_NX @NX@   /* state dimension n: x = [@STATES@] */
#define @PU@_NU @NU@   /* inputs = outputs m: u = [@INPUTS@] */
#define @PU@_NYD @NYD@  /* reference derivatives per output: yd[i * NYD + k] = y_d,i^(k)(t), k < NYD */
#define @PU@_NZ @NZ@   /* z̃ entries: per output [e_i, ė_i, …, e_i^(ρ_i − 1)], e = y − y_d */

enum {
  @PU@_OK = 0,
  @PU@_CHART = 1,                 /* the state is outside the model's chart: @CHART@ */
  @PU@_SINGULAR_PIVOT = 2,        /* D̃ on the pivot inputs singular to working precision */
  @PU@_SINGULAR_DECOUPLING = 3,   /* B (the dependent outputs' decoupling) singular to working precision */
  @PU@_NON_FINITE = 4,            /* a non-finite intermediate or input (a pole of the formulas) */
  @PU@_ABI_DIMENSIONS = 20,       /* qsfv_controller_eval: n, m or nyd do not fit */
  @PU@_ABI_PARAMS = 21,           /* qsfv_controller_eval: parameters differ from the baked ones */
  @PU@_ABI_GAINS = 22,            /* qsfv_controller_eval: gains differ from the baked ones */
  @PU@_ABI_NO_MEMORY = 23         /* qsfv_controller_init (integral action): no memory for the context */
};

/* The exact QSF: u (NU values) and, unless z is NULL, z̃ (NZ values) from the state x (NX values),
 * the reference derivatives yd (NU × NYD, row-major) and the integral states xi (NU values, ξ_i =
 * ∫ e_i dt on the chains with integral action; NULL: all 0; ignored without integral action).
 * Returns @PU@_OK, or a status above;
 * on any status other than OK, u and z are not to be used (they may be partly written). Reentrant:
 * no state, no globals that change, no heap. Stack: the recorded temporaries, a few KB at -O2 and
 * far more at -O0 (qsfv's docs/export.md lists measured values; check yours with -fstack-usage). */
int @P@_eval(const @R@* x, const @R@* yd, const @R@* xi, @R@* u, @R@* z);
@INTEGRATE_DECL@

/* A sentence for a status. */
const char* @P@_status_text(int status);

#ifdef __cplusplus
}
#endif

#endif /* @PU@_H */
)C";


/// G(x) (column-major, n × m) and the chart values recorded at x0.
struct ExtraTapes {
  trace::Tape g_tape, chart_tape;
  std::vector<trace::Sym> g, chart;
};
template <typename Model>
void record_g_and_chart(const Model& model, const models::Vec<double, Model::n>& x0, ExtraTapes& t) {
  constexpr int n = Model::n, m = Model::m;
  {
    // On jets of order 0, as QsfEvaluator::g_matrix evaluates it: the same operations in the same order.
    using J = core::Jet<trace::Sym, 0>;
    trace::Recording rec(t.g_tape);
    models::Vec<J, n> x;
    for (int i = 0; i < n; ++i) x(i) = J(trace::Sym::input(i, x0(i)));
    const models::Mat<J, n, m> G = model.G(x);
    for (int c = 0; c < m; ++c)
      for (int i = 0; i < n; ++i) t.g.push_back(G(i, c).a[0]);
  }
  trace::Recording rec(t.chart_tape);
  models::Vec<trace::Sym, n> x;
  for (int i = 0; i < n; ++i) x(i) = trace::Sym::input(i, x0(i));
  const auto c = model.chart_values(x);
  t.chart.assign(c.begin(), c.end());
}

/// The sizes the glue needs, from the structure and what the recorded constrained stage reads.
struct ExportSizes {
  int nv1 = 0, nyd = 0, nz = 0;
};
/// Independent row a reads y_d^(k) for k < r_a (z̃) and r_a ≤ k < r_a + NV1 (v₁), dependent row i for k ≤ ρ_i.
template <int n, int m>
ExportSizes export_sizes(const Structure& S, const Elimination<m>& E, const trace::Emitted& constrained) {
  ExportSizes z;
  const int pbase = n + n * m, lubase = pbase + m * m, v1base = lubase + m * m;  // the constrained stage's inputs
  for (int idx : constrained.inputs_read)
    if (idx >= v1base) z.nv1 = std::max(z.nv1, (idx - v1base) / m + 1);
  // The glue writes x, G, and of P, LU and v₁ only the S0 × S0 blocks and S0 × NV1: nothing else may be read.
  for (int idx : constrained.inputs_read) {
    const int block = idx < pbase ? 0 : idx < lubase ? pbase : idx < v1base ? lubase : v1base;
    const int row = (idx - block) % m, col = (idx - block) / m;
    if (block != 0 && (row >= E.s0 || (block != v1base && col >= E.s0)))
      throw std::logic_error("export: the recorded constrained stage reads input " + std::to_string(idx) +
                             ", which the exported glue does not write");
  }
  for (int a = 0; a < E.s0; ++a) z.nyd = std::max(z.nyd, E.r[static_cast<std::size_t>(a)] + z.nv1);
  for (int i : S.dependent) z.nyd = std::max(z.nyd, S.orders[static_cast<std::size_t>(i)] + 1);
  for (int k : S.orders) z.nz += k;
  return z;
}

/// Step 2 for the independent rows as straight-line C: z̃ (the first r errors) and the v₁ coefficients
/// v₁^(k)/k! by the companion recursion e^(r) = k_I ξ + Σ_c K_c e^(c) (5.22), (6.16), with the
/// window e^(k) … e^(k+r−1) in named scalars. The loop it unrolls kept the window in an array, and
/// GCC's SLP vectorizer read two of its entries as one 16-byte load right after their 8-byte stores:
/// a failed store-to-load forwarding per step (8 % of the largest model's call; docs/export.md). The operations and
/// their order are the evaluator's (so the export rounds alike).
template <int m>
std::string v1_function(const Elimination<m>& E, const std::vector<int>& zoff, int nyd, int nv1) {
  std::string c = "static void v1_coefficients(const @R@* dv, const @R@* yd, const @R@* xi, @R@* z, @R@* v1n) {\n";
  if (E.s0 == 0) return c + "  (void)dv, (void)yd, (void)xi, (void)z, (void)v1n;\n}\n";
  c += "  @R@ xk, ez";
  for (int k = 0; k < E.rmax; ++k) c += ", e" + std::to_string(k);
  c += ";\n";
  const auto at = [](const char* a, int idx) { return std::string(a) + "[" + std::to_string(idx) + "]"; };
  for (int a = 0; a < E.s0; ++a) {
    const int i = E.rows[static_cast<std::size_t>(a)], r = E.r[static_cast<std::size_t>(a)];
    const std::string row = std::to_string(i);
    c += "  /* output " + row + ", r = " + std::to_string(r) + "; xk = ξ^(k) along the closed loop: ξ̇ = e, so ξ^(k+1) = e^(k) */\n";
    c += "  xk = xi ? " + at("xi", i) + " : 0;\n";
    for (int k = 0; k < r; ++k)
      c += "  " + at("z", zoff[static_cast<std::size_t>(i)] + k) + " = e" + std::to_string(k) + " = " + at("dv", a + k * m) +
           " * k_fact[" + std::to_string(k) + "] - " + at("yd", i * nyd + k) + ";\n";
    for (int k = 0; k < nv1; ++k) {
      c += "  ez = k_int[" + row + "] * xk;\n ";
      for (int q = 0; q < r; ++q) c += " ez += k_gain[" + row + "][" + std::to_string(q) + "] * e" + std::to_string(q) + ";";
      c += "\n  " + at("v1n", a + k * m) + " = (" + at("yd", i * nyd + r + k) + " + ez) / k_fact[" + std::to_string(k) + "];\n";
      c += "  xk = e0;";
      for (int q = 0; q + 1 < r; ++q) c += " e" + std::to_string(q) + " = e" + std::to_string(q + 1) + ";";
      c += " e" + std::to_string(r - 1) + " = ez;\n";
    }
  }
  return c + "}\n";
}

/// The model's constants and tables of the glue (kGlue's names).
template <typename Model, int N>
std::string model_tables(const QsfEvaluator<Model, N>& ev, const Elimination<Model::m>& E, const ExportSizes& z,
                         bool single) {
  constexpr int n = Model::n, m = Model::m;
  const Structure& S = ev.structure();
  std::vector<int> piv(E.pivots.begin(), E.pivots.begin() + E.s0), zoff;
  std::vector<double> fact;
  for (int k = 0, off = 0; k < m; off += S.orders[static_cast<std::size_t>(k)], ++k) zoff.push_back(off);
  for (int k = 0; k <= std::max(N, z.nv1); ++k) fact.push_back(factorial(k));
  int ng = 0;
  std::string gains = "{";
  std::vector<double> k_int(m, 0.0);
  std::vector<int> has_int(m, 0);
  for (int i = 0; i < m; ++i) {
    std::vector<double> g(N, 0.0);
    const Eigen::VectorXd gi = ev.gains(i);  // [k_I (with integral action), K_i0, …, K_i,ρ−1]
    const int rho = S.orders[static_cast<std::size_t>(i)], off = static_cast<int>(gi.size()) - rho;
    for (int k = 0; k < rho; ++k) g[static_cast<std::size_t>(k)] = gi(off + k);
    if (ev.has_integral(i)) k_int[static_cast<std::size_t>(i)] = gi(0), has_int[static_cast<std::size_t>(i)] = 1;
    ng += static_cast<int>(gi.size());
    gains += (i ? ", " : "") + reals(g, single);
  }
  gains += "}";
  const std::size_t ndep = S.dependent.size();
  std::string s = "enum {\n  NX = " + std::to_string(n) + ", NU = " + std::to_string(m) + ", NJ = " + std::to_string(N) +
                  ", NYD = " + std::to_string(z.nyd) + ", NZ = " + std::to_string(z.nz) + ", NV1 = " + std::to_string(z.nv1) +
                  ",\n  S0 = " + std::to_string(E.s0) + ", NDEP = " + std::to_string(ndep) + ", NFREE = " +
                  std::to_string(E.nfree) + ", NP = " + std::to_string(ev.model().params().size()) + ", NG = " +
                  std::to_string(ng) + ",\n  NDRIFT = NU * (NJ + 1) + NU * NU, NCIN = NX + NX * NU + 2 * NU * NU + NU * (NJ + 1),\n"
                  "  NCOUT = NU * (NJ + 1) + NU * NU + NU * (NU + 1)\n};\n\n";
  s += "/* pivot input of each independent row (v1_coefficients names the rows); dependent outputs; orders ρ; z̃ offsets */\n";
  s += "static const int k_pivot[" + size_of(piv.size()) + "] = " + int_array(piv) + ";\n";
  s += "static const int k_dep[" + size_of(ndep) + "] = " + int_array(S.dependent) + ";\n";
  s += "static const int k_rho[NU] = " + int_array(S.orders) + ";\n";
  s += "static const int k_zoff[NU] = " + int_array(zoff) + ";\n";
  s += "static const @R@ k_fact[" + std::to_string(fact.size()) + "] = " + reals(fact, single) + ";\n";
  s += "/* chain gains: e_i^(ρ_i) = Σ_k k_gain[i][k] e_i^(k) (5.22), (6.16) */\n";
  s += "static const @R@ k_gain[NU][NJ] = " + gains + ";\n";
  s += "/* integral action: e_i^(ρ_i) = k_int[i] ξ_i + Σ_k k_gain[i][k] e_i^(k), ξ̇_i = e_i (0: none) */\n";
  s += "static const @R@ k_int[NU] = " + reals(k_int, single) + ";\n";
  if (ev.has_integral()) s += "static const int k_has_int[NU] = " + int_array(has_int) + ";\n";
  return s + "\n" + v1_function(E, zoff, z.nyd, z.nv1);
}


/// ts[2 i] = sin x_i, ts[2 i + 1] = cos x_i for the coordinates the recorded functions read them of.
struct TrigFunction {
  std::string code;
  int calls = 0;  ///< sin/cos calls in it
};
inline TrigFunction trig_function(std::initializer_list<const trace::Emitted*> fns, bool single) {
  std::set<int> sin_of, cos_of;
  for (const trace::Emitted* e : fns) {
    sin_of.insert(e->sin_of.begin(), e->sin_of.end());
    cos_of.insert(e->cos_of.begin(), e->cos_of.end());
  }
  const std::string f = single ? "f" : "";
  std::string s = "/* sin and cos of the state coordinates, once per call (the recorded functions read ts) */\n"
                  "static void trig(const @R@* x, @R@* ts) {\n";
  for (int i : sin_of) s += "  ts[" + std::to_string(2 * i) + "] = sin" + f + "(x[" + std::to_string(i) + "]);\n";
  for (int i : cos_of) s += "  ts[" + std::to_string(2 * i + 1) + "] = cos" + f + "(x[" + std::to_string(i) + "]);\n";
  if (sin_of.empty() && cos_of.empty()) s += "  (void)x, (void)ts;\n";
  return {s + "}\n", static_cast<int>(sin_of.size() + cos_of.size())};
}

/// The chart test around the recorded chart values (|c_k| ≥ min_k; NaN fails it).
template <typename Model>
std::string chart_test(const std::string& prefix, const trace::Emitted& chart, bool single) {
  if (Model::chart_bounds.empty())
    return "static int chart_test(const @R@* x, const @R@* ts) {\n  (void)x, (void)ts;\n  return @PU@_OK;\n}\n";
  std::string s = chart.code + "\nstatic int chart_test(const @R@* x, const @R@* ts) {\n  @R@ c[" +
                  std::to_string(Model::chart_bounds.size()) + "];\n  " + prefix + "_chart(x, ts, c);\n";
  for (std::size_t k = 0; k < Model::chart_bounds.size(); ++k)
    s += "  if (!(fabs@F@(c[" + std::to_string(k) + "]) >= " + number(Model::chart_bounds[k].min) + (single ? "f" : "") +
         ")) return @PU@_CHART; /* " + Model::chart_bounds[k].why + " */\n";
  return s + "  return @PU@_OK;\n}\n";
}

/// Text for a C comment: no "*/" ends it early (a command line may hold one).
inline std::string comment_safe(std::string s) {
  for (std::size_t at = s.find("*/"); at != std::string::npos; at = s.find("*/", at)) s.replace(at, 2, "* /");
  return s;
}

/// The header comment of both files: what was exported, with which numbers, by what.
template <typename Model, int N>
std::string provenance_comment(const QsfEvaluator<Model, N>& ev, const ExportOptions& o, const std::string& file,
                               const std::string& counts) {
  const Structure& S = ev.structure();
  std::string s = "/* " + file + " — the exact quasi-static feedback (QSF) of qsfv model '" + Model::name + "', output '" +
                  o.output_name + "', as standalone C99 in " + (o.single ? "float" : "double") +
                  ".\n * Generated by qsfv " + o.version + " (verify --export); do not edit: export again.\n *\n";
  s += " * structure: orders rho = " + int_array(S.orders) + ", independent outputs " + int_array(S.independent) +
       " (pivot inputs " + int_array(S.pivot_inputs) + "), dependent outputs " + int_array(S.dependent) + " (free inputs " +
       int_array(S.free_inputs) + "), jet order " + std::to_string(N) + "\n * parameters:";
  for (const auto& [k, v] : ev.model().params()) s += " " + k + " = " + number(v);
  s += std::string("\n * gains (e_i^(rho_i) = sum_k g_ik e_i^(k)") + (ev.has_integral() ? "; with integral action k_I xi_i first" : "") + "):";
  for (int i = 0; i < Model::m; ++i) {
    const Eigen::VectorXd g = ev.gains(i);
    s += " chain " + std::to_string(i) + " " + reals(std::vector<double>(g.data(), g.data() + g.size()), false) + (i + 1 < Model::m ? ";" : "");
  }
  s += "\n * x = [";
  for (std::size_t k = 0; k < o.states.size(); ++k) s += (k ? ", " : "") + o.states[k];
  s += "]\n * u = [";
  for (std::size_t k = 0; k < o.inputs.size(); ++k) s += (k ? ", " : "") + o.inputs[k];
  s += "]\n";
  for (const std::string& line : o.provenance) s += " * " + line + "\n";
  return comment_safe(s + " * " + counts) + "\n */\n";
}

}  // namespace export_detail

/// The QSF of `ev` (its model, parameters, structure and gains) as qsf_<model>.h / .c.
/// With integral action the QSF takes ξ and the file adds qsf_<model>_integrate and the ABI-2 entry
/// points (the state in a context). @throws std::domain_error for a constant beyond float.
template <typename Model, int N>
ExportedQsf export_c(const QsfEvaluator<Model, N>& ev, const ExportOptions& o) {
  using namespace export_detail;
  constexpr int n = Model::n, m = Model::m;
  const trace::CReal real = o.single ? trace::CReal::f32 : trace::CReal::f64;
  const Structure& S = ev.structure();
  const Elimination<m> E = StructureAnalyzer<Model>::template make_elimination<m>(S);
  ExportedQsf ex;
  ex.stem = std::string("qsf_") + Model::name;
  const models::Vec<double, n> x0 = recording_point<n>(S);
  StageTapes st;
  record_stages(ev, x0, st);
  ExtraTapes xt;
  record_g_and_chart(ev.model(), x0, xt);
  // sin and cos of the state coordinates once per call (ts), shared by the four recorded functions.
  // The two stages return whether their outputs are finite (tested in registers: see trace::Returns).
  const trace::Emitted drift =
      trace::emit_c_function(st.drift_tape, st.drift, ex.stem + "_drift", real, n, trace::Returns::finite);
  const trace::Emitted constrained = trace::emit_c_function(st.constrained_tape, st.constrained, ex.stem + "_constrained",
                                                            real, n, trace::Returns::finite);
  const trace::Emitted g = trace::emit_c_function(xt.g_tape, xt.g, ex.stem + "_g", real, n);
  const trace::Emitted chart = trace::emit_c_function(xt.chart_tape, xt.chart, ex.stem + "_chart", real, n);
  const TrigFunction trig = trig_function({&drift, &constrained, &g, &chart}, o.single);
  const ExportSizes z = export_sizes<n, m>(S, E, constrained);
  ex.nyd = z.nyd;
  ex.nz = z.nz;
  const int trig_calls = trig.calls;
  ex.operations = drift.operations + constrained.operations + g.operations + chart.operations + trig_calls;
  ex.transcendental = drift.transcendental + constrained.transcendental + g.transcendental + chart.transcendental + trig_calls;
  const std::string counts = "recorded functions: " + std::to_string(ex.operations) + " operations (" +
                             std::to_string(ex.transcendental) + " transcendental): drift " + std::to_string(drift.operations) +
                             ", G(x) " + std::to_string(g.operations) + ", constrained " + std::to_string(constrained.operations) +
                             ", chart " + std::to_string(chart.operations) + ", sin/cos of the state " + std::to_string(trig_calls);
  std::string upper = ex.stem;
  for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  std::vector<double> abi_params, abi_gains;
  for (const auto& [k, v] : ev.model().params()) abi_params.push_back(v);
  for (int i = 0; i < m; ++i) {
    const Eigen::VectorXd gi = ev.gains(i);
    abi_gains.insert(abi_gains.end(), gi.data(), gi.data() + gi.size());
  }
  std::string states, inputs;
  for (std::size_t k = 0; k < o.states.size(); ++k) states += (k ? ", " : "") + o.states[k];
  for (std::size_t k = 0; k < o.inputs.size(); ++k) inputs += (k ? ", " : "") + o.inputs[k];
  std::string chart_text;
  for (const auto& b : Model::chart_bounds) chart_text += std::string(chart_text.empty() ? "" : "; ") + b.why;
  const std::vector<std::pair<std::string, std::string>> values = {
      {"@INTEGRATE_DECL@", ev.has_integral() ? kIntegrateDecl : ""},  // first: it holds @P@ and @R@
      {"@PU@", upper}, {"@P@", ex.stem}, {"@R@", o.single ? "float" : "double"}, {"@F@", o.single ? "f" : ""},
      {"@MODEL@", Model::name}, {"@ABI@", ev.has_integral() ? "2" : "1"}, {"@OUTPUT@", o.output_name}, {"@VERSION@", "qsfv " + o.version + " export"},
      {"@ABI_PARAMS@", reals(abi_params, false)}, {"@ABI_GAINS@", reals(abi_gains, false)},
      {"@NX@", std::to_string(n)}, {"@NU@", std::to_string(m)}, {"@NYD@", std::to_string(z.nyd)},
      {"@NZ@", std::to_string(z.nz)}, {"@STATES@", states}, {"@INPUTS@", inputs},
      {"@CHART@", chart_text.empty() ? "none (the model has no chart bounds)" : chart_text},
};
  ex.header = fill(provenance_comment(ev, o, ex.stem + ".h", counts) + kHeader, values);
  ex.source = fill(provenance_comment(ev, o, ex.stem + ".c", counts) + "#include <math.h>\n\n#include \"" + ex.stem +
                       ".h\"\n\n" + model_tables(ev, E, z, o.single) + "\n" + trig.code + "\n" + chart_test<Model>(ex.stem, chart, o.single) +
                       "\n" + drift.code + "\n" + g.code + "\n" + constrained.code + kGlue +
                       kAbiCommon + (ev.has_integral() ? std::string(kIntegrate) + kAbiStateful : std::string(kAbi)),
                   values);
  return ex;
}
}  // namespace qsf
