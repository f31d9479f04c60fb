/*
 * elgen FMU model "controller": one follower's event-triggered controller (elgen_controller.h) as a
 * co-simulation model (elgen_fmu_model.h), for the FMI 2.0 and 3.0 layers. Included by the FMU's unity file.
 *
 * Semantics: at a communication point t the master sets the inputs q, dq, sq, sv measured at t;
 * the trigger is evaluated at t once, on the first read of an output or at fmi2DoStep(t, h),
 * whichever comes first (reading the outputs again returns the same values; setting an input at t
 * again re-evaluates from the state before t's evaluation). tau is the input held from t on, event
 * says whether t is an event, events counts the events so far (the one at the start time included).
 * fmi2DoStep(t, h) moves to t + h (a point k h of the spec's rk4 grid is taken as k h, the time
 * elgen_simulate uses there); the internal states (mu_i, theta_hat_i) are integrated over
 * [t, t + h] by Heun's rule with the measurements at t and t + h (elgen_controller.h, mode SAMPLED),
 * which completes at the evaluation at t + h. A plant integrated by RK4 with tau held over each
 * step of h is then exactly elgen_simulate's rk4 (for constant_gain bit for bit; the internal
 * states of variable_gain / adaptive to second order in h).
 */
struct fmu_model {
  elgen_controller c, before;    /* the controller, and its state before the evaluation at time */
  int evaluated;
};

/* the controller from the parameters (t0 = s->time); 0 on success */
static int controller_build(fmu_t* s, struct fmu_model* m) {
  double par[ELGEN_FMU_PAR_W], k[ELGEN_FMU_K_W], xc[ELGEN_FMU_XC_W];
  char why[256] = "";
  if (elgen_fmu_pack(s->r, 0, par, k, xc, why, sizeof why) != 0) {
    fmu_error(s, "parameters: %s", why);
    return 1;
  }
  int st = elgen_controller_init_structure(&m->c, elgen_fmu_structure[0], par, k, xc, s->time, ELGEN_CTRL_SAMPLED);
  if (st != ELGEN_CTRL_OK) {
    fmu_error(s, "elgen_controller_init failed: %s", st == ELGEN_CTRL_NOT_FINITE ? "a parameter is not finite"
                                                                              : "bad argument");
    return 1;
  }
  if (ELGEN_FMU_SATURATE && elgen_controller_set_saturation(&m->c, elgen_fmu_tau_max) != ELGEN_CTRL_OK) {
    fmu_error(s, "the torque budget tau_max is not positive");
    return 1;
  }
  m->before = m->c;
  m->evaluated = 0;
  return 0;
}

static int model_exit_init(fmu_t* s) {
  struct fmu_model* m = (struct fmu_model*)calloc(1, sizeof(struct fmu_model));
  if (!m) { fmu_error(s, "out of memory"); return 1; }
  if (controller_build(s, m) != 0) { free(m); return 1; }
  s->model = m;
  return 0;
}

static void model_input_changed(fmu_t* s) {
  struct fmu_model* m = s->model;
  if (m && m->evaluated) {                  /* new inputs at the same t: evaluate again from before */
    m->c = m->before;
    m->evaluated = 0;
  }
}

static const char* ctrl_status_text(int st) {
  switch (st) {
    case ELGEN_CTRL_NOT_FINITE: return "an input is NaN or infinite";
    case ELGEN_CTRL_BAD_TIME: return "time went back";
    case ELGEN_CTRL_NAN: return "the trigger or the new input evaluated to NaN/inf";
    default: return "controller error";
  }
}

