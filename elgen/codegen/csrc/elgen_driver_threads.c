/*
 * elgen simulation driver: threads for large fleets (hand-written; part of elgen_driver.c's translation unit,
 * which includes it, not compiled on its own).
 *
 * With elgen_exec.threads > 1, and when every thread gets at least min_agents followers (the crossover, below),
 * the followers are split into contiguous ranges, one per thread (aligned to the SIMD form's groups), and the
 * work of a step that is per follower runs on the ranges at once: rk4's stages (with the SIMD form or one
 * follower at a time), the check of the new state, its copy, the neighbour sums and the trigger values at a
 * step's end or an event instant, dopri5's closed-loop calls and its trigger sampling on the dense output.
 * What couples the followers stays on the calling thread in its order: the events (in follower order, through
 * call_hold), the link, dopri5's error norm (summed in entry order), the event location and the output. Every
 * follower's arithmetic is the one-thread arithmetic, so runs are bit-identical for any thread count.
 *
 * The pool: POSIX threads created for the run, each with its own copy of the workspace's call scratch. A phase
 * is handed over through a generation counter: the threads spin on it for a few tens of microseconds (phases
 * follow each other that closely), then sleep on a condition variable, so an idle or descheduled pool does not
 * hold a CPU that a loaded machine needs.
 */

#if defined(ELGEN_THREADS_FORM)   /* the build's elgen_lib.c; an FMU's unity file runs one thread */
#include <pthread.h>

/* a thread's part is worth the hand-over when it holds about this many instructions of closed loop per stage
   (measured: `make bench`'s threads line, two-link fleets, rk4, 2 threads) */
#ifndef ELGEN_THREADS_WORK
#define ELGEN_THREADS_WORK 40000
#endif
#ifndef ELGEN_RHS_COST            /* instructions of one follower's closed loop (elgen_lib.c defines it) */
#define ELGEN_RHS_COST 200
#endif
#define ELGEN_THREADS_MAX 256
#ifndef ELGEN_THREADS_SPIN
#define ELGEN_THREADS_SPIN 4000          /* pause instructions before a thread sleeps (about 50 us) */
#endif

static inline void par_pause(void) {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}

typedef void (*par_job)(ws_t* tws, int tid, void* arg);

struct par_ws {
  int nt;                         /* threads, the caller included (tid 0) */
  pthread_t* th;
  int started;                    /* worker threads created */
  pthread_mutex_t mu;
  pthread_cond_t go, done;
  unsigned long gen;              /* phase counter (atomic) */
  int pending, quit;              /* (atomic) */
  int sleepers, caller_sleeps;    /* (under mu) */
  par_job job;
  void* arg;
  ws_t* tws;                      /* (nt) per-thread workspaces: shallow copies with their own call scratch */
  elgen_int *lo, *hi;             /* (nt) follower ranges */
  elgen_int *glo, *ghi;           /* (nt) SIMD group ranges */
  int* bad;                       /* (nt) a state entry not finite or beyond the bound */
  double* f;                      /* (n) trigger values (the scalar path; the SIMD form has its own) */
  /* the barrier inside a phase (closed loops that read the sums between rk4 stages) */
  pthread_cond_t bar;
  int bar_count;
  unsigned long bar_gen;
};

#define LOAD(x) __atomic_load_n(&(x), __ATOMIC_ACQUIRE)

