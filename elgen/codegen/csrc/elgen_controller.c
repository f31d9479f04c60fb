/*
 * elgen per-agent controller (hand-written C, shipped with elgen). API and semantics: elgen_controller.h.
 * Calls the CasADi-generated agent functions elgen_trigger, elgen_hold and elgen_ctrl_rate with the
 * work arrays held in the controller struct.
 */
#include "elgen.h"

#include <math.h>
#include <string.h>

#define CTRL_MAGIC 0x454c4743   /* "ELGC" */
#define CP ELGEN_P
#define CNC (c->nc)

#if ELGEN_MIXED
#define CFN(c, name) (elgen_structure_table[(c)->structure].name)
#else
#define CFN(c, name) elgen_##name
#endif

void elgen_controller_sizes(long long* out) {
  out[0] = ELGEN_P; out[1] = ELGEN_NC; out[2] = ELGEN_NM; out[3] = ELGEN_NPAR; out[4] = ELGEN_NK;
  out[5] = (long long)sizeof(elgen_controller);
}

static int structure_sizes(int s, int* nc, int* npar, int* nk) {
#if ELGEN_MIXED
  if (s < 0 || s >= ELGEN_NSTRUCT) return 0;
  *nc = (int)elgen_structure_table[s].nx - 2 * ELGEN_P;
  *npar = (int)elgen_structure_table[s].npar;
  *nk = (int)elgen_structure_table[s].nk;
#else
  if (s != 0) return 0;
  *nc = ELGEN_NC; *npar = ELGEN_NPAR; *nk = ELGEN_NK;
#endif
  return 1;
}

void elgen_controller_structure_sizes(int s, long long* out) {
  int nc = 0, npar = 0, nk = 0;
  if (!structure_sizes(s, &nc, &npar, &nk)) { out[0] = out[1] = out[2] = out[3] = out[4] = out[5] = -1; return; }
  out[0] = ELGEN_P; out[1] = nc; out[2] = ELGEN_NM; out[3] = npar; out[4] = nk;
  out[5] = (long long)sizeof(elgen_controller);
}

static int ctrl_finite(const double* v, long long len) {
  for (long long k = 0; k < len; ++k)
    if (!isfinite(v[k])) return 0;
  return 1;
}

static void ctrl_pack(const elgen_controller* c, double* x, const double* q, const double* dq, const double* xc) {
  memcpy(x, q, sizeof(double) * CP);
  memcpy(x + CP, dq, sizeof(double) * CP);
  if (CNC > 0 && 2 * CP + CNC <= ELGEN_NX) memcpy(x + 2 * CP, xc, sizeof(double) * CNC);   /* (init checks nc) */
}

/* ẋc(x, sq, sv, tau, m, t) of the generated elgen_ctrl_rate */
static void ctrl_rate(elgen_controller* c, const double* x, const double* sq, const double* sv, const double* tau,
                      const double* m, double t, double* out) {
  if (CNC == 0) return;
  c->arg[0] = x; c->arg[1] = sq; c->arg[2] = sv; c->arg[3] = tau; c->arg[4] = c->par; c->arg[5] = c->k;
  c->arg[6] = m; c->arg[7] = &t;
  c->res[0] = out;
  CFN(c, ctrl_rate)(c->arg, c->res, c->iw, c->w, 0);
}

static double ctrl_trigger(elgen_controller* c, const double* x, const double* sq, const double* sv, double t) {
  double f = 0.0;
  c->arg[0] = x; c->arg[1] = sq; c->arg[2] = sv; c->arg[3] = c->mem; c->arg[4] = &t;
  c->arg[5] = c->par; c->arg[6] = c->k;
  c->res[0] = &f;
  CFN(c, trigger)(c->arg, c->res, c->iw, c->w, 0);
  return f;
}

static void ctrl_hold(elgen_controller* c, const double* x, const double* sq, const double* sv, double* tau,
                 double* mem) {
  c->arg[0] = x; c->arg[1] = sq; c->arg[2] = sv; c->arg[3] = c->par; c->arg[4] = c->k;
  c->res[0] = tau; c->res[1] = mem;
  CFN(c, hold)(c->arg, c->res, c->iw, c->w, 0);
}

