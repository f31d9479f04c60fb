/*
 * elgen simulation driver: the SIMD form of the fast path (hand-written; part of elgen_driver.c's translation
 * unit, which includes it, not compiled on its own). See elgen_simd.h.
 *
 * With the SIMD form (a build's elgen_simd_<isa>.c units) and a CPU that runs one of its instruction sets, the
 * closed loop of every follower (network_rhs) and the trigger round (every follower's f at a step's end or an
 * event instant) are evaluated in groups of W followers of one structure. The neighbour sums, the time-only
 * values, the events (in follower order, through call_hold) and everything else stay as in the scalar fast path,
 * and each lane's arithmetic is the scalar function's, so runs are bit-identical to it.
 */

#if SIMD_FORM
#include "elgen_simd.h"
#ifndef ELGEN_SIMD_RHS_MEM         /* (elgen_lib.c says whether a closed loop reads the event memory) */
#define ELGEN_SIMD_RHS_MEM 1
#endif
#ifndef ELGEN_SIMD_RK4_LOCAL       /* (and whether every closed loop reads its own follower only) */
#define ELGEN_SIMD_RK4_LOCAL 0
#endif

static void par_sync(ws_t* ws);     /* the threads of a phase meet (elgen_driver_threads.c; nothing on one thread) */

struct simd_ws {
  int lanes;                          /* 4 or 8 */
  int vecmath;                        /* sin and cos by elgen_vsincos (elgen_exec.math = 1) */
  int bad;                            /* the last step's new state failed the check (one thread) */
  const char* isa;
  elgen_simd_fn rhs;
  elgen_simd_soa_fn rhs_soa;
  elgen_simd_axpy_fn axpy;
  elgen_simd_rk4_fn rk4_local;
  elgen_simd_trig_fn trigger_round;
  elgen_simd_final_fn final;
  /* rk4's stages in structure-of-arrays form (simd_rk4_stages): the state, the stage state, the stage
     derivatives (len_soa each), held inputs, memories, sums and time-only values (per group blocks) */
  elgen_int len_soa;
  double *xa, *xs, *k[4], *tau, *mem, *ssq, *ssv, *stt;
  elgen_simd_group* groups;
  elgen_int ngroups;
  double* blocks;                     /* the groups' pc and gain blocks */
  double *sq, *sv;                    /* (n, P) a stage's neighbour sums (closed loops that read them) */
  double* f;                          /* (n) trigger values */
  elgen_int *tt_at_rhs, *tt_at_trigger;        /* (n) offsets of follower i's time-only values */
  elgen_int *src_rhs, *src_trigger;            /* the followers whose time-only values others share */
  elgen_int *group_of, *lane_of;               /* (n) follower i's group and lane */
  elgen_int nsrc_rhs, nsrc_trigger;
};

/* lanes the CPU runs of the build's instruction sets, at most `want` (-1: no limit) */
static int simd_choose(int want, struct simd_ws* v) {
  __builtin_cpu_init();
  (void)want; (void)v;
#if ELGEN_SIMD_HAVE_AVX512
  if ((want < 0 || want >= 8) && __builtin_cpu_supports("avx512f")) {
    v->isa = "avx512"; v->rhs = elgen_simd_rhs_avx512;
    v->axpy = elgen_simd_axpy_avx512; v->final = elgen_simd_rk4_final_avx512;
#if !ELGEN_SIMD_RK4_LOCAL
    v->rhs_soa = elgen_simd_rhs_soa_avx512;
#endif
    v->trigger_round = elgen_simd_trigger_round_avx512;
#if ELGEN_SIMD_RK4_LOCAL
    v->rk4_local = elgen_simd_rk4_local_avx512;
#endif
    return v->lanes = 8;
  }
#endif
#if ELGEN_SIMD_HAVE_AVX2
  if ((want < 0 || want >= 4) && __builtin_cpu_supports("avx2")) {
    v->isa = "avx2"; v->rhs = elgen_simd_rhs_avx2;
    v->axpy = elgen_simd_axpy_avx2; v->final = elgen_simd_rk4_final_avx2;
#if !ELGEN_SIMD_RK4_LOCAL
    v->rhs_soa = elgen_simd_rhs_soa_avx2;
#endif
    v->trigger_round = elgen_simd_trigger_round_avx2;
#if ELGEN_SIMD_RK4_LOCAL
    v->rk4_local = elgen_simd_rk4_local_avx2;
#endif
    return v->lanes = 4;
  }
#endif
  return 0;
}

