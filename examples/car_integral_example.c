/* examples/car_integral_example.c — a controller with state behind qsfv's C ABI version 2: the
 * kinematic car's QSF (5.17)–(5.18) with integral action on both chains, written by hand as flight
 * code would be: the integral states ξ_i = ∫ e_i dt live in the library's context, advanced by
 * forward Euler once per control sample (ξ += dt · e of the previous sample), as qsfv's own sampled
 * integral action does. `verify --model car --scenario circle-on-track --integral --control-rate 50
 * --controller build/examples/libcar_integral_example.so` passes `agreement` (and `--isolate` too).
 *
 * Compiled with -DQSFV_PLANT_STALE_RESET it becomes car_stale_reset_faulty_example: reset forgets
 * the previous sample but keeps ξ, so a context reused for a second run starts it with the first
 * run's integral state — the defect verify's reset between runs exposes.
 *
 * Augmented chains (verify --integral): ζ1 = [ξ1, e1], ζ2 = [ξ2, e2, ė2, ë2]; gains
 * [g10, g11 | g20, g21, g22, g23] with ė1 = g10 ξ1 + g11 e1 and e2''' = g20 ξ2 + g21 e2 + g22 ė2 + g23 ë2.
 */
#include "qsfv/external_controller.h"

#include <math.h>
#include <stdlib.h>

typedef struct {
  double l, g[6];
  double xi[2], e_prev[2];
  int has_prev;
} car_integral_t;

static const qsfv_controller_info_t info = {QSFV_CONTROLLER_ABI_STATEFUL, "car", "", 4, 2,
#ifdef QSFV_PLANT_STALE_RESET
                                            "car (5.17)-(5.18) with integral action, by hand; reset keeps xi (planted fault)"
#else
                                            "car (5.17)-(5.18) with integral action, by hand"
#endif
};

const qsfv_controller_info_t* qsfv_controller_info(void) { return &info; }

int qsfv_controller_init(const double* params, int np, const double* gains, int ng, void** context) {
  if (np != 1 || ng != 6) return 2;  /* [l]; two augmented chains of lengths 2 and 4 */
  car_integral_t* c = calloc(1, sizeof *c);
  if (!c) return 3;
  c->l = params[0];
  for (int i = 0; i < 6; ++i) c->g[i] = gains[i];
  *context = c;
  return 0;
}

int qsfv_controller_reset(void* context) {
  car_integral_t* c = context;
#ifndef QSFV_PLANT_STALE_RESET
  c->xi[0] = c->xi[1] = 0.0;
#endif
  c->e_prev[0] = c->e_prev[1] = 0.0;
  c->has_prev = 0;
  return 0;
}

void qsfv_controller_destroy(void* context) { free(context); }

int qsfv_controller_step(void* context, double t, double dt, const double* x, int n, const double* yd, int nyd, double* u, int m) {
  (void)t;
  car_integral_t* c = context;
  if (n != 4 || m != 2 || nyd < 4 || !(dt >= 0)) return 2;
  if (c->has_prev) c->xi[0] += dt * c->e_prev[0], c->xi[1] += dt * c->e_prev[1];  /* ξ_k = ξ_{k-1} + dt e_{k-1} */
  const double l = c->l, *g = c->g, *r1 = yd, *r2 = yd + nyd;
  const double th = x[2], ph = x[3];
  const double ct = cos(th), st = sin(th), cp = cos(ph), sp = sin(ph);
  /* chain 1 with ξ1: δ1 = ẏ1 demanded and its derivatives along the loop (ξ̇1 = e1, ė1 = δ1 − ṙ1) */
  const double e1 = x[0] - r1[0];
  const double d1 = r1[1] + g[0] * c->xi[0] + g[1] * e1;
  const double e1dot = d1 - r1[1];
  const double d1dot = r1[2] + g[0] * e1 + g[1] * e1dot;
  const double d1ddot = r1[3] + g[0] * e1dot + g[1] * (d1dot - r1[2]);
  if (fabs(d1) < 1e-12 || fabs(ct) < 1e-12 || fabs(cp) < 1e-12) return 1; /* the singular set of (5.18) */
  const double v = d1 / ct;                                                  /* (5.17) */
  /* chain 2 with ξ2 */
  const double thdot = v * tan(ph) / l;
  const double e2 = x[1] - r2[0];
  const double e2dot = d1 * tan(th) - r2[1];
  const double e2ddot = d1dot * tan(th) + d1 * thdot / (ct * ct) - r2[2];
  const double d2 = r2[3] + g[2] * c->xi[1] + g[3] * e2 + g[4] * e2dot + g[5] * e2ddot;
  const double num = d2 * l * l * cp * cp * pow(ct, 5) - d1ddot * st * l * l * cp * cp * pow(ct, 4) -
                     3.0 * ct * ct * sp * cp * l * d1 * d1dot + 3.0 * cp * cp * st * d1 * d1 * d1 - 3.0 * d1 * d1 * d1 * st;
  u[0] = v;
  u[1] = num / (l * d1 * d1 * ct * ct); /* (5.18) */
  c->e_prev[0] = e1, c->e_prev[1] = e2;
  c->has_prev = 1;
  return 0;
}