int elgen_controller_init_structure(elgen_controller* c, int s, const double* par, const double* k,
                                    const double* xc0, double t0, int mode) {
  int nc, npar, nk;
  if (!c || !structure_sizes(s, &nc, &npar, &nk)) return ELGEN_CTRL_BAD_ARG;
  if ((npar > 0 && !par) || (nk > 0 && !k) || (mode != ELGEN_CTRL_SAMPLED && mode != ELGEN_CTRL_EXTERNAL))
    return ELGEN_CTRL_BAD_ARG;
  if ((npar > 0 && !ctrl_finite(par, npar)) || (nk > 0 && !ctrl_finite(k, nk)) ||
      (xc0 && nc > 0 && !ctrl_finite(xc0, nc)))
    return ELGEN_CTRL_NOT_FINITE;
  if (!isfinite(t0)) return ELGEN_CTRL_BAD_TIME;
  memset(c, 0, sizeof *c);
  c->structure = s; c->nc = nc; c->npar = npar; c->nk = nk;
  if (npar > 0) memcpy(c->par, par, sizeof(double) * npar);
  if (nk > 0) memcpy(c->k, k, sizeof(double) * nk);
  if (xc0 && nc > 0) memcpy(c->xc, xc0, sizeof(double) * nc);
  c->t0 = t0;
  c->t_last = t0;
  c->t_event = t0;
  c->mode = mode;
  c->magic = CTRL_MAGIC;
  return ELGEN_CTRL_OK;
}

int elgen_controller_init(elgen_controller* c, const double* par, const double* k, const double* xc0,
                          double t0, int mode) {
  return elgen_controller_init_structure(c, 0, par, k, xc0, t0, mode);
}

int elgen_controller_step(elgen_controller* c, double t, const double* q, const double* dq,
                          const double* sq, const double* sv, double* tau, int* event) {
  double x[ELGEN_NX], xc_new[ELGEN_DIM(ELGEN_NC)], tau_new[CP], mem_new[ELGEN_DIM(ELGEN_NM)];
  double r_new[ELGEN_DIM(ELGEN_NC)];
  int fire;
  if (event) *event = 0;
  if (!c || !q || !dq || !sq || !sv) return ELGEN_CTRL_BAD_ARG;
  if (c->magic != CTRL_MAGIC) return ELGEN_CTRL_UNINIT;
  if (tau) memcpy(tau, c->tau, sizeof(double) * CP);
  if (!ctrl_finite(q, CP) || !ctrl_finite(dq, CP) || !ctrl_finite(sq, CP) || !ctrl_finite(sv, CP))
    return c->status = ELGEN_CTRL_NOT_FINITE;
  if (!isfinite(t) || t < (c->started ? c->t_last : c->t0)) return c->status = ELGEN_CTRL_BAD_TIME;

  if (CNC > 0) memcpy(xc_new, c->xc, sizeof(double) * CNC);
  if (CNC > 0 && c->mode == ELGEN_CTRL_SAMPLED && c->started && t > c->t_last) {
    const double h = t - c->t_last;                 /* Heun: predictor, then trapezoid */
    double xp[ELGEN_DIM(ELGEN_NC)];
    for (int j = 0; j < CNC; ++j) xp[j] = c->xc[j] + h * c->xc_rate[j];
    ctrl_pack(c, x, q, dq, xp);
    ctrl_rate(c, x, sq, sv, c->tau, c->mem, t, r_new);
    for (int j = 0; j < CNC; ++j) xc_new[j] = c->xc[j] + 0.5 * h * (c->xc_rate[j] + r_new[j]);
    if (!ctrl_finite(xc_new, CNC)) return c->status = ELGEN_CTRL_NAN;
  }
  ctrl_pack(c, x, q, dq, xc_new);

  if (!c->started) {
    fire = 1;                                       /* t0: an event of every agent */
  } else {
    double f = ctrl_trigger(c, x, sq, sv, t);
    if (isnan(f)) return c->status = ELGEN_CTRL_NAN;
    fire = !(f < 0.0);                              /* event when f_i >= 0 */
  }
  if (fire) {
    ctrl_hold(c, x, sq, sv, tau_new, mem_new);
    if (!ctrl_finite(tau_new, CP) || (ELGEN_NM > 0 && !ctrl_finite(mem_new, ELGEN_NM)))
      return c->status = ELGEN_CTRL_NAN;
    if (c->saturate)
      for (int j = 0; j < CP; ++j) tau_new[j] = fmin(fmax(tau_new[j], -c->tau_max[j]), c->tau_max[j]);
  }
  if (CNC > 0 && c->mode == ELGEN_CTRL_SAMPLED) {
    ctrl_rate(c, x, sq, sv, fire ? tau_new : c->tau, fire ? mem_new : c->mem, t, r_new);   /* r at t, next interval */
    if (!ctrl_finite(r_new, CNC)) return c->status = ELGEN_CTRL_NAN;
  }
  /* commit */
  if (fire) {
    memcpy(c->tau, tau_new, sizeof(double) * CP);
    if (ELGEN_NM > 0) memcpy(c->mem, mem_new, sizeof(double) * ELGEN_NM);
    c->events++;
    c->t_event = t;
  }
  if (CNC > 0) {
    memcpy(c->xc, xc_new, sizeof(double) * CNC);
    if (c->mode == ELGEN_CTRL_SAMPLED) memcpy(c->xc_rate, r_new, sizeof(double) * CNC);
  }
  c->t_last = t;
  c->started = 1;
  if (tau) memcpy(tau, c->tau, sizeof(double) * CP);
  if (event) *event = fire;
  return c->status = ELGEN_CTRL_OK;
}

