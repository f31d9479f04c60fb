/*
 * elgen FMU model "network": the spec's whole closed loop (leader and n followers, elgen's own plant and
 * controllers) on an elgen_stepper (elgen_api.h). Included by the FMU's unity file.
 *
 * Co-Simulation (this file): elgen_stepper's rk4 run of elgen_simulate at the spec's step h, advanced to each
 * communication point. A communication step must be a multiple of h (else the step is an error), except a
 * last step ending at the experiment's stop time (the rk4 run ends there, as elgen_simulate at t_end), and
 * it may not take more than max_internal_steps rk4 steps (an error before anything is computed). The
 * controllers' clock starts at 0 at the experiment's start time. Outputs: q[i,k], dq[i,k], tau[i,k] (the
 * held inputs) and events[i] (events so far, t = 0 included) at the current time.
 * Model Exchange: elgen_fmu_network_me.c, on the same stepper and the same building code.
 */
struct fmu_model {
  elgen_stepper* stepper;
  elgen_problem pb;
  double *par, *gains, *x0;          /* packed rows (each follower with its structure's widths) */
  elgen_int xoff[ELGEN_FMU_N];       /* follower i's offset in the state */
  double q0[ELGEN_P];
#if ELGEN_FMU_INTERFACE == FMU_ME
  double* f;                         /* (n) trigger functions at (time, x) */
  double* dx;                        /* (nx) derivatives */
  char* fire;                        /* (n) */
  int outputs_at;                    /* the outputs are those of the current (time, x) */
#endif
};

/* widths of follower i's rows */
static void agent_widths(long long i, int* nx, int* npar, int* nk) {
#if ELGEN_MIXED
  const elgen_structure* st = &elgen_structure_table[elgen_fmu_structure[i]];
  *nx = (int)st->nx; *npar = (int)st->npar; *nk = (int)st->nk;
#else
  (void)i;
  *nx = ELGEN_NX; *npar = ELGEN_NPAR; *nk = ELGEN_NK;
#endif
}

static void network_outputs(fmu_t* s) {
  struct fmu_model* m = s->model;
  const double* X = elgen_stepper_state(m->stepper);
  const double* tau = elgen_stepper_tau(m->stepper);
  const elgen_int* ev = elgen_stepper_events(m->stepper);
  for (long long i = 0; i < ELGEN_FMU_N; ++i) {
    for (int k = 0; k < ELGEN_P; ++k) {
      s->r[ELGEN_FMU_VR_Q + i * ELGEN_P + k] = X[m->xoff[i] + k];
      s->r[ELGEN_FMU_VR_DQ + i * ELGEN_P + k] = X[m->xoff[i] + ELGEN_P + k];
      s->r[ELGEN_FMU_VR_TAU + i * ELGEN_P + k] = tau[i * ELGEN_P + k];
    }
    s->ints[ELGEN_FMU_VI_EVENTS + i] = (long long)ev[i];
  }
}

static void model_free(fmu_t* s) {
  struct fmu_model* m = s->model;
  if (!m) return;
  elgen_stepper_free(m->stepper);
  free(m->par); free(m->gains); free(m->x0);
#if ELGEN_FMU_INTERFACE == FMU_ME
  free(m->f); free(m->fire); free(m->dx);
#endif
  free(m);
  s->model = NULL;
}

