/*
 * elgen FMU model "network", Model Exchange form: the closed loop for a master that integrates it with its
 * own solver and locates the events itself (elgen_fmu_model.h). Included by the FMU's unity file after
 * elgen_fmu_network.c (the same stepper, built the same way; advance is not used).
 *
 * Continuous states: every follower's row of elgen's state vector in its order (q_i, q̇_i, then μ_i or Θ̂_i,
 * then a dynamic or custom trigger's η_i). Discrete states: the held inputs τ_i and the trigger memories.
 * Event indicators (not with the periodic rule): z_i = f_i(t, x), follower i's trigger function with its
 * held memory: f_i < 0 between its events, and an event of follower i is the instant where z_i reaches 0
 * from below. At an event instant (fmi2NewDiscreteStates) every follower with f_i >= 0 there has an event
 * (simultaneous events together, as elgen's dopri5): its input and memory are sampled and held, after
 * which f_i < 0 again; the continuous states do not jump. t = start time is an event of every follower.
 * Periodic rule: no event indicators; a time event at every t = k·period where the triggers are evaluated.
 * Guards: elgen's Zeno guards at every event (an error), the divergence bound after every completed
 * integrator step (an error).
 */
static double me_clock(const fmu_t* s) { return s->time - s->start; }

static int model_evaluate(fmu_t* s) {
  struct fmu_model* m = s->model;
  if (!m || m->outputs_at) return 0;
  const double* X = elgen_stepper_state(m->stepper);
  const double* tau = elgen_stepper_tau(m->stepper);
  const elgen_int* ev = elgen_stepper_events(m->stepper);
  double* dx = m->dx;
  for (int j = 0; j < ELGEN_FMU_NXTOT; ++j) s->r[elgen_fmu_x_vr[j]] = X[j];
  for (long long i = 0; i < ELGEN_FMU_N; ++i) {
    for (int k = 0; k < ELGEN_P; ++k) s->r[ELGEN_FMU_VR_TAU + i * ELGEN_P + k] = tau[i * ELGEN_P + k];
    s->ints[ELGEN_FMU_VI_EVENTS + i] = (long long)ev[i];
  }
  elgen_stepper_rates(m->stepper, dx);
  for (int j = 0; j < ELGEN_FMU_NXTOT; ++j) s->r[elgen_fmu_dx_vr[j]] = dx[j];
  m->outputs_at = 1;
  return 0;
}

static int model_set_time(fmu_t* s, double t) {
  s->time = t;
  elgen_stepper_set(s->model->stepper, me_clock(s), NULL);
  s->model->outputs_at = 0;
  return 0;
}

static int model_get_x(fmu_t* s, double* x) {
  memcpy(x, elgen_stepper_state(s->model->stepper), sizeof(double) * (size_t)ELGEN_FMU_NXTOT);
  return 0;
}

static int model_set_x(fmu_t* s, const double* x) {
  for (int j = 0; j < ELGEN_FMU_NXTOT; ++j)
    if (!isfinite(x[j])) {
      fmu_error(s, "continuous state %d (%s) = %g is not finite (the states are not set)", j,
                elgen_fmu_real_name[elgen_fmu_x_vr[j]], x[j]);
      return 1;
    }
  elgen_stepper_set(s->model->stepper, me_clock(s), x);
  s->model->outputs_at = 0;
  return 0;
}

static int model_derivatives(fmu_t* s, double* dx) {
  elgen_stepper_rates(s->model->stepper, dx);
  for (int j = 0; j < ELGEN_FMU_NXTOT; ++j)
    if (!isfinite(dx[j])) {
      fmu_error(s, "the derivative of %s is not finite at t = %.17g", elgen_fmu_real_name[elgen_fmu_x_vr[j]], s->time);
      return 1;
    }
  return 0;
}

static int me_triggers(fmu_t* s) {
  struct fmu_model* m = s->model;
  elgen_stepper_triggers(m->stepper, m->f);
  for (long long i = 0; i < ELGEN_FMU_N; ++i)
    if (isnan(m->f[i])) {
      fmu_error(s, "the trigger function of follower %lld is NaN at t = %.17g", i + 1, s->time);
      return 1;
    }
  return 0;
}

static int model_indicators(fmu_t* s, double* z) {
#if ELGEN_FMU_NZ > 0
  if (me_triggers(s) != 0) return 1;
  memcpy(z, s->model->f, sizeof(double) * (size_t)ELGEN_FMU_N);
#else
  (void)s; (void)z;
#endif
  return 0;
}

static int model_event_update(fmu_t* s, int* changed, int* next_defined, double* next_time) {
  struct fmu_model* m = s->model;
  const double t = me_clock(s);
  int sample = 1;
  *changed = 0;
  *next_defined = 0;
  *next_time = 0.0;
  if (ELGEN_FMU_TRIGGER_PERIOD > 0.0) {          /* the periodic rule: the triggers at t = k·period only */
    const double P_ = ELGEN_FMU_TRIGGER_PERIOD, kk = nearbyint(t / P_);
    sample = fabs(t - kk * P_) <= 1e-9 * P_;
    *next_defined = 1;
    *next_time = s->start + ((sample ? kk : floor(t / P_)) + 1.0) * P_;
  }
  if (!sample) return 0;
  if (me_triggers(s) != 0) return 1;
  for (long long i = 0; i < ELGEN_FMU_N; ++i) {
    m->fire[i] = m->f[i] >= 0.0;
    *changed |= m->fire[i];
  }
  if (!*changed) return 0;
  int st = elgen_stepper_fire(m->stepper, m->fire);
  m->outputs_at = 0;
  if (st != ELGEN_OK) {
    fmu_error(s, "simulation stopped at t = %.17g: %s", s->time, elgen_stepper_message(m->stepper));
    return 1;
  }
  if (s->logging)
    for (long long i = 0; i < ELGEN_FMU_N; ++i)
      if (m->fire[i])
        fmu_log(s, FMU_OK, "logEvents", "event of follower %lld at t = %.17g (%lld so far)", i + 1, s->time,
                (long long)elgen_stepper_events(m->stepper)[i]);
  return 0;
}

static int model_completed_step(fmu_t* s) {
  const double* X = elgen_stepper_state(s->model->stepper);
  for (int j = 0; j < ELGEN_FMU_NXTOT; ++j)
    if (!(fabs(X[j]) <= ELGEN_FMU_DIVERGENCE_BOUND)) {
      fmu_error(s, "diverged at t = %.17g: %s = %g is beyond the divergence bound %g", s->time,
                elgen_fmu_real_name[elgen_fmu_x_vr[j]], X[j], (double)ELGEN_FMU_DIVERGENCE_BOUND);
      return 1;
    }
  return 0;
}
