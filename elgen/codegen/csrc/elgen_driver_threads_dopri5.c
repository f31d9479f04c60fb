/*
 * elgen simulation driver: dopri5's trigger sampling on the threads (hand-written; part of elgen_driver.c's
 * translation unit, included after sample_triggers; see elgen_driver_threads.c). Each thread samples its
 * followers with its own earliest bracket as the bound; the step's earliest bracket is the least of them, and
 * the brackets at it are those the one-thread scan finds (sample_triggers says why).
 */
#if defined(ELGEN_THREADS_FORM)
typedef struct {
  double t, h;
  elgen_int nsamp;
  elgen_int* smin;                /* (nt) */
} par_sample_args;

static void par_sample_job(ws_t* ws, int tid, void* argp) {
  par_sample_args* a = (par_sample_args*)argp;
  a->smin[tid] = sample_triggers(ws, ws->par->lo[tid], ws->par->hi[tid], a->t, a->h, a->nsamp);
}

static elgen_int par_sample_triggers(ws_t* ws, double t, double h, elgen_int nsamp) {
  elgen_int smin[ELGEN_THREADS_MAX];
  par_sample_args a = {t, h, nsamp, smin};
  par_run(ws, par_sample_job, &a);
  elgen_int s_min = nsamp + 1;
  for (int k = 0; k < ws->par->nt; ++k)
    if (smin[k] < s_min) s_min = smin[k];
  return s_min;
}
#else
static elgen_int par_sample_triggers(ws_t* ws, double t, double h, elgen_int nsamp) {
  return sample_triggers(ws, 0, ws->n, t, h, nsamp);
}
#endif