/* the problem and the stepper from the parameters (t = 0 at s->start); 0 on success, the model in s->model */
static int model_exit_init(fmu_t* s) {
  char why[256] = "";
  struct fmu_model* m = (struct fmu_model*)calloc(1, sizeof(struct fmu_model));
  if (!m) { fmu_error(s, "out of memory"); return 1; }
  s->model = m;
  m->par = (double*)calloc((size_t)(ELGEN_FMU_N * ELGEN_FMU_PAR_W), sizeof(double));
  m->gains = (double*)calloc((size_t)(ELGEN_FMU_N * ELGEN_FMU_K_W), sizeof(double));
  m->x0 = (double*)calloc((size_t)(ELGEN_FMU_N * ELGEN_NX), sizeof(double));
#if ELGEN_FMU_INTERFACE == FMU_ME
  m->f = (double*)calloc((size_t)ELGEN_FMU_N, sizeof(double));
  m->fire = (char*)calloc((size_t)ELGEN_FMU_N, 1);
  m->dx = (double*)calloc((size_t)ELGEN_FMU_NXTOT + 1, sizeof(double));
  if (!m->f || !m->fire || !m->dx) { model_free(s); fmu_error(s, "out of memory"); return 1; }
#endif
  if (!m->par || !m->gains || !m->x0) { model_free(s); fmu_error(s, "out of memory"); return 1; }
  elgen_int tx = 0, tp = 0, tk = 0;
  for (long long i = 0; i < ELGEN_FMU_N; ++i) {
    double par[ELGEN_FMU_PAR_W], kk[ELGEN_FMU_K_W], xc[ELGEN_FMU_XC_W];
    int nx, npar, nk;
    agent_widths(i, &nx, &npar, &nk);
    if (elgen_fmu_pack(s->r, i, par, kk, xc, why, sizeof why) != 0) {
      model_free(s);
      fmu_error(s, "parameters: %s", why);
      return 1;
    }
    m->xoff[i] = tx;
    memcpy(m->par + tp, par, sizeof(double) * (size_t)npar);
    memcpy(m->gains + tk, kk, sizeof(double) * (size_t)nk);
    for (int k = 0; k < ELGEN_P; ++k) {
      m->x0[tx + k] = s->r[ELGEN_FMU_VR_Q0 + i * ELGEN_P + k];
      m->x0[tx + ELGEN_P + k] = s->r[ELGEN_FMU_VR_DQ0 + i * ELGEN_P + k];
    }
    for (int k = 0; k < nx - 2 * ELGEN_P; ++k) m->x0[tx + 2 * ELGEN_P + k] = xc[k];
    tx += nx; tp += npar; tk += nk;
  }
  for (int k = 0; k < ELGEN_P; ++k) m->q0[k] = s->r[ELGEN_FMU_VR_LEADER + k];
  elgen_problem* pb = &m->pb;
  memset(pb, 0, sizeof *pb);
  pb->n = ELGEN_FMU_N; pb->p = ELGEN_P; pb->nm = ELGEN_NM;
#if ELGEN_MIXED
  pb->nx = tx; pb->npar = tp; pb->nk = tk;
  pb->structure = elgen_fmu_structure_ll;
#else
  pb->nx = ELGEN_NX; pb->npar = ELGEN_NPAR; pb->nk = ELGEN_NK;
#endif
  pb->indptr = elgen_fmu_indptr; pb->indices = elgen_fmu_indices; pb->weights = elgen_fmu_weights;
  pb->q0 = m->q0; pb->x0 = m->x0; pb->par = m->par; pb->gains = m->gains;
  pb->method = ELGEN_RK4;
  pb->h = ELGEN_FMU_H;
#if ELGEN_FMU_INTERFACE == FMU_ME
  if (ELGEN_FMU_TRIGGER_PERIOD > 0.0) pb->h = ELGEN_FMU_TRIGGER_PERIOD;   /* no rk4 steps: any period will do */
#endif
  pb->t_end = (ELGEN_FMU_INTERFACE == FMU_CS && s->stop_defined) ? s->stop - s->start : ELGEN_FMU_H * 1e15;
  pb->out_dt = ELGEN_FMU_H;
  pb->cap_out = 2;
  pb->divergence_bound = ELGEN_FMU_DIVERGENCE_BOUND;
  pb->zeno_window = ELGEN_FMU_ZENO_WINDOW;
  pb->zeno_events = ELGEN_FMU_ZENO_EVENTS;
  pb->zeno_min_interval = ELGEN_FMU_ZENO_MIN_INTERVAL;
  pb->max_steps = (elgen_int)4e18;
  pb->max_events = (elgen_int)4e18;
  pb->trigger_period = ELGEN_FMU_TRIGGER_PERIOD;      /* the spec's periodic evaluation and link */
  pb->delay_min = ELGEN_FMU_DELAY_MIN; pb->delay_max = ELGEN_FMU_DELAY_MAX;
  pb->loss = ELGEN_FMU_LOSS; pb->seed = ELGEN_FMU_SEED; pb->retry = ELGEN_FMU_H;
  if (ELGEN_FMU_SATURATE) { pb->tau_max = elgen_fmu_tau_max; pb->saturate = 1; }   /* [simulation] saturate */
  int status = 0;
  m->stepper = elgen_stepper_new(pb, &status, why, (int)sizeof why);
  if (!m->stepper) {
    model_free(s);
    fmu_error(s, "cannot start the simulation: %s", why);
    return 1;
  }
  network_outputs(s);
  return 0;
}

static void model_input_changed(fmu_t* s) { (void)s; }

/* FMU state: whether the model exists, then the stepper's bytes (elgen_stepper_save) */
static size_t model_state_size(const fmu_t* s) {
  return sizeof(int) + (s->model ? elgen_stepper_state_size(s->model->stepper) : 0);
}

