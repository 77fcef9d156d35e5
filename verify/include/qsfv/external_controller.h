/* qsfv/external_controller.h — the C ABI of a controller that qsfv verifies against its exact QSF
 * (`verify --model M --controller libctrl.so`, README "External controllers").
 *
 * A shared library implements two functions with C linkage. No qsfv types: generated code
 * (e.g. MATLAB Coder output) is wrapped in a few lines. All arrays are plain doubles:
 *
 *   x       the state, n values, in the model's coordinates and units (README "Models")
 *   yd      the reference and its derivatives, row-major m × nyd: yd[i*nyd + k] = y_d,i^(k)(t)
 *   params  the controller's model parameters, np values in the model's order: car [l];
 *           pvtol [eps, g]; quadrotor [mass, J1, J2, J3, g]; sls [m_Q, m_L, m_C, L, J1, J2, J3, g]
 *   gains   the chain gains, chain after chain (ng = sum of the chain orders): chain i's error
 *           e_i = y_i − y_d,i obeys e_i^(r_i) = g_i0 e_i + g_i1 ė_i + … (g = qsf::chain_gains)
 *   u       output: the m inputs
 *
 * Return 0 on success; any other value is an error that verify reports with the time and state
 * (the run stops there). Outputs that are NaN or infinite are reported the same way.
 * qsfv_controller_info must return a pointer to a static struct (never freed).
 *
 * ABI version 2 — controllers with state (integrators, filters, estimators): a library whose info
 * says abi = QSFV_CONTROLLER_ABI_STATEFUL exports, instead of qsfv_controller_eval, the four
 * functions below. verify creates a context with the run's parameters and gains (init), resets it
 * before each run (reset; a context may serve several runs one after another), calls step once per
 * control sample of the sampled loop with dt = the time since the previous step (0 at the first
 * step after reset), and destroys it at the end. All state lives in the context: the same library
 * serves several contexts (campaign threads), one call at a time. With integral action
 * (verify --integral) the gains are those of the augmented chains, ξ_i's gain first in each chain
 * (ng = Σ (r_i + 1)). A stateful controller runs in the sampled loop only (verify --control-rate):
 * the continuous loop's solver evaluates the input at trial states and goes back in time.
 */
#ifndef QSFV_EXTERNAL_CONTROLLER_H
#define QSFV_EXTERNAL_CONTROLLER_H

#ifdef __cplusplus
extern "C" {
#endif

#define QSFV_CONTROLLER_ABI 1          /* stateless: qsfv_controller_eval */
#define QSFV_CONTROLLER_ABI_STATEFUL 2 /* with a context: init, reset, step, destroy */

typedef struct qsfv_controller_info_t {
  int abi;              /* QSFV_CONTROLLER_ABI */
  const char* model;    /* a qsfv model name: "car", "sls", … */
  const char* output;   /* the flat output it controls (e.g. "centre"); "" = the model's default */
  int n, m;             /* state and input dimensions */
  const char* version;  /* free text: the controller's version or generator */
} qsfv_controller_info_t;

const qsfv_controller_info_t* qsfv_controller_info(void);

int qsfv_controller_eval(double t, const double* x, int n, const double* yd, int nyd, const double* params, int np,
                         const double* gains, int ng, double* u, int m);

/* ABI 2: *context receives the controller's state (allocated by the library); 0 on success. */
int qsfv_controller_init(const double* params, int np, const double* gains, int ng, void** context);
/* ABI 2: the state as after init; 0 on success. */
int qsfv_controller_reset(void* context);
/* ABI 2: one control sample: u from (t, x, yd) and the state, which it then advances. */
int qsfv_controller_step(void* context, double t, double dt, const double* x, int n, const double* yd, int nyd, double* u,
                         int m);
/* ABI 2: frees the context. */
void qsfv_controller_destroy(void* context);

#ifdef __cplusplus
}
#endif

#endif /* QSFV_EXTERNAL_CONTROLLER_H */