int elgen_controller_rate(elgen_controller* c, double t, const double* q, const double* dq, const double* xc,
                          const double* sq, const double* sv, double* xc_dot) {
  double x[ELGEN_NX];
  if (!c) return ELGEN_CTRL_BAD_ARG;
  if (c->magic != CTRL_MAGIC) return ELGEN_CTRL_UNINIT;
  if (!q || !dq || !sq || !sv || (CNC > 0 && (!xc || !xc_dot))) return ELGEN_CTRL_BAD_ARG;
  if (!ctrl_finite(q, CP) || !ctrl_finite(dq, CP) || !ctrl_finite(sq, CP) || !ctrl_finite(sv, CP) ||
      (CNC > 0 && !ctrl_finite(xc, CNC)))
    return ELGEN_CTRL_NOT_FINITE;
  if (CNC == 0) return ELGEN_CTRL_OK;
  ctrl_pack(c, x, q, dq, xc);
  ctrl_rate(c, x, sq, sv, c->tau, c->mem, t, xc_dot);
  return ctrl_finite(xc_dot, CNC) ? ELGEN_CTRL_OK : ELGEN_CTRL_NAN;
}

int elgen_controller_set_saturation(elgen_controller* c, const double* tau_max) {
  if (!c) return ELGEN_CTRL_BAD_ARG;
  if (c->magic != CTRL_MAGIC) return ELGEN_CTRL_UNINIT;
  if (!tau_max) { c->saturate = 0; return ELGEN_CTRL_OK; }
  for (int j = 0; j < CP; ++j)
    if (!(tau_max[j] > 0.0) || !isfinite(tau_max[j])) return ELGEN_CTRL_BAD_ARG;
  memcpy(c->tau_max, tau_max, sizeof(double) * CP);
  c->saturate = 1;
  return ELGEN_CTRL_OK;
}

int elgen_controller_set_internal(elgen_controller* c, const double* xc) {
  if (!c) return ELGEN_CTRL_BAD_ARG;
  if (c->magic != CTRL_MAGIC) return ELGEN_CTRL_UNINIT;
  if (CNC > 0 && !xc) return ELGEN_CTRL_BAD_ARG;
  if (CNC > 0 && !ctrl_finite(xc, CNC)) return ELGEN_CTRL_NOT_FINITE;
  if (CNC > 0) memcpy(c->xc, xc, sizeof(double) * CNC);
  return ELGEN_CTRL_OK;
}

const double* elgen_controller_tau(const elgen_controller* c) { return c->tau; }
const double* elgen_controller_memory(const elgen_controller* c) { return c->mem; }
const double* elgen_controller_internal(const elgen_controller* c) { return c->xc; }
long long elgen_controller_events(const elgen_controller* c) { return c->events; }