static void simd_free(struct simd_ws* v) {
  if (!v) return;
  free(v->groups); free(v->blocks); free(v->sq); free(v->sv); free(v->f);
  free(v->xa); free(v->xs); free(v->tau); free(v->mem); free(v->ssq); free(v->ssv); free(v->stt);
  for (int j = 0; j < 4; ++j) free(v->k[j]);
  free(v->tt_at_rhs); free(v->tt_at_trigger); free(v->src_rhs); free(v->src_trigger);
  free(v->group_of); free(v->lane_of);
  free(v);
}

static elgen_int structure_of(const ws_t* ws, elgen_int i) {
#if ELGEN_MIXED
  return ws->sidx[i];
#else
  (void)ws; (void)i;
  return 0;
#endif
}

static elgen_int states_of(elgen_int s) {
#if ELGEN_MIXED
  return elgen_structure_table[s].nx;
#else
  (void)s;
  return NX;
#endif
}

static elgen_int gains_of(elgen_int s) {
#if ELGEN_MIXED
  return elgen_structure_table[s].nk;
#else
  (void)s;
  return NK;
#endif
}

/* block of `len` entries x W lanes: entry e of lane l from follower i0 + l (padding lanes: follower i0) */
static void simd_block(double* out, const double* base, const elgen_int* offs, int W, elgen_int i0, int nl,
                       elgen_int len) {
  for (int l = 0; l < W; ++l) {
    const double* r = base + offs[l < nl ? l : 0];
    for (elgen_int e = 0; e < len; ++e) out[e * W + l] = r[e];
  }
  (void)i0;
}

/* the followers i whose time-only values others share (src[i] == i), for one instant's computation */
static elgen_int* simd_sources(const time_share_t* s, elgen_int n, elgen_int* count) {
  elgen_int* out = (elgen_int*)malloc(sizeof(elgen_int) * (size_t)(n > 0 ? n : 1));
  *count = 0;
  if (!out) return NULL;
  for (elgen_int i = 0; i < n; ++i)
    if (s->src && s->src[i] == i) out[(*count)++] = i;
  return out;
}

/* the SIMD form for this run (ws->simd), when the fast path runs and the CPU has an instruction set of the
   build; 1 also when it does not apply, 0 on failure (no memory) */
