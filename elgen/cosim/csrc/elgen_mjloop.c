/*
 * elgen's MuJoCo co-simulation loop in C (hand-written, shipped with elgen; elgen/cosim/mujoco_loop.py
 * compiles it against the headers and the library of the installed mujoco package and calls it).
 *
 * The loop of elgen/cosim/run.py without Python between the steps: MuJoCo integrates every follower with
 * its RK4 integrator over one step h with tau_i held (qfrc_applied), then every follower's controller is
 * stepped at the new state through the per-agent controller API of the spec's build
 * (elgen_controllers_step, reached through a function pointer: this file does not depend on a build), and
 * the trajectory, the held inputs, the event memories and the event log are recorded. The arithmetic is
 * the Python loop's, operation for operation, so both give the same run bit for bit
 * (tests/test_cosim_mujoco.py).
 *
 * The mjModel and mjData are the caller's (mujoco.MjModel / MjData of the Python bindings, which load the
 * same libmujoco this file is linked with); elgen_mjloop_version() lets the caller check that.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <mujoco/mujoco.h>

/* elgen_controllers_step of elgen_controller.h (the build's library) */
typedef int (*elgen_mj_fleet_step)(void* c, long long n, double t, const double* q, const double* dq,
                                   const double* q0, const long long* indptr, const long long* indices,
                                   const double* weights, double* tau, int* event, long long* bad_agent);
/* elgen_controller_internal / elgen_controller_memory */
typedef const double* (*elgen_mj_read)(const void* c);

#define ELGEN_MJ_OK 0
#define ELGEN_MJ_DIVERGED 1          /* MuJoCo's state non-finite or beyond the bound */
#define ELGEN_MJ_ZENO 2              /* an event at each of zeno_events consecutive steps */
#define ELGEN_MJ_EVENT_LIMIT 4
#define ELGEN_MJ_INTERRUPTED 5
#define ELGEN_MJ_BAD_INPUT 6
#define ELGEN_MJ_CONTROLLER 8        /* a controller returned an error status (ctrl_status, status_agent) */

typedef struct {
  /* the plant */
  mjModel* m;
  mjData* d;
  /* the controllers: n structs of ctrl_stride bytes from ctrl, stepped by step; nc[i] internal states of
     follower i (read by internal), nm memory entries (read by memory) */
  void* ctrl;
  long long ctrl_stride, n, p, nm, nx;        /* nx: the width of a state row (2p + the largest nc) */
  const long long* nc;
  elgen_mj_fleet_step step;
  elgen_mj_read internal, memory;
  const double* q0;
  const long long *indptr, *indices;
  const double* weights;
  /* the run */
  long long nsteps, stride, every;            /* steps; output every stride steps; triggers every `every` */
  double h, t_end, bound;
  long long zeno_events, max_events, cap;     /* cap: rows of the output buffers */
  /* outputs (caller-allocated): t (cap), x (cap, n, nx), tau (cap, n, p), mem (cap, n, nm); the event log
     (max_events); tau_held (n, p) and events (n) are the controllers' output buffers */
  double *t_out, *x_out, *tau_out, *mem_out;
  long long *ev_agent, *ev_step;
  double* ev_time;
  double* tau_held;
  int* events;
  /* the held inputs' peaks (n, p) and, with tau_max (n, p; NULL: no saturation), whether each follower's held
     input is clamped (n), since when, and the time it was (elgen/cosim/run.py's HeldInputs) */
  double* peak;
  const double* tau_max;
  unsigned char* sat_on;
  double *sat_since, *sat_time;
  long long n_out, n_events, steps;
  double t_final;
  int status, ctrl_status;
  long long status_agent;                     /* 1-based, or 0 */
  double status_time;
  volatile double progress_t;
  volatile int stop;
  char message[256];
} elgen_mjloop;