static int model_evaluate(fmu_t* s) {
  struct fmu_model* m = s->model;
  double tau[ELGEN_P];
  int event = 0;
  if (!m || m->evaluated) return 0;
  m->before = m->c;
  int st = elgen_controller_step(&m->c, s->time, s->r + ELGEN_FMU_VR_Q, s->r + ELGEN_FMU_VR_DQ,
                                 s->r + ELGEN_FMU_VR_SQ, s->r + ELGEN_FMU_VR_SV, tau, &event);
  if (st != ELGEN_CTRL_OK) {
    /* the held input stays in the outputs; the controller is unchanged */
    fmu_error(s, "controller step at t = %.17g: %s (the held tau is unchanged)", s->time, ctrl_status_text(st));
    return 1;
  }
  for (int k = 0; k < ELGEN_P; ++k) s->r[ELGEN_FMU_VR_TAU + k] = tau[k];
  s->bools[ELGEN_FMU_VB_EVENT] = event ? 1 : 0;
  s->ints[ELGEN_FMU_VI_EVENTS] = (long long)m->c.events;
  m->evaluated = 1;
  if (event) fmu_log(s, FMU_OK, "logEvents", "event at t = %.17g (%lld so far)", s->time, (long long)m->c.events);
  return 0;
}

/* t + h; a point of the spec's rk4 grid k h is taken as k h, the time elgen_simulate uses there */
static double next_time(double t, double h) {
  double tn = t + h, k = nearbyint(tn / ELGEN_FMU_H);
  return (k > 0.0 && fabs(tn / ELGEN_FMU_H - k) < 1e-7) ? k * ELGEN_FMU_H : tn;
}

/* 0: done; 2: the evaluation at t failed */
static int model_do_step(fmu_t* s, double t, double h) {
  if (model_evaluate(s) != 0) return 2;
  s->time = next_time(t, h);
  s->model->evaluated = 0;
  return 0;
}

static void model_free(fmu_t* s) {
  free(s->model);
  s->model = NULL;
}

/* FMU state: the controller struct (its pointer members are scratch, reassigned at every call), the one
   before the evaluation at the current time, and whether that evaluation happened */
static size_t model_state_size(const fmu_t* s) {
  return sizeof(int) + (s->model ? 2 * sizeof(elgen_controller) + sizeof(int) : 0);
}

static int model_state_save(const fmu_t* s, unsigned char* buf, size_t size) {
  const int has = s->model != NULL;
  if (size < model_state_size(s)) return 1;
  memcpy(buf, &has, sizeof has);
  if (!has) return 0;
  buf += sizeof has;
  memcpy(buf, &s->model->c, sizeof(elgen_controller)); buf += sizeof(elgen_controller);
  memcpy(buf, &s->model->before, sizeof(elgen_controller)); buf += sizeof(elgen_controller);
  memcpy(buf, &s->model->evaluated, sizeof(int));
  return 0;
}

/* the sizes and the structure a controller built from these parameters has (a restored struct must match) */
static int controller_consistent(const elgen_controller* a, const elgen_controller* b) {
  return a->magic == b->magic && a->structure == b->structure && a->nc == b->nc && a->npar == b->npar &&
         a->nk == b->nk && (a->mode == ELGEN_CTRL_SAMPLED || a->mode == ELGEN_CTRL_EXTERNAL);
}

static int model_state_load(fmu_t* s, const unsigned char* buf, size_t size) {
  int has = 0;
  if (size < sizeof has) { fmu_error(s, "the FMU state is truncated"); return 1; }
  memcpy(&has, buf, sizeof has);
  model_free(s);
  if (!has) return size == sizeof has ? 0 : (fmu_error(s, "the FMU state has trailing bytes"), 1);
  if (size != sizeof has + 2 * sizeof(elgen_controller) + sizeof(int)) {
    fmu_error(s, "the FMU state's controller part has %zu bytes, expected %zu", size - sizeof has,
              2 * sizeof(elgen_controller) + sizeof(int));
    return 1;
  }
  if (model_exit_init(s) != 0) return 1;          /* validates the restored parameters */
  struct fmu_model* m = s->model;
  elgen_controller fresh = m->c;
  buf += sizeof has;
  memcpy(&m->c, buf, sizeof(elgen_controller)); buf += sizeof(elgen_controller);
  memcpy(&m->before, buf, sizeof(elgen_controller)); buf += sizeof(elgen_controller);
  memcpy(&m->evaluated, buf, sizeof(int));
  if (!controller_consistent(&m->c, &fresh) || (m->evaluated && !controller_consistent(&m->before, &fresh))) {
    fmu_error(s, "the FMU state's controller does not match this FMU's parameters");
    return 1;
  }
  m->evaluated = m->evaluated ? 1 : 0;
  return 0;
}