static int simd_setup(ws_t* ws, int want, int vecmath, elgen_exec* ex) {
  const elgen_int n = ws->n;
  struct simd_ws probe = {0};
  if (!ws->fast || want == 0) {
    if (ex) snprintf(ex->note, sizeof ex->note, "%s", !ws->fast ? "the run takes the general functions" : "off (asked)");
    return 1;
  }
  const int W = simd_choose(want, &probe);
  if (W == 0) {
    if (ex) snprintf(ex->note, sizeof ex->note, "%s%s",
#if ELGEN_SIMD_HAVE_AVX512 && ELGEN_SIMD_HAVE_AVX2
                     "the CPU has neither AVX2 nor AVX-512F",
#else
                     "the CPU does not run the instruction set this build's SIMD form was compiled for (a big "
                     "agent's is built for the building CPU's widest only)",
#endif
                     want > 0 && want < 4 ? " (or fewer lanes were asked)" : "");
    return 1;
  }
  struct simd_ws* v = (struct simd_ws*)calloc(1, sizeof *v);
  if (!v) return 0;
  *v = probe;
  v->vecmath = vecmath != 0;
  /* groups: runs of one structure in follower order, cut every W followers */
  v->groups = (elgen_simd_group*)calloc((size_t)n, sizeof(elgen_simd_group));
  elgen_int nblock = 0;
  int ok = v->groups != NULL;
  for (elgen_int i = 0; ok && i < n;) {
    const elgen_int s = structure_of(ws, i);
    int nl = 1;
    while (nl < W && i + nl < n && structure_of(ws, i + nl) == s) ++nl;
    const elgen_fast_structure* st = FAST_S(i);
    elgen_simd_group* g = &v->groups[v->ngroups];
    g->i0 = i; g->nl = nl; g->s = (int)s;
    g->xb = v->len_soa; g->pb = v->ngroups * P * W; g->mb = v->ngroups * NM * W;
    g->tb = v->ngroups * ELGEN_FAST_NTT_RHS * W;
    v->len_soa += states_of(s) * W;
    v->ngroups++;
    nblock += (st->npc_rhs + st->npc_trigger + gains_of(s)) * W;
    i += nl;
  }
  if (ws->pb->method == ELGEN_RK4 && !ELGEN_SIMD_RK4_LOCAL) {          /* the stages' SoA arrays */
    const size_t len = (size_t)v->len_soa + 1, ng = (size_t)v->ngroups * (size_t)W;
    v->xa = (double*)calloc(len, sizeof(double));
    v->xs = (double*)calloc(len, sizeof(double));
    for (int j = 0; j < 4; ++j) ok = ok && (v->k[j] = (double*)calloc(len, sizeof(double)));
    v->tau = (double*)calloc(ng * P + 1, sizeof(double));
    v->mem = (double*)calloc(ng * NM + 1, sizeof(double));
    v->ssq = (double*)calloc(ng * P + 1, sizeof(double));
    v->ssv = (double*)calloc(ng * P + 1, sizeof(double));
    v->stt = (double*)calloc(ng * ELGEN_FAST_NTT_RHS + 1, sizeof(double));
    ok = ok && v->xa && v->xs && v->tau && v->mem && v->ssq && v->ssv && v->stt;
  }
  v->blocks = ok ? (double*)calloc((size_t)(nblock + 1), sizeof(double)) : NULL;
  v->f = (double*)calloc((size_t)n, sizeof(double));
#if ELGEN_RHS_SUMS
  v->sq = (double*)calloc((size_t)(n * P), sizeof(double));
  v->sv = (double*)calloc((size_t)(n * P), sizeof(double));
  ok = ok && v->sq && v->sv;
#endif
  v->group_of = (elgen_int*)calloc((size_t)n, sizeof(elgen_int));
  v->lane_of = (elgen_int*)calloc((size_t)n, sizeof(elgen_int));
  ok = ok && v->group_of && v->lane_of;
  for (elgen_int j = 0; ok && j < v->ngroups; ++j)
    for (int l = 0; l < v->groups[j].nl; ++l) { v->group_of[v->groups[j].i0 + l] = j; v->lane_of[v->groups[j].i0 + l] = l; }
  v->tt_at_rhs = (elgen_int*)calloc((size_t)n, sizeof(elgen_int));
  v->tt_at_trigger = (elgen_int*)calloc((size_t)n, sizeof(elgen_int));
  v->src_rhs = simd_sources(&ws->tt_rhs, n, &v->nsrc_rhs);
  v->src_trigger = simd_sources(&ws->tt_trigger, n, &v->nsrc_trigger);
  ok = ok && v->blocks && v->f && v->tt_at_rhs && v->tt_at_trigger && v->src_rhs && v->src_trigger;
  if (!ok) { simd_free(v); return 0; }
  double* b = v->blocks;
  for (elgen_int j = 0; j < v->ngroups; ++j) {
    elgen_simd_group* g = &v->groups[j];
    const elgen_fast_structure* st = FAST_S(g->i0);
    elgen_int offs[8];
    for (int l = 0; l < g->nl; ++l) offs[l] = PCO(g->i0 + l, rhs);
    simd_block(b, ws->pc_rhs, offs, W, g->i0, g->nl, st->npc_rhs);
    g->pc_rhs = b; b += st->npc_rhs * W;
    for (int l = 0; l < g->nl; ++l) offs[l] = PCO(g->i0 + l, trigger);
    simd_block(b, ws->pc_trigger, offs, W, g->i0, g->nl, st->npc_trigger);
    g->pc_trigger = b; b += st->npc_trigger * W;
    for (int l = 0; l < g->nl; ++l) offs[l] = KO(g->i0 + l);
    simd_block(b, ws->pb->gains, offs, W, g->i0, g->nl, gains_of(g->s));
    g->k = b; b += gains_of(g->s) * W;
  }
  for (elgen_int i = 0; i < n; ++i) {
    if (ws->tt_rhs.src) v->tt_at_rhs[i] = TTO(ws->tt_rhs.src[i], rhs);
    if (ws->tt_trigger.src) v->tt_at_trigger[i] = TTO(ws->tt_trigger.src[i], trigger);
  }
  ws->simd = v;
  if (ex) snprintf(ex->note, sizeof ex->note, "%s, %d lanes, %lld groups%s", v->isa, W, (long long)v->ngroups,
                   v->vecmath ? ", vector sin and cos" : "");
  return 1;
}