int elgen_mjloop_version(void) { return mj_version(); }
int elgen_mjloop_header_version(void) { return mjVERSION_HEADER; }
long long elgen_mjloop_size(void) { return (long long)sizeof(elgen_mjloop); }

static const void* ctrl_at(const elgen_mjloop* L, long long i) { return (const char*)L->ctrl + i * L->ctrl_stride; }

/* one output row: the state (q, dq, the internal states, NaN beyond follower i's own), the held inputs and
   the memories at t */
static void record(elgen_mjloop* L, double t) {
  const long long n = L->n, p = L->p, nx = L->nx, nm = L->nm;
  if (L->n_out >= L->cap) return;
  const long long r = L->n_out++;
  L->t_out[r] = t;
  double* x = L->x_out + r * n * nx;
  for (long long i = 0; i < n; ++i) {
    double* xi = x + i * nx;
    memcpy(xi, L->d->qpos + i * p, sizeof(double) * (size_t)p);
    memcpy(xi + p, L->d->qvel + i * p, sizeof(double) * (size_t)p);
    if (nx > 2 * p) {
      const double* xc = L->nc[i] ? L->internal(ctrl_at(L, i)) : NULL;
      for (long long j = 0; j < nx - 2 * p; ++j) xi[2 * p + j] = j < L->nc[i] ? xc[j] : NAN;
    }
  }
  memcpy(L->tau_out + r * n * p, L->tau_held, sizeof(double) * (size_t)(n * p));
  for (long long i = 0; nm > 0 && i < n; ++i)
    memcpy(L->mem_out + (r * n + i) * nm, L->memory(ctrl_at(L, i)), sizeof(double) * (size_t)nm);
}

static int log_event(elgen_mjloop* L, long long i, double t, long long k) {
  if (L->n_events >= L->max_events) {
    snprintf(L->message, sizeof L->message, "event log full: max_events = %lld reached at t = %.9g",
             L->max_events, t);
    L->status = ELGEN_MJ_EVENT_LIMIT;
    L->status_agent = i + 1;
    L->status_time = t;
    return 0;
  }
  L->ev_agent[L->n_events] = i;
  L->ev_time[L->n_events] = t;
  L->ev_step[L->n_events] = k;
  L->n_events++;
  return 1;
}

/* after a controllers' step with events at t: the peaks, and the saturation of the followers with an event */
static void held_update(elgen_mjloop* L, double t) {
  const long long n = L->n, p = L->p;
  for (long long j = 0; j < n * p; ++j) {
    const double a = fabs(L->tau_held[j]);
    if (a > L->peak[j]) L->peak[j] = a;
  }
  if (!L->tau_max) return;
  for (long long i = 0; i < n; ++i) {
    if (!L->events[i]) continue;
    if (L->sat_on[i]) L->sat_time[i] += t - L->sat_since[i];
    int on = 0;
    for (long long k = 0; k < p; ++k) on |= fabs(L->tau_held[i * p + k]) >= L->tau_max[i * p + k];
    L->sat_on[i] = (unsigned char)on;
    L->sat_since[i] = t;
  }
}

/* every controller at t; 0 when one failed (status set) */
static int step_controllers(elgen_mjloop* L, double t) {
  long long bad = -1;
  int st = L->step(L->ctrl, L->n, t, L->d->qpos, L->d->qvel, L->q0, L->indptr, L->indices, L->weights,
                   L->tau_held, L->events, &bad);
  if (st != 0) {
    L->status = ELGEN_MJ_CONTROLLER;
    L->ctrl_status = st;
    L->status_agent = bad + 1;
    L->status_time = t;
    return 0;
  }
  return 1;
}

/* The run; returns the status. run_len (n) and last_step (n) are caller-allocated scratch, q_prev and
   dq_prev (n p) too. */
