/*
 * elgen per-agent controller API (hand-written, shipped with elgen, copied into every build).
 *
 * Runs ONE follower's event-triggered controller against a plant elgen does not own (your own
 * simulation loop, an FMU master, MuJoCo, a robot). The sizes and layouts of this build (ELGEN_P,
 * ELGEN_NX, ELGEN_NM, ELGEN_NPAR, ELGEN_NK, the work sizes) are in elgen.h, which includes this file.
 *
 *   elgen_controller c;                                   one struct per follower, caller-allocated
 *   elgen_controller_init(&c, par, k, xc0, t0, ELGEN_CTRL_SAMPLED);
 *   every sampling instant t (t0 first, then increasing):
 *     elgen_neighbour_sums(q_i, dq_i, m, q_nb, dq_nb, a, sq, sv);   or your own sums
 *     elgen_controller_step(&c, t, q_i, dq_i, sq, sv, tau, &event);
 *     apply tau to the plant until the next sampling instant (zero-order hold)
 *
 * No heap allocation, no globals: the struct holds everything (the CasADi work arrays included), so
 * the functions are reentrant: many controllers per process, any thread, one struct per controller
 * (a struct must not be used by two threads at once). The struct may be copied (e.g. to save and
 * restore the controller's state); its pointer members are scratch reassigned at every call.
 *
 * Inputs of a step (layouts as in elgen.h, 0-based):
 *   q, dq   (ELGEN_P)  the agent's measured q_i(t), q̇_i(t)
 *   sq, sv  (ELGEN_P)  the neighbour sums s_q,i = Σ_j a_ij (q_i − q_j), s_v,i = Σ_j a_ij (q̇_i − q̇_j)
 *                      over the agents j that follower i senses, the leader (j = 0, q̇_0 = 0) included
 *   par     (ELGEN_NPAR) physical parameters, k (ELGEN_NK) gains and trigger parameters (elgen.h)
 *   xc      (ELGEN_NC)   the controller's internal states: μ_i (variable_gain), Θ̂_i (adaptive),
 *                        none (constant_gain); then a dynamic or custom trigger's η_i
 *
 * What a step at t does (the event semantics of elgen_simulate, DESIGN.md §1):
 *   1. internal states (mode ELGEN_CTRL_SAMPLED): integrated from the previous call's instant t⁻ to
 *      t by Heun's rule (explicit trapezoid) with the held τ_i over [t⁻, t]:
 *        r⁻ = ẋc(t⁻) (stored at the previous call),  x̃c = xc + (t − t⁻) r⁻,
 *        xc(t) = xc + (t − t⁻)/2 · (r⁻ + ẋc(q(t), q̇(t), x̃c, s_q(t), s_v(t), τ_i)),
 *      second order in the sampling interval; exact for μ̇_i = α‖q̇_i‖² when q̇_i is linear in t.
 *      In mode ELGEN_CTRL_EXTERNAL the caller integrates xc as part of its plant's ODE with
 *      elgen_controller_rate() and hands it over with elgen_controller_set_internal() before the
 *      step; this reproduces elgen_simulate's rk4 exactly when the plant is integrated by RK4.
 *   2. the trigger f_i(t) = elgen_trigger(x, sq, sv, m, t, par, k) with the held event memory m;
 *      an event when f_i ≥ 0, and always at the first call (t0 is an event of every agent);
 *   3. at an event: τ_i and the memory are sampled and held (elgen_hold);
 *   4. returns the held τ_i (the input from t on) and whether an event happened.
 *   A second step at the same t evaluates the trigger again (after an event at t, f_i < 0 there).
 *
 * Errors (return value; the step then changes nothing: the held τ_i is written to tau, event = 0):
 *   ELGEN_CTRL_NOT_FINITE  an input (q, dq, sq, sv, xc, par, k) is NaN or infinite
 *   ELGEN_CTRL_BAD_TIME    t is not finite or is before the previous call
 *   ELGEN_CTRL_NAN         the trigger, the new input or the internal states evaluated to NaN/inf
 *   ELGEN_CTRL_UNINIT      the struct was not initialised by elgen_controller_init
 *   ELGEN_CTRL_BAD_ARG     a null pointer or an unknown mode
 */
#ifndef ELGEN_CONTROLLER_H
#define ELGEN_CONTROLLER_H