/* network_rhs in groups of W: groups [g0, g1) */
static void simd_network_rhs_range(ws_t* ws, const double* X, double t, double* Xdot, elgen_int g0, elgen_int g1) {
  struct simd_ws* v = ws->simd;
  const double *sq = NULL, *sv = NULL;
  const elgen_int lo = v->groups[g0].i0, hi = g1 < v->ngroups ? v->groups[g1].i0 : ws->n;
#if ELGEN_RHS_SUMS
  for (elgen_int i = lo; i < hi; ++i) neighbour_sums(ws, X, i, v->sq + i * P, v->sv + i * P);
  sq = v->sq; sv = v->sv;
#endif
#if ELGEN_FAST_NTT_RHS > 0
  for (elgen_int k = 0; k < v->nsrc_rhs; ++k) time_part_rhs(ws, v->src_rhs[k], t);
#endif
  (void)t; (void)lo; (void)hi;
  elgen_simd_args a = {X, XOFFS(ws), Xdot, sq, sv, ws->tau, ws->mem, ws->tt_rhs.v, v->tt_at_rhs, NULL, v->vecmath};
  v->rhs(&a, v->groups + g0, g1 - g0);
}

static void simd_network_rhs(ws_t* ws, const double* X, double t, double* Xdot) {
  simd_network_rhs_range(ws, X, t, Xdot, 0, ws->simd->ngroups);
}

/* the trigger round of groups [g0, g1) at t: the sums of their followers (into ws->sq, ws->sv) and their trigger
   values (into ws->simd->f), a group at a time */
static void simd_trigger_round_range(ws_t* ws, const double* X, double t, elgen_int g0, elgen_int g1) {
  struct simd_ws* v = ws->simd;
  const elgen_problem* pb = ws->pb;
#if ELGEN_FAST_NTT_TRIGGER > 0
  for (elgen_int k = 0; k < v->nsrc_trigger; ++k) time_part_trigger(ws, v->src_trigger[k], t);
#endif
  (void)t;
  elgen_simd_trig a = {X, XOFFS(ws), pb->indptr, pb->indices, pb->weights, pb->q0, ws->sq, ws->sv, ws->mem,
                       ws->tt_trigger.v, v->tt_at_trigger, v->f, v->vecmath};
  v->trigger_round(&a, v->groups + g0, g1 - g0);
}

/* rows (AoS, follower i's at base + off(i), `width` entries) <-> a group's SoA block (entry e of lane l at
   soa[e * W + l]); padding lanes get the first follower's row */