void elgen_neighbour_sums(const double* q_i, const double* dq_i, long long m, const double* q_nb,
                          const double* dq_nb, const double* a, double* sq, double* sv) {
  for (int c = 0; c < CP; ++c) { sq[c] = 0.0; sv[c] = 0.0; }
  for (long long j = 0; j < m; ++j) {
    const double* qj = q_nb + j * CP;
    if (dq_nb) {
      const double* dqj = dq_nb + j * CP;
      for (int c = 0; c < CP; ++c) { sq[c] += a[j] * (q_i[c] - qj[c]); sv[c] += a[j] * (dq_i[c] - dqj[c]); }
    } else {
      for (int c = 0; c < CP; ++c) { sq[c] += a[j] * (q_i[c] - qj[c]); sv[c] += a[j] * dq_i[c]; }
    }
  }
}

/* s_q,i, s_v,i of follower i (0-based) from the fleet's q, dq: the arithmetic of elgen_simulate */
static void fleet_sums(long long i, const double* q, const double* dq, const double* q0, const long long* indptr,
                       const long long* indices, const double* weights, double* sq, double* sv) {
  const double *qi = q + i * CP, *dqi = dq + i * CP;
  for (int k = 0; k < CP; ++k) { sq[k] = 0.0; sv[k] = 0.0; }
  for (long long e = indptr[i + 1]; e < indptr[i + 2]; ++e) {
    long long j = indices[e];
    double a = weights[e];
    if (j == 0) {
      for (int k = 0; k < CP; ++k) { sq[k] += a * (qi[k] - q0[k]); sv[k] += a * dqi[k]; }
    } else {
      const double *qj = q + (j - 1) * CP, *dqj = dq + (j - 1) * CP;
      for (int k = 0; k < CP; ++k) { sq[k] += a * (qi[k] - qj[k]); sv[k] += a * (dqi[k] - dqj[k]); }
    }
  }
}

int elgen_controllers_step(elgen_controller* c, long long n, double t, const double* q, const double* dq,
                           const double* q0, const long long* indptr, const long long* indices,
                           const double* weights, double* tau, int* event, long long* bad_agent) {
  int first = ELGEN_CTRL_OK;
  if (bad_agent) *bad_agent = -1;
  if (!c || n < 1 || !q || !dq || !q0 || !indptr || !indices || !weights || !tau || !event) return ELGEN_CTRL_BAD_ARG;
  for (long long i = 0; i < n; ++i) {
    double sq[CP], sv[CP];
    fleet_sums(i, q, dq, q0, indptr, indices, weights, sq, sv);
    int st = elgen_controller_step(c + i, t, q + i * CP, dq + i * CP, sq, sv, tau + i * CP, event + i);
    if (st != ELGEN_CTRL_OK && first == ELGEN_CTRL_OK) {
      first = st;
      if (bad_agent) *bad_agent = i;
    }
  }
  return first;
}

int elgen_controllers_rate(elgen_controller* c, long long n, double t, const double* q, const double* dq, const double* xc,
                           const double* q0, const long long* indptr, const long long* indices,
                           const double* weights, double* xc_dot, long long* bad_agent) {
  if (bad_agent) *bad_agent = -1;
  if (!c || n < 1 || !q || !dq || !q0 || !indptr || !indices || !weights || (ELGEN_NC > 0 && (!xc || !xc_dot)))
    return ELGEN_CTRL_BAD_ARG;
  if (ELGEN_NC == 0) return ELGEN_CTRL_OK;
  for (long long i = 0; i < n; ++i) {
    double sq[CP], sv[CP];
    fleet_sums(i, q, dq, q0, indptr, indices, weights, sq, sv);
    int st = elgen_controller_rate(c + i, t, q + i * CP, dq + i * CP, xc + i * ELGEN_NC, sq, sv, xc_dot + i * ELGEN_NC);
    if (st != ELGEN_CTRL_OK) {
      if (bad_agent) *bad_agent = i;
      return st;
    }
  }
  return ELGEN_CTRL_OK;
}