int elgen_mjloop_run(elgen_mjloop* L, long long* run_len, long long* last_step, double* q_prev, double* dq_prev) {
  mjModel* m = L->m;
  mjData* d = L->d;
  const long long n = L->n, np = L->n * L->p;
  L->n_out = 0; L->n_events = 0; L->steps = 0; L->status = ELGEN_MJ_OK; L->ctrl_status = 0;
  L->status_agent = 0; L->status_time = 0.0; L->message[0] = 0; L->t_final = 0.0;
  if (m->nv != np || m->nq != np || L->stride < 1 || L->every < 1 || L->cap < 1) {
    snprintf(L->message, sizeof L->message, "the plant has nq %d, nv %d for %lld followers of %lld coordinates",
             m->nq, m->nv, n, L->p);
    return L->status = ELGEN_MJ_BAD_INPUT;
  }
  for (long long i = 0; i < n; ++i) { run_len[i] = 0; last_step[i] = -10; }
  if (!step_controllers(L, 0.0)) return L->status;      /* t = 0: an event of every follower */
  held_update(L, 0.0);
  for (long long i = 0; i < n; ++i)
    if (L->events[i] && !log_event(L, i, 0.0, 0)) return L->status;
  record(L, 0.0);
  double t = 0.0;
  long long k = 0;
  const double h = L->h, T = L->t_end, bound = L->bound;
  while (k < L->nsteps) {
    if (L->stop) {
      snprintf(L->message, sizeof L->message, "interrupted at t = %.9g", t);
      L->status = ELGEN_MJ_INTERRUPTED;
      L->status_time = t;
      break;
    }
    const double t_next = (k + 1 == L->nsteps) ? T : (double)(k + 1) * h;
    m->opt.timestep = t_next - t;
    memcpy(d->qfrc_applied, L->tau_held, sizeof(double) * (size_t)np);
    memcpy(q_prev, d->qpos, sizeof(double) * (size_t)np);
    memcpy(dq_prev, d->qvel, sizeof(double) * (size_t)np);
    mj_step(m, d);
    int ok = 1;
    for (long long j = 0; j < np; ++j) ok &= (fabs(d->qpos[j]) <= bound) & (fabs(d->qvel[j]) <= bound);
    if (!ok) {                                           /* NaN fails too; keep the last good state */
      snprintf(L->message, sizeof L->message, "MuJoCo state non-finite or beyond divergence_bound %g at t = %.9g",
               bound, t_next);
      L->status = ELGEN_MJ_DIVERGED;
      L->status_time = t_next;
      memcpy(d->qpos, q_prev, sizeof(double) * (size_t)np);
      memcpy(d->qvel, dq_prev, sizeof(double) * (size_t)np);
      break;
    }
    k++;
    t = t_next;
    L->steps = k;
    L->progress_t = t;
    if (k % L->every) {                                  /* periodic evaluation: controllers at k * period */
      if (k % L->stride == 0 && k != L->nsteps) record(L, t);
      continue;
    }
    if (!step_controllers(L, t)) break;
    int any = 0;
    for (long long i = 0; i < n; ++i) any |= L->events[i];
    if (any) held_update(L, t);
    for (long long i = 0; i < n; ++i) {
      if (!L->events[i]) continue;
      if (!log_event(L, i, t, k)) break;
      run_len[i] = (last_step[i] == k - 1) ? run_len[i] + 1 : 0;
      last_step[i] = k;
      if (run_len[i] >= L->zeno_events) {                /* the last such follower is named (as in run.py) */
        L->status = ELGEN_MJ_ZENO;
        L->status_agent = i + 1;
        L->status_time = t;
        snprintf(L->message, sizeof L->message,
                 "agent %lld: an event at each of the last %lld steps (dense triggering) at t = %.9g", i + 1,
                 run_len[i] + 1, t);
      }
    }
    if (L->status != ELGEN_MJ_OK) break;
    if (k % L->stride == 0 && k != L->nsteps) record(L, t);
  }
  L->steps = k;
  L->t_final = t;
  L->progress_t = t;
  record(L, t);
  return L->status;
}
