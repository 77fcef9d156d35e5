/* tests/hostile_libs/hostile_stateful.c — stateful controllers (ABI 2) whose reset misbehaves, for
 * tests/verify_external_stateful_test.cpp. The controller is examples/car_integral_example.c
 * (included under another name for its reset), chosen with -DQSFV_HOSTILE=N:
 *   1 reset_fail   qsfv_controller_reset returns status 5
 *   2 reset_crash  qsfv_controller_reset writes through a null pointer (only --isolate survives it)
 */
#define qsfv_controller_reset car_integral_reset
#include "../../examples/car_integral_example.c"
#undef qsfv_controller_reset

int qsfv_controller_reset(void* context);
int qsfv_controller_reset(void* context) {
#if QSFV_HOSTILE == 1
  (void)context;
  return 5;
#else
  volatile int* volatile nowhere = 0;
  *nowhere = 1; /* a store the compiler must keep */
  return car_integral_reset(context);
#endif
}