static void* par_worker(void* p) {
  struct par_ws* P_ = ((ws_t*)p)->par;
  const int tid = (int)(((ws_t*)p) - P_->tws);
  unsigned long seen = 0;
  for (;;) {
    for (int k = 0; k < ELGEN_THREADS_SPIN && LOAD(P_->gen) == seen && !LOAD(P_->quit); ++k) par_pause();
    if (LOAD(P_->gen) == seen && !LOAD(P_->quit)) {
      pthread_mutex_lock(&P_->mu);
      P_->sleepers++;
      while (LOAD(P_->gen) == seen && !LOAD(P_->quit)) pthread_cond_wait(&P_->go, &P_->mu);
      P_->sleepers--;
      pthread_mutex_unlock(&P_->mu);
    }
    if (LOAD(P_->quit)) break;
    seen = LOAD(P_->gen);
    P_->job(&P_->tws[tid], tid, P_->arg);      /* (job and arg were written before gen was released) */
    if (__atomic_sub_fetch(&P_->pending, 1, __ATOMIC_ACQ_REL) == 0) {
      pthread_mutex_lock(&P_->mu);
      if (P_->caller_sleeps) pthread_cond_signal(&P_->done);
      pthread_mutex_unlock(&P_->mu);
    }
  }
  return NULL;
}

/* job on every thread (the caller is thread 0); returns when all have finished */
static void par_run(ws_t* ws, par_job job, void* arg) {
  struct par_ws* P_ = ws->par;
  P_->job = job;
  P_->arg = arg;
  __atomic_store_n(&P_->pending, P_->nt - 1, __ATOMIC_RELEASE);
  pthread_mutex_lock(&P_->mu);
  __atomic_add_fetch(&P_->gen, 1, __ATOMIC_ACQ_REL);
  if (P_->sleepers) pthread_cond_broadcast(&P_->go);
  pthread_mutex_unlock(&P_->mu);
  job(&P_->tws[0], 0, arg);
  for (int k = 0; k < ELGEN_THREADS_SPIN && LOAD(P_->pending) > 0; ++k) par_pause();
  if (LOAD(P_->pending) > 0) {
    pthread_mutex_lock(&P_->mu);
    P_->caller_sleeps = 1;
    while (LOAD(P_->pending) > 0) pthread_cond_wait(&P_->done, &P_->mu);
    P_->caller_sleeps = 0;
    pthread_mutex_unlock(&P_->mu);
  }
}

/* all threads of a phase meet here */
static void par_barrier(ws_t* tws) {
  struct par_ws* P_ = tws->par;
  const unsigned long g = LOAD(P_->bar_gen);
  if (__atomic_add_fetch(&P_->bar_count, 1, __ATOMIC_ACQ_REL) == P_->nt) {
    __atomic_store_n(&P_->bar_count, 0, __ATOMIC_RELAXED);
    pthread_mutex_lock(&P_->mu);
    __atomic_add_fetch(&P_->bar_gen, 1, __ATOMIC_ACQ_REL);
    pthread_cond_broadcast(&P_->bar);
    pthread_mutex_unlock(&P_->mu);
    return;
  }
  for (int k = 0; k < ELGEN_THREADS_SPIN && LOAD(P_->bar_gen) == g; ++k) par_pause();
  if (LOAD(P_->bar_gen) == g) {
    pthread_mutex_lock(&P_->mu);
    while (LOAD(P_->bar_gen) == g) pthread_cond_wait(&P_->bar, &P_->mu);
    pthread_mutex_unlock(&P_->mu);
  }
}

static void par_free(ws_t* ws) {
  struct par_ws* P_ = ws->par;
  if (!P_) return;
  if (P_->started) {
    pthread_mutex_lock(&P_->mu);
    __atomic_store_n(&P_->quit, 1, __ATOMIC_RELEASE);
    pthread_cond_broadcast(&P_->go);
    pthread_mutex_unlock(&P_->mu);
    for (int t = 1; t < P_->started; ++t) pthread_join(P_->th[t], NULL);
  }
  for (int t = 1; P_->tws && t < P_->nt; ++t) {
    ws_t* w = &P_->tws[t];
    free(w->arg); free(w->resp); free(w->iw); free(w->w);
    free(w->tt_rhs.v); free(w->tt_rhs.at); free(w->tt_trigger.v); free(w->tt_trigger.at);
  }
  pthread_mutex_destroy(&P_->mu);
  pthread_cond_destroy(&P_->go); pthread_cond_destroy(&P_->done); pthread_cond_destroy(&P_->bar);
  free(P_->th); free(P_->tws); free(P_->lo); free(P_->hi); free(P_->glo); free(P_->ghi); free(P_->bad);
  free(P_->f);
  free(P_);
  ws->par = NULL;
}