static void simd_to_soa(double* soa, const double* base, const elgen_simd_group* g, int W, elgen_int width,
                        elgen_int stride, const elgen_int* offs) {
  for (int l = 0; l < W; ++l) {
    const elgen_int i = g->i0 + (l < g->nl ? l : 0);
    const double* r = base + (offs ? offs[i] : i * stride);
    for (elgen_int e = 0; e < width; ++e) soa[e * W + l] = r[e];
  }
}

static void simd_from_soa(double* base, const double* soa, const elgen_simd_group* g, int W, elgen_int width,
                          elgen_int stride, const elgen_int* offs) {
  for (int l = 0; l < g->nl; ++l) {
    const elgen_int i = g->i0 + l;
    double* r = base + (offs ? offs[i] : i * stride);
    for (elgen_int e = 0; e < width; ++e) r[e] = soa[e * W + l];
  }
}

/* one stage: the closed loop of groups [g0, g1) at the SoA state xin (time t) into kout */
static void simd_stage(ws_t* ws, const double* xin, double t, double* kout, elgen_int g0, elgen_int g1) {
  struct simd_ws* v = ws->simd;
  const int W = v->lanes;
  (void)W;
#if ELGEN_RHS_SUMS     /* the stage's sums from the SoA state, in the order of neighbour_sums */
  const elgen_problem* pb = ws->pb;
  for (elgen_int j = g0; j < g1; ++j) {
    const elgen_simd_group* g = &v->groups[j];
    for (int l = 0; l < W; ++l) {
      const elgen_int i = g->i0 + (l < g->nl ? l : 0);
      const double* xi = xin + g->xb + (i - g->i0);
      double aq[P], av[P];
      int c;
      for (c = 0; c < P; ++c) { aq[c] = 0.0; av[c] = 0.0; }
      for (elgen_int k = pb->indptr[i + 1]; k < pb->indptr[i + 2]; ++k) {
        const elgen_int jj = pb->indices[k];
        const double a = pb->weights[k];
        if (jj == 0) {
          for (c = 0; c < P; ++c) { aq[c] += a * (xi[c * W] - pb->q0[c]); av[c] += a * xi[(P + c) * W]; }
        } else {
          const double* xj = xin + v->groups[v->group_of[jj - 1]].xb + v->lane_of[jj - 1];
          for (c = 0; c < P; ++c) {
            aq[c] += a * (xi[c * W] - xj[c * W]);
            av[c] += a * (xi[(P + c) * W] - xj[(P + c) * W]);
          }
        }
      }
      for (c = 0; c < P; ++c) { v->ssq[g->pb + c * W + l] = aq[c]; v->ssv[g->pb + c * W + l] = av[c]; }
    }
  }
#endif
#if ELGEN_FAST_NTT_RHS > 0
  for (elgen_int k = 0; k < v->nsrc_rhs; ++k) time_part_rhs(ws, v->src_rhs[k], t);
  for (elgen_int j = g0; j < g1; ++j)
    simd_to_soa(v->stt + v->groups[j].tb, ws->tt_rhs.v, &v->groups[j], W, elgen_fast_table[v->groups[j].s].ntt_rhs, 0,
                v->tt_at_rhs);
#endif
  (void)t;
  elgen_simd_soa a = {xin, kout, v->ssq, v->ssv, v->tau, v->mem, v->stt, v->vecmath};
  v->rhs_soa(&a, v->groups + g0, g1 - g0);
}

/* rk4's four stages of a step from X (time t, step hk) into Xs (AoS), in SoA form, for groups [g0, g1): the
   arithmetic of rk4_step. With threads, each runs its groups; a closed loop that reads the neighbours' stage
   states makes them meet between stages. */