#ifdef __cplusplus
extern "C" {
#endif

#ifndef ELGEN_P
#error "include elgen.h, not elgen_controller.h"
#endif

#define ELGEN_NC (ELGEN_NX - 2 * ELGEN_P)          /* internal controller states */
#define ELGEN_DIM(n) ((n) > 0 ? (n) : 1)

#define ELGEN_CTRL_OK 0
#define ELGEN_CTRL_NOT_FINITE 1
#define ELGEN_CTRL_BAD_TIME 2
#define ELGEN_CTRL_NAN 3
#define ELGEN_CTRL_UNINIT 4
#define ELGEN_CTRL_BAD_ARG 5

#define ELGEN_CTRL_SAMPLED 0
#define ELGEN_CTRL_EXTERNAL 1

typedef struct {
  double par[ELGEN_DIM(ELGEN_NPAR)];
  double k[ELGEN_DIM(ELGEN_NK)];
  double tau[ELGEN_P];                /* held input tau_i                          */
  double mem[ELGEN_DIM(ELGEN_NM)];    /* event memory (z_i(t_k), or s_i, Y_i Θ̂_i)   */
  double xc[ELGEN_DIM(ELGEN_NC)];     /* internal states mu_i / theta_hat_i        */
  double xc_rate[ELGEN_DIM(ELGEN_NC)];/* their rate at the last call (SAMPLED)     */
  double t0, t_last;                  /* first instant, last call                  */
  double t_event;                     /* last event time                           */
  long long events;                   /* events so far, the one at t0 included     */
  int mode;                           /* ELGEN_CTRL_SAMPLED | ELGEN_CTRL_EXTERNAL  */
  int structure;                      /* the agent structure (mixed builds; else 0) */
  int nc, npar, nk;                   /* its sizes (<= the array sizes above)      */
  int started;                        /* 1 after the first step                    */
  int magic;                          /* set by elgen_controller_init              */
  int status;                         /* status of the last call                   */
  int saturate;                       /* clamp the held input to +-tau_max         */
  double tau_max[ELGEN_P];            /* (elgen_controller_set_saturation)         */
  /* CasADi work arrays of the agent functions (scratch) */
  const double* arg[ELGEN_CTRL_SZ_ARG];
  double* res[ELGEN_CTRL_SZ_RES];
  long long iw[ELGEN_DIM(ELGEN_CTRL_SZ_IW)];
  double w[ELGEN_DIM(ELGEN_CTRL_SZ_W)];
} elgen_controller;

/* Sizes of this build: out[0..5] = p, nc, nm, npar, nk, sizeof(elgen_controller) (mixed builds: the
   largest nc, npar, nk; elgen_controller_structure_sizes gives those of structure s). */
void elgen_controller_structure_sizes(int s, long long* out);
void elgen_controller_sizes(long long* out);

/* par (ELGEN_NPAR), k (ELGEN_NK), xc0 (ELGEN_NC; NULL = zeros), the first instant t0, the mode. */
int elgen_controller_init(elgen_controller* c, const double* par, const double* k, const double* xc0,
                          double t0, int mode);
/* The same for an agent of structure s of a mixed build (elgen.h lists the structures; par, k, xc0 with
   that structure's sizes); s = 0 in a homogeneous build. ELGEN_CTRL_BAD_ARG for an unknown s. */
int elgen_controller_init_structure(elgen_controller* c, int s, const double* par, const double* k,
                                    const double* xc0, double t0, int mode);

/* One sampling instant; tau (ELGEN_P) receives the held input, *event 1 if an event happened. */
int elgen_controller_step(elgen_controller* c, double t, const double* q, const double* dq,
                          const double* sq, const double* sv, double* tau, int* event);

/* ẋc for the ODE of a plant that integrates the internal states itself (ELGEN_CTRL_EXTERNAL):
   xc_dot (ELGEN_NC) at (t, q, dq, xc, sq, sv) with the held input and memory of c (t and the memory
   enter only a dynamic or custom trigger's own state η, the last internal state). */
int elgen_controller_rate(elgen_controller* c, double t, const double* q, const double* dq, const double* xc,
                          const double* sq, const double* sv, double* xc_dot);

/* Saturation: every held input sampled from now on is clamped to |tau_k| <= tau_max[k] (ELGEN_P entries,
   each > 0, else ELGEN_CTRL_BAD_ARG); NULL turns it off. Off after elgen_controller_init. The paper's
   theorems assume no saturation. */
int elgen_controller_set_saturation(elgen_controller* c, const double* tau_max);

/* Replace the internal states (e.g. integrated by the caller); NOT_FINITE leaves them unchanged. */
int elgen_controller_set_internal(elgen_controller* c, const double* xc);

/* Read access: held input, memory, internal states (each a pointer into c). */
const double* elgen_controller_tau(const elgen_controller* c);
const double* elgen_controller_memory(const elgen_controller* c);
const double* elgen_controller_internal(const elgen_controller* c);
long long elgen_controller_events(const elgen_controller* c);

/* s_q,i and s_v,i from m neighbours: q_nb, dq_nb (m, ELGEN_P) row-major (dq_nb NULL: all at rest,
   e.g. the leader alone), weights a (m). The sums run in the given order (the same arithmetic as
   elgen_simulate's CSR loop when the neighbours are given in CSR order). */
void elgen_neighbour_sums(const double* q_i, const double* dq_i, long long m, const double* q_nb,
                          const double* dq_nb, const double* a, double* sq, double* sv);

/* A whole fleet in one call: n controllers c[0..n-1] (follower i+1 is c[i]), measured states
   q, dq (n, ELGEN_P), the leader position q0 (ELGEN_P, at rest), the CSR adjacency over the n+1
   vertices of elgen_problem (row 0 ignored), and one step of every controller at t. tau (n,
   ELGEN_P) and event (n) receive each follower's held input and event flag. Returns the first
   non-zero status (the other controllers still step) and its follower index in *bad_agent (-1). */
int elgen_controllers_step(elgen_controller* c, long long n, double t, const double* q, const double* dq,
                           const double* q0, const long long* indptr, const long long* indices,
                           const double* weights, double* tau, int* event, long long* bad_agent);

/* ẋc of the whole fleet for ELGEN_CTRL_EXTERNAL: states q, dq (n, ELGEN_P), xc (n, ELGEN_NC; a follower
   with fewer internal states uses the first entries of its row), the
   neighbour sums formed from them as in elgen_controllers_step; xc_dot (n, ELGEN_NC). */
int elgen_controllers_rate(elgen_controller* c, long long n, double t, const double* q, const double* dq, const double* xc,
                           const double* q0, const long long* indptr, const long long* indices,
                           const double* weights, double* xc_dot, long long* bad_agent);

#ifdef __cplusplus
}
#endif
#endif