static int model_state_save(const fmu_t* s, unsigned char* buf, size_t size) {
  const int has = s->model != NULL;
  if (size < model_state_size(s)) return 1;
  memcpy(buf, &has, sizeof has);
  if (has && elgen_stepper_save(s->model->stepper, buf + sizeof has, size - sizeof has) != ELGEN_OK) {
    fmu_error(s, "cannot save the simulation's state");
    return 1;
  }
  return 0;
}

static int model_state_load(fmu_t* s, const unsigned char* buf, size_t size) {
  int has = 0;
  if (size < sizeof has) { fmu_error(s, "the FMU state is truncated"); return 1; }
  memcpy(&has, buf, sizeof has);
  model_free(s);
  if (!has) return size == sizeof has ? 0 : (fmu_error(s, "the FMU state has trailing bytes"), 1);
  if (model_exit_init(s) != 0) return 1;          /* the problem from the restored parameters */
  int st = elgen_stepper_restore(s->model->stepper, buf + sizeof has, size - sizeof has);
  if (st != ELGEN_OK) {
    fmu_error(s, "the FMU state's simulation part does not fit this FMU (%s)",
              st == ELGEN_NO_MEMORY ? "out of memory" : "sizes differ");
    return 1;
  }
  network_outputs(s);
#if ELGEN_FMU_INTERFACE == FMU_ME
  s->model->outputs_at = 0;
#endif
  return 0;
}

#if ELGEN_FMU_INTERFACE == FMU_CS
static int model_evaluate(fmu_t* s) { (void)s; return 0; }

/* 0: done; 1: refused (a step that is not a multiple of h, beyond the stop time or longer than
   max_internal_steps: nothing computed); 2: the simulation stopped (a guard) */
static int model_do_step(fmu_t* s, double t, double h) {
  struct fmu_model* m = s->model;
  const double rel = (t + h - s->start) / ELGEN_FMU_H;
  const int last = s->stop_defined && fabs(t + h - s->stop) <= 1e-9 * (1.0 + fabs(s->stop));
  if (s->stop_defined && !last && t + h > s->stop) {
    fmu_error(s, "doStep(%.17g, %.17g) goes beyond the stop time %.17g", t, h, s->stop);
    return 1;
  }
  const double now = (double)elgen_stepper_step_index(m->stepper);
  double k = last ? ceil((s->stop - s->start) / ELGEN_FMU_H - 1e-9) : nearbyint(rel);
  if (!(k - now <= (double)s->ints[ELGEN_FMU_VI_MAX_INTERNAL_STEPS])) {
    fmu_error(s, "doStep(%.17g, %.17g) needs %.0f rk4 steps of h = %.17g, more than max_internal_steps = %lld "
              "(nothing was computed; raise max_internal_steps or take shorter communication steps)",
              t, h, k - now, ELGEN_FMU_H, s->ints[ELGEN_FMU_VI_MAX_INTERNAL_STEPS]);
    return 1;
  }
  if (!last && (fabs(rel - k) > 1e-7 || k < now)) {
    fmu_error(s, "doStep(%.17g, %.17g): the communication step must be a multiple of the simulation step "
              "h = %.17g", t, h, ELGEN_FMU_H);
    return 1;
  }
  elgen_int before = elgen_stepper_step_index(m->stepper);
  const elgen_int* ev = elgen_stepper_events(m->stepper);
  long long total_before = 0, total_after = 0;
  for (long long i = 0; i < ELGEN_FMU_N; ++i) total_before += ev[i];
  int st = elgen_stepper_advance(m->stepper, (elgen_int)k);
  for (long long i = 0; i < ELGEN_FMU_N; ++i) total_after += ev[i];
  network_outputs(s);
  if (st != ELGEN_OK) {
    fmu_error(s, "simulation stopped at t = %.17g: %s", elgen_stepper_time(m->stepper),
              elgen_stepper_message(m->stepper));
    s->time = s->start + elgen_stepper_time(m->stepper);
    return 2;
  }
  s->time = last ? s->stop : s->start + (double)elgen_stepper_step_index(m->stepper) * ELGEN_FMU_H;
  if (s->start == 0.0 && !last) s->time = elgen_stepper_time(m->stepper);
  if (total_after > total_before)
    fmu_log(s, FMU_OK, "logEvents", "%lld events in (%.17g, %.17g] (steps %lld..%lld)", total_after - total_before,
            t, s->time, (long long)before, (long long)elgen_stepper_step_index(m->stepper));
  return 0;
}
#endif