static int copy_time_share(time_share_t* dst, const time_share_t* src, elgen_int n, elgen_int nv) {
  dst->v = NULL; dst->at = NULL;
  if (!src->v) return 1;
  dst->v = (double*)calloc((size_t)nv + 1, sizeof(double));
  dst->at = (double*)malloc(sizeof(double) * (size_t)n);
  if (!dst->v || !dst->at) return 0;
  for (elgen_int i = 0; i < n; ++i) dst->at[i] = NAN;
  return 1;
}

/* the threads of this run: `want` asked, `min_agents` followers per thread at least (0: the default); 1 also
   when one thread runs, 0 on failure */
static int par_setup(ws_t* ws, int want, elgen_int min_agents, elgen_exec* ex) {
  const elgen_int n = ws->n;
  if (want <= 1) return 1;
  if (want > ELGEN_THREADS_MAX) want = ELGEN_THREADS_MAX;
  if (min_agents <= 0) {
    min_agents = (ELGEN_THREADS_WORK + ELGEN_RHS_COST - 1) / ELGEN_RHS_COST;
    if (min_agents < 1) min_agents = 1;
  }
  int nt = want;
  if ((elgen_int)nt > n / min_agents) nt = (int)(n / min_agents);
  if (nt <= 1) {
    if (ex) {
      size_t len = strlen(ex->note);
      snprintf(ex->note + len, sizeof ex->note - len, "%sone thread: %lld followers, threads pay from %lld per thread",
               len ? "; " : "", (long long)n, (long long)min_agents);
    }
    return 1;
  }
#if SIMD_FORM
  if (ws->simd && nt > ws->simd->ngroups) nt = (int)ws->simd->ngroups;     /* whole groups per thread */
  if (nt <= 1) return 1;
#endif
  struct par_ws* P_ = (struct par_ws*)calloc(1, sizeof *P_);
  if (!P_) return 0;
  ws->par = P_;
  P_->nt = nt;
  pthread_mutex_init(&P_->mu, NULL);
  pthread_cond_init(&P_->go, NULL); pthread_cond_init(&P_->done, NULL); pthread_cond_init(&P_->bar, NULL);
  P_->th = (pthread_t*)calloc((size_t)nt, sizeof(pthread_t));
  P_->tws = (ws_t*)calloc((size_t)nt, sizeof(ws_t));
  P_->lo = (elgen_int*)calloc((size_t)nt, sizeof(elgen_int));
  P_->hi = (elgen_int*)calloc((size_t)nt, sizeof(elgen_int));
  P_->glo = (elgen_int*)calloc((size_t)nt, sizeof(elgen_int));
  P_->ghi = (elgen_int*)calloc((size_t)nt, sizeof(elgen_int));
  P_->bad = (int*)calloc((size_t)nt, sizeof(int));
  P_->f = (double*)calloc((size_t)n, sizeof(double));
  if (!P_->th || !P_->tws || !P_->lo || !P_->hi || !P_->glo || !P_->ghi || !P_->bad || !P_->f) return 0;
  /* ranges: equal shares of the followers, cut at the SIMD form's group starts */
#if SIMD_FORM
  const elgen_int ng = ws->simd ? ws->simd->ngroups : 0;
#else
  const elgen_int ng = 0;
#endif
  for (int t = 0; t < nt; ++t) {
    if (ng > 0) {
#if SIMD_FORM
      P_->glo[t] = ng * t / nt;
      P_->ghi[t] = ng * (t + 1) / nt;
      P_->lo[t] = ws->simd->groups[P_->glo[t]].i0;
      P_->hi[t] = P_->ghi[t] < ng ? ws->simd->groups[P_->ghi[t]].i0 : n;
#endif
    } else {
      P_->lo[t] = n * t / nt;
      P_->hi[t] = n * (t + 1) / nt;
    }
  }
  /* per-thread workspaces: everything shared but the call scratch (ws_alloc's sizes) and the time-only
     values' caches */
  for (int t = 0; t < nt; ++t) P_->tws[t] = *ws;
  const casadi_int sz_arg = ws->work_sz[0], sz_res = ws->work_sz[1], sz_iw = ws->work_sz[2], sz_w = ws->work_sz[3];
#if FAST_PATH
  const elgen_int nv_rhs = ws->tt_rhs.v ? n * ELGEN_FAST_NTT_RHS : 0, nv_trig = ws->tt_trigger.v ? n * ELGEN_FAST_NTT_TRIGGER : 0;
#else
  const elgen_int nv_rhs = 0, nv_trig = 0;
#endif
  for (int t = 1; t < nt; ++t) {
    ws_t* w = &P_->tws[t];
    w->par = P_;
    w->arg = (const casadi_real**)calloc((size_t)sz_arg + 8, sizeof(casadi_real*));
    w->resp = (casadi_real**)calloc((size_t)sz_res + 8, sizeof(casadi_real*));
    w->iw = (casadi_int*)calloc((size_t)sz_iw + 1, sizeof(casadi_int));
    w->w = (casadi_real*)calloc((size_t)sz_w + 1, sizeof(casadi_real));
    if (!w->arg || !w->resp || !w->iw || !w->w) return 0;
    if (!copy_time_share(&w->tt_rhs, &ws->tt_rhs, n, nv_rhs) ||
        !copy_time_share(&w->tt_trigger, &ws->tt_trigger, n, nv_trig)) return 0;
    w->tt_rhs.src = ws->tt_rhs.src;
    w->tt_trigger.src = ws->tt_trigger.src;
  }
  for (int t = 1; t < nt; ++t) {
    if (pthread_create(&P_->th[t], NULL, par_worker, &P_->tws[t]) != 0) return 0;
    P_->started = t + 1;
  }
  if (ex) {
    size_t len = strlen(ex->note);
    snprintf(ex->note + len, sizeof ex->note - len, "%s%d threads", len ? "; " : "", nt);
  }
  return 1;
}

