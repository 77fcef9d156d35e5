/* examples/car_closed_form_example.c — the kinematic car's QSF written by hand from the
 * thesis's closed form (5.17)–(5.18), behind qsfv's C ABI: what wrapping generated flight code
 * looks like. Built by CMake as a shared library; `verify --model car --controller
 * build/examples/libcar_closed_form_example.so` passes `agreement`.
 *
 * Compiled with -DQSFV_PLANT_SIGN_ERROR it becomes car_sign_error_faulty_example: one sign flipped
 * in one term of (5.18), the kind of typo a hand port makes; verify rejects it, naming γ_φ and the
 * worst state.
 *
 * Compiled with -DQSFV_FAULT=1…4 it fails from t = 2 s on, as flight code can: 1 writes through a
 * null pointer (car_crash_faulty_example: only `--isolate` survives it), 2 never returns
 * (car_hang_faulty_example: `--isolate` kills it after --isolate-timeout), 3 returns NaN
 * (car_nan_faulty_example), 4 returns status 7 (car_status_faulty_example).
 *
 * x = [y1, y2, θ, φ], u = [v, γ_φ], params = [l], gains = [k1 | k21, k22, k23] (chain 1 of order 1,
 * chain 2 of order 3; e^(r) = Σ g_k e^(k)), yd row-major 2 × nyd (derivatives 0 … 3 used).
 */
#include "qsfv/external_controller.h"

#include <math.h>
#ifdef QSFV_FAULT
#include <unistd.h>
#endif

static const qsfv_controller_info_t info = {QSFV_CONTROLLER_ABI, "car", "", 4, 2,
#if defined(QSFV_PLANT_SIGN_ERROR)
                                            "car (5.17)-(5.18) by hand, with a sign error planted in (5.18)"
#elif defined(QSFV_FAULT)
                                            "car (5.17)-(5.18) by hand, failing from t = 2 s (planted fault)"
#else
                                            "car (5.17)-(5.18) by hand"
#endif
};

const qsfv_controller_info_t* qsfv_controller_info(void) { return &info; }

int qsfv_controller_eval(double t, const double* x, int n, const double* yd, int nyd, const double* params, int np,
                         const double* gains, int ng, double* u, int m) {
#ifdef QSFV_FAULT
  if (t >= 2.0) {
    if (QSFV_FAULT == 1) {
      int* volatile nowhere = 0;
      *nowhere = 1; /* the crash: a null pointer, as from a missing initialisation */
    }
    if (QSFV_FAULT == 2)
      for (;;) sleep(1); /* the hang */
    if (QSFV_FAULT == 3) {
      u[0] = u[1] = NAN;
      return 0;
    }
    if (QSFV_FAULT == 4) return 7;
  }
#else
  (void)t;
#endif
  if (n != 4 || m != 2 || np != 1 || ng != 4 || nyd < 4) return 2;
  const double l = params[0], k1 = gains[0];
  const double* r1 = yd;        /* y_d,1 and its derivatives */
  const double* r2 = yd + nyd;  /* y_d,2 */
  const double th = x[2], ph = x[3];
  const double ct = cos(th), st = sin(th), cp = cos(ph), sp = sin(ph);
  /* chain 1: δ1 = ẏ1 demanded, and its derivatives along the closed loop (ẏ1 = δ1) */
  const double e1 = x[0] - r1[0];
  const double d1 = r1[1] + k1 * e1;
  const double d1dot = r1[2] + k1 * (d1 - r1[1]);
  const double d1ddot = r1[3] + k1 * (d1dot - r1[2]);
  if (fabs(d1) < 1e-12 || fabs(ct) < 1e-12 || fabs(cp) < 1e-12) return 1; /* the singular set of (5.18) */
  const double v = d1 / ct;                                                  /* (5.17) */
  /* chain 2: y2 and its derivatives from the kinematics */
  const double thdot = v * tan(ph) / l;
  const double e2 = x[1] - r2[0];
  const double e2dot = d1 * tan(th) - r2[1];
  const double e2ddot = d1dot * tan(th) + d1 * thdot / (ct * ct) - r2[2];
  const double d2 = r2[3] + gains[1] * e2 + gains[2] * e2dot + gains[3] * e2ddot;
#ifdef QSFV_PLANT_SIGN_ERROR
  const double s4 = -3.0; /* the planted typo: +3 cos²φ sin θ δ1³ written with a minus */
#else
  const double s4 = 3.0;
#endif
  const double num = d2 * l * l * cp * cp * pow(ct, 5) - d1ddot * st * l * l * cp * cp * pow(ct, 4) -
                     3.0 * ct * ct * sp * cp * l * d1 * d1dot + s4 * cp * cp * st * d1 * d1 * d1 - 3.0 * d1 * d1 * d1 * st;
  u[0] = v;
  u[1] = num / (l * d1 * d1 * ct * ct); /* (5.18) */
  return 0;
}