static int simd_rk4_stages_range(ws_t* ws, const double* X, double t, double hk, double t_next, double* Xs,
                                 elgen_int g0, elgen_int g1) {
  struct simd_ws* v = ws->simd;
  const int W = v->lanes;
  const elgen_int c0 = v->groups[g0].xb, c1 = g1 < v->ngroups ? v->groups[g1].xb : v->len_soa;
  const double bound = ws->pb->divergence_bound, lim = bound < DBL_MAX ? bound : DBL_MAX;
  if (ELGEN_SIMD_RK4_LOCAL) {                    /* a group at a time: nothing from the others */
    elgen_simd_rk4 a = {X, XOFFS(ws), Xs, ws->tau, ws->mem, 0.5 * hk, hk, hk / 6.0, lim, v->vecmath};
    (void)t; (void)t_next;
    return v->rk4_local(&a, v->groups + g0, g1 - g0);
  }
  double *xa = v->xa, *xs = v->xs, *k1 = v->k[0], *k2 = v->k[1], *k3 = v->k[2], *k4 = v->k[3];
  for (elgen_int j = g0; j < g1; ++j) {
    const elgen_simd_group* g = &v->groups[j];
    simd_to_soa(xa + g->xb, X, g, W, states_of(g->s), NX, XOFFS(ws));
    simd_to_soa(v->tau + g->pb, ws->tau, g, W, P, P, NULL);
    if (NM && ELGEN_SIMD_RHS_MEM) simd_to_soa(v->mem + g->mb, ws->mem, g, W, NM, NM, NULL);
  }
  /* (a closed loop reading the sums: every stage state whole before it is read, read before it is written) */
  if (ELGEN_RHS_SUMS) par_sync(ws);
  /* (the combinations in the unit's vector instructions: each entry rk4_step's expression, 0.5 * hk * k as
     (0.5 * hk) * k, hk / 6.0 * (...) as (hk / 6.0) * (...)) */
  const double half = 0.5 * hk, sixth = hk / 6.0;
  simd_stage(ws, xa, t, k1, g0, g1);
  v->axpy(xs, xa, k1, half, c0, c1);
  if (ELGEN_RHS_SUMS) par_sync(ws);
  simd_stage(ws, xs, t + 0.5 * hk, k2, g0, g1);
  if (ELGEN_RHS_SUMS) par_sync(ws);
  v->axpy(xs, xa, k2, half, c0, c1);
  if (ELGEN_RHS_SUMS) par_sync(ws);
  simd_stage(ws, xs, t + 0.5 * hk, k3, g0, g1);
  if (ELGEN_RHS_SUMS) par_sync(ws);
  v->axpy(xs, xa, k3, hk, c0, c1);
  if (ELGEN_RHS_SUMS) par_sync(ws);
  simd_stage(ws, xs, t_next, k4, g0, g1);
  if (ELGEN_RHS_SUMS) par_sync(ws);
  const int bad = v->final(xs, xa, k1, k2, k3, k4, sixth, lim, c0, c1);
  for (elgen_int j = g0; j < g1; ++j)
    simd_from_soa(Xs, xs + v->groups[j].xb, &v->groups[j], W, states_of(v->groups[j].s), NX, XOFFS(ws));
  return bad;
}

static void simd_rk4_stages(ws_t* ws, const double* X, double t, double hk, double t_next, double* Xs) {
  ws->simd->bad = simd_rk4_stages_range(ws, X, t, hk, t_next, Xs, 0, ws->simd->ngroups);
}

#else   /* no SIMD form in this build */
struct simd_ws { int lanes; int vecmath; int bad; const char* isa; };
static void simd_free(struct simd_ws* v) { (void)v; }
static int simd_setup(ws_t* ws, int want, int vecmath, elgen_exec* ex) {
  (void)ws; (void)want; (void)vecmath;
  if (ex) snprintf(ex->note, sizeof ex->note, "%s", FAST_PATH ? "this build has no SIMD form" :
                   "this build has no fast path");
  return 1;
}
static void simd_network_rhs(ws_t* ws, const double* X, double t, double* Xdot) {
  (void)ws; (void)X; (void)t; (void)Xdot;
}
static void simd_rk4_stages(ws_t* ws, const double* X, double t, double hk, double t_next, double* Xs) {
  (void)ws; (void)X; (void)t; (void)hk; (void)t_next; (void)Xs;
}
#endif