/* -- the phases -------------------------------------------------------------------------------------------- */
typedef struct {
  const double *X, *Xin;
  double *Xs, *Xdot;
  double t, hk, t_next;
} par_args;

static elgen_int par_x0(const ws_t* ws, elgen_int i) { return i < ws->n ? XO(i) : ws->len; }

/* the closed loop of followers [lo, hi) at X (network_rhs's loop; not inlined, so a big agent's closed loop is
   compiled once more here, not once per caller) */
static __attribute__((noinline)) void rhs_range(ws_t* ws, const double* X, double t, double* Xdot, elgen_int lo,
                                                elgen_int hi) {
  double sq[P] = {0.0}, sv[P] = {0.0};
  for (elgen_int i = lo; i < hi; ++i) {
#if ELGEN_RHS_SUMS
    neighbour_sums(ws, X, i, sq, sv);
#endif
    call_rhs(ws, X + XO(i), sq, sv, ws->tau + i * P, i, &t, Xdot + XO(i));
  }
}

/* rk4's stages of one thread's followers (the one-thread arithmetic: network_rhs per follower, or the SIMD
   form per group); the threads meet between stages when a closed loop reads its neighbours' stage states */
static void par_rk4_job(ws_t* ws, int tid, void* argp) {
  const par_args* a = (const par_args*)argp;
  struct par_ws* P_ = ws->par;
  const elgen_int lo = P_->lo[tid], hi = P_->hi[tid];
  const double* X = a->X;
  double* Xs = a->Xs;
  const double t = a->t, hk = a->hk, t_next = a->t_next;
  double* Kk[4] = {ws->K[0], ws->K[1], ws->K[2], ws->K[3]};
#if SIMD_FORM
  if (ws->simd) {
    P_->bad[tid] = simd_rk4_stages_range(ws, X, t, hk, t_next, Xs, P_->glo[tid], P_->ghi[tid]);
    return;
  }
#endif
  {
    const elgen_int c0 = par_x0(ws, lo), c1 = par_x0(ws, hi);
    const double* in = X;
    const double tt[4] = {t, t + 0.5 * hk, t + 0.5 * hk, t_next};
    for (int s = 0; s < 4; ++s) {
      rhs_range(ws, in, tt[s], Kk[s], lo, hi);
#if ELGEN_RHS_SUMS
      par_barrier(ws);                     /* every follower has read the stage state */
#endif
      elgen_int c;
      if (s == 0) for (c = c0; c < c1; ++c) Xs[c] = X[c] + 0.5 * hk * Kk[0][c];
      else if (s == 1) for (c = c0; c < c1; ++c) Xs[c] = X[c] + 0.5 * hk * Kk[1][c];
      else if (s == 2) for (c = c0; c < c1; ++c) Xs[c] = X[c] + hk * Kk[2][c];
      else for (c = c0; c < c1; ++c) Xs[c] = X[c] + hk / 6.0 * (Kk[0][c] + 2.0 * Kk[1][c] + 2.0 * Kk[2][c] + Kk[3][c]);
#if ELGEN_RHS_SUMS
      par_barrier(ws);                     /* the next stage state is whole */
#endif
      in = Xs;
    }
  }
  /* the new state's check, this thread's entries (the message comes from state_ok on the calling thread) */
  {
    const double bound = ws->pb->divergence_bound;
    const double lim = bound < DBL_MAX ? bound : DBL_MAX;
    int bad = 0;
    for (elgen_int c = par_x0(ws, lo); c < par_x0(ws, hi); ++c) bad |= !(fabs(Xs[c]) <= lim);
    P_->bad[tid] = bad;
  }
}

