/* tests/hostile_libs/hostile_controller.c — controller libraries that misbehave the way real
 * flight code can, for the hostile-input suite (tests/hostile_input_test.cpp, "Libraries").
 *
 * The controller itself is the car's closed form (examples/car_closed_form_example.c, included
 * under another name), so every library runs a correct loop until its planted behaviour, chosen
 * with -DQSFV_HOSTILE=N:
 *   1 exit0_eval   exit(0) in eval from t = 0.5 s
 *   2 exit1_eval   exit(1) in eval from t = 0.5 s
 *   3 exit0_ctor   exit(0) in a constructor (while loading)
 *   4 racy         not thread-safe: a second thread entering eval while one is inside fails it
 *   5 chatty       prints to stdout in its constructor and in every eval
 *   6 forker       forks a process that sleeps 60 s in each of its first 3 calls
 *   7 status_t0    returns status 5 from the first call (t = 0)
 *   8 nan_t0       returns NaN from the first call
 *   9 slow_ctor    its constructor takes 0.3 s
 *  10 hang_t0      never returns, from the first call
 */
#define qsfv_controller_eval car_closed_form_eval
#include "../../examples/car_closed_form_example.c"
#undef qsfv_controller_eval

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include <unistd.h>

int qsfv_controller_eval(double t, const double* x, int n, const double* yd, int nyd, const double* params, int np,
                         const double* gains, int ng, double* u, int m);

#if QSFV_HOSTILE == 3 || QSFV_HOSTILE == 5 || QSFV_HOSTILE == 9
__attribute__((constructor)) static void hostile_constructor(void) {
#if QSFV_HOSTILE == 3
  exit(0);
#elif QSFV_HOSTILE == 5
  printf("hostile: hello from the constructor\n");
#else
  usleep(300000);
#endif
}
#endif

#if QSFV_HOSTILE == 4
static volatile int inside = 0; /* deliberately not atomic: the library is not thread-safe */
#endif
#if QSFV_HOSTILE == 6
static int forked = 0;
#endif

int qsfv_controller_eval(double t, const double* x, int n, const double* yd, int nyd, const double* params, int np,
                         const double* gains, int ng, double* u, int m) {
#if QSFV_HOSTILE == 1
  if (t >= 0.5) exit(0);
#elif QSFV_HOSTILE == 2
  if (t >= 0.5) exit(1);
#elif QSFV_HOSTILE == 4
  if (inside) return 9;
  inside = 1;
  const struct timespec pause = {0, 200000}; /* 0.2 ms inside: threads that overlap meet here */
  nanosleep(&pause, 0);
  const int rc = car_closed_form_eval(t, x, n, yd, nyd, params, np, gains, ng, u, m);
  inside = 0;
  return rc;
#elif QSFV_HOSTILE == 5
  printf("hostile: eval at t = %g\n", t);
#elif QSFV_HOSTILE == 6
  if (forked < 3) {
    ++forked;
    if (fork() == 0) {
      sleep(60);
      _exit(0);
    }
  }
#elif QSFV_HOSTILE == 7
  (void)t;
  return 5;
#elif QSFV_HOSTILE == 8
  u[0] = u[1] = NAN;
  return 0;
#elif QSFV_HOSTILE == 10
  for (;;) sleep(1);
#endif
  return car_closed_form_eval(t, x, n, yd, nyd, params, np, gains, ng, u, m);
}