static void par_rk4_stages(ws_t* ws, const double* X, double t, double hk, double t_next, double* Xs) {
  par_args a = {X, NULL, Xs, NULL, t, hk, t_next};
  par_run(ws, par_rk4_job, &a);
}

/* 1 when the threads or the SIMD form found every entry of the new state good (else state_ok on the whole
   state decides, and says where) */
static int par_state_good(const ws_t* ws) {
  if (!ws->par) return ws->simd && !ws->simd->bad;
  for (int t = 0; t < ws->par->nt; ++t)
    if (ws->par->bad[t]) return 0;
  return 1;
}

static void par_copy_job(ws_t* ws, int tid, void* argp) {
  const par_args* a = (const par_args*)argp;
  const elgen_int c0 = par_x0(ws, ws->par->lo[tid]), c1 = par_x0(ws, ws->par->hi[tid]);
  memcpy((double*)a->X + c0, a->Xs + c0, sizeof(double) * (size_t)(c1 - c0));
}

/* X <- Xs (the new state), on the threads */
static void copy_state(ws_t* ws, double* X, const double* Xs) {
  if (!ws->par) { memcpy(X, Xs, sizeof(double) * ws->len); return; }
  par_args a = {X, NULL, (double*)Xs, NULL, 0.0, 0.0, 0.0};
  par_run(ws, par_copy_job, &a);
}

/* the sums at X of one thread's followers (into ws->sq, ws->sv) and their trigger values at t (into f) */
static void par_trigger_job(ws_t* ws, int tid, void* argp) {
  const par_args* a = (const par_args*)argp;
  struct par_ws* P_ = ws->par;
  const elgen_int lo = P_->lo[tid], hi = P_->hi[tid];
#if SIMD_FORM
  if (ws->simd) {
    simd_trigger_round_range(ws, a->X, a->t, P_->glo[tid], P_->ghi[tid]);
    return;
  }
#endif
  for (elgen_int i = lo; i < hi; ++i) neighbour_sums(ws, a->X, i, ws->sq + i * P, ws->sv + i * P);
  for (elgen_int i = lo; i < hi; ++i)
    a->Xdot[i] = call_trigger(ws, a->X + XO(i), ws->sq + i * P, ws->sv + i * P, i, a->t);   /* (Xdot: the values) */
}

/* closed loop of one thread's followers at Xin into Xdot */
static void par_rhs_job(ws_t* ws, int tid, void* argp) {
  const par_args* a = (const par_args*)argp;
  struct par_ws* P_ = ws->par;
#if SIMD_FORM
  if (ws->simd) {
    simd_network_rhs_range(ws, a->Xin, a->t, a->Xdot, P_->glo[tid], P_->ghi[tid]);
    return;
  }
#endif
  rhs_range(ws, a->Xin, a->t, a->Xdot, P_->lo[tid], P_->hi[tid]);
}

static void par_network_rhs(ws_t* ws, const double* X, double t, double* Xdot) {
  par_args a = {NULL, X, NULL, Xdot, t, 0.0, 0.0};
  par_run(ws, par_rhs_job, &a);
}

/* the trigger round's sums and values: the scalar path forms the sums here and returns NULL (the caller
   evaluates each f), the SIMD form and threads return every follower's f */
static const double* trigger_round(ws_t* ws, const double* X, double t) {
#if SIMD_FORM
  if (ws->simd && !ws->par) {
    simd_trigger_round_range(ws, X, t, 0, ws->simd->ngroups);
    return ws->simd->f;
  }
#endif
  if (ws->par) {
#if SIMD_FORM
    double* f = ws->simd ? ws->simd->f : ws->par->f;
#else
    double* f = ws->par->f;
#endif
    par_args a = {X, NULL, NULL, f, t, 0.0, 0.0};
    par_run(ws, par_trigger_job, &a);
    return f;
  }
  all_sums(ws, X);
  return NULL;
}

#if SIMD_FORM
static void par_sync(ws_t* ws) {
  if (ws->par) par_barrier(ws);
}
#endif

#else   /* one thread */
struct par_ws { int nt; };
static void par_free(ws_t* ws) { (void)ws; }
static int par_setup(ws_t* ws, int want, elgen_int min_agents, elgen_exec* ex) {
  (void)ws; (void)min_agents;
  if (ex && want > 1) {
    size_t len = strlen(ex->note);
    snprintf(ex->note + len, sizeof ex->note - len, "%sone thread: this library has no threads", len ? "; " : "");
  }
  return 1;
}
#if SIMD_FORM
static void par_sync(ws_t* ws) { (void)ws; }
#endif
static void par_rk4_stages(ws_t* ws, const double* X, double t, double hk, double t_next, double* Xs) {
  (void)ws; (void)X; (void)t; (void)hk; (void)t_next; (void)Xs;
}
static int par_state_good(const ws_t* ws) { return ws->simd && !ws->simd->bad; }
static void copy_state(ws_t* ws, double* X, const double* Xs) { memcpy(X, Xs, sizeof(double) * ws->len); }
static void par_network_rhs(ws_t* ws, const double* X, double t, double* Xdot) {
  (void)ws; (void)X; (void)t; (void)Xdot;
}
static const double* trigger_round(ws_t* ws, const double* X, double t) {
  (void)t;
#if SIMD_FORM
  if (ws->simd) {
    simd_trigger_round_range(ws, X, t, 0, ws->simd->ngroups);
    return ws->simd->f;
  }
#endif
  all_sums(ws, X);
  return NULL;
}
#endif
