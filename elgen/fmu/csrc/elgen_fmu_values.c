/*
 * elgen FMU: setting and reading one variable, by its FMI 2.0 value reference, with the checks every layer
 * applies (hand-written, shipped with elgen). Included by the FMU's unity file after elgen_fmu_model.h.
 * A layer checks every value of a call (fmu_check_*) before it stores any (fmu_store_*): a refused call
 * changes nothing.
 *
 * A value is refused (FMU_ERROR, a message naming the variable, nothing changed) when the variable does not
 * exist, is an output or a local, is a parameter after initialization, is an input that is not finite, or
 * is a parameter outside its valid set: the rule the spec loader applies to the key the parameter comes
 * from (elgen_fmu_real_valid, elgen_fmu_real_rule in elgen_fmu_config.h). The conditions that involve
 * several values (K_i, Lambda_i symmetric positive definite) are checked when the model is built.
 */

/* vr < n (a function: no "always true" comparisons when a type has no variables) */
static int fmu_vr_in(unsigned long vr, long long n) { return (long long)vr < n; }

static const char* fmu_valid_text(int rule) {
  switch (rule) {
    case V_POSITIVE: return "a positive number";
    case V_NONNEGATIVE: return "a non-negative number";
    case V_OPEN_UNIT: return "a number strictly between 0 and 1";
    case V_AT_LEAST_ONE: return "an integer >= 1";
    default: return "a finite number";
  }
}

static int fmu_in_valid_set(double v, int rule) {
  if (!isfinite(v)) return 0;
  switch (rule) {
    case V_POSITIVE: return v > 0.0;
    case V_NONNEGATIVE: return v >= 0.0;
    case V_OPEN_UNIT: return v > 0.0 && v < 1.0;
    case V_AT_LEAST_ONE: return v >= 1.0;
    default: return 1;
  }
}

static const char* fmu_causality_text(int c) {
  return c == C_OUTPUT ? "an output" : c == C_LOCAL ? "a local variable" : c == C_INPUT ? "an input" : "a parameter";
}

/* may a parameter or an input be set in this mode? */
static int fmu_settable(const fmu_t* s, int causality, const char* name) {
  if (causality == C_OUTPUT || causality == C_LOCAL) {
    fmu_error(s, "%s is %s and cannot be set", name, fmu_causality_text(causality));
    return 0;
  }
  if (causality == C_PARAMETER && s->mode != MODE_INSTANTIATED && s->mode != MODE_INIT) {
    fmu_error(s, "parameter %s is fixed after initialization", name);
    return 0;
  }
  if (causality == C_INPUT && s->mode != MODE_INSTANTIATED && s->mode != MODE_INIT && s->mode != MODE_STEP &&
      s->mode != MODE_EVENT && s->mode != MODE_CONTINUOUS) {
    fmu_error(s, "input %s cannot be set in this state", name);
    return 0;
  }
  return 1;
}

/* may v be set at vr? (a message when not; nothing changes) */
static int fmu_check_real(const fmu_t* s, unsigned long vr, double v) {
  if (!fmu_vr_in(vr, ELGEN_FMU_NR)) {
    fmu_error(s, "unknown Real value reference %lu", vr);
    return FMU_ERROR;
  }
  const int cau = elgen_fmu_real_causality[vr];
  const char* name = elgen_fmu_real_name[vr];
  if (!fmu_settable(s, cau, name)) return FMU_ERROR;
  if (cau == C_INPUT && !isfinite(v)) {
    fmu_error(s, "input %s = %g: an input must be finite (the value is not set)", name, v);
    return FMU_ERROR;
  }
  if (cau == C_PARAMETER && !fmu_in_valid_set(v, elgen_fmu_real_valid[vr])) {
    fmu_error(s, "parameter %s = %g is outside its valid set: expected %s (%s); the value is not set", name, v,
              fmu_valid_text(elgen_fmu_real_valid[vr]), elgen_fmu_real_rule[vr]);
    return FMU_ERROR;
  }
  return FMU_OK;
}

/* store a checked value */
static void fmu_store_real(fmu_t* s, unsigned long vr, double v) {
  s->r[vr] = v;
  if (elgen_fmu_real_causality[vr] == C_INPUT && s->mode == MODE_STEP) model_input_changed(s);
}

static int fmu_check_integer(const fmu_t* s, unsigned long vr, long long v) {
  if (!fmu_vr_in(vr, ELGEN_FMU_NI)) {
    fmu_error(s, "unknown Integer value reference %lu", vr);
    return FMU_ERROR;
  }
  const int cau = elgen_fmu_int_causality[vr];
  const char* name = elgen_fmu_int_name[vr];
  if (!fmu_settable(s, cau, name)) return FMU_ERROR;
  if (cau == C_PARAMETER && !fmu_in_valid_set((double)v, elgen_fmu_int_valid[vr])) {
    fmu_error(s, "parameter %s = %lld is outside its valid set: expected %s; the value is not set", name, v,
              fmu_valid_text(elgen_fmu_int_valid[vr]));
    return FMU_ERROR;
  }
  return FMU_OK;
}

static void fmu_store_integer(fmu_t* s, unsigned long vr, long long v) { s->ints[vr] = v; }

static int fmu_check_boolean(const fmu_t* s, unsigned long vr) {
  if (!fmu_vr_in(vr, ELGEN_FMU_NB)) {
    fmu_error(s, "unknown Boolean value reference %lu", vr);
    return FMU_ERROR;
  }
  fmu_error(s, "%s is an output and cannot be set", elgen_fmu_bool_name[vr]);
  return FMU_ERROR;
}

/* read access is allowed in these modes (FMI 2.0: every mode after instantiation, for diagnostics also the
   error state); outputs are computed first in step / event / continuous-time mode */
#define MODES_GET (MODE_BIT(MODE_INSTANTIATED) | MODE_BIT(MODE_INIT) | MODE_BIT(MODE_STEP) | MODE_BIT(MODE_EVENT) | \
                   MODE_BIT(MODE_CONTINUOUS) | MODE_BIT(MODE_TERMINATED) | MODE_BIT(MODE_ERROR))

static int fmu_live(const fmu_t* s) {
  return s->model && (s->mode == MODE_STEP || s->mode == MODE_EVENT || s->mode == MODE_CONTINUOUS);
}

static int fmu_get_real(fmu_t* s, unsigned long vr, double* v) {
  if (!fmu_vr_in(vr, ELGEN_FMU_NR)) {
    fmu_error(s, "unknown Real value reference %lu", vr);
    return FMU_ERROR;
  }
  const int cau = elgen_fmu_real_causality[vr];
  if ((cau == C_OUTPUT || cau == C_LOCAL) && fmu_live(s) && model_evaluate(s) != 0) {
    s->mode = MODE_ERROR;
    return FMU_ERROR;
  }
  *v = s->r[vr];
  return FMU_OK;
}

static int fmu_get_integer(fmu_t* s, unsigned long vr, long long* v) {
  if (!fmu_vr_in(vr, ELGEN_FMU_NI)) {
    fmu_error(s, "unknown Integer value reference %lu", vr);
    return FMU_ERROR;
  }
  if (elgen_fmu_int_causality[vr] == C_OUTPUT && fmu_live(s) && model_evaluate(s) != 0) {
    s->mode = MODE_ERROR;
    return FMU_ERROR;
  }
  *v = s->ints[vr];
  return FMU_OK;
}

static int fmu_get_boolean(fmu_t* s, unsigned long vr, int* v) {
  if (!fmu_vr_in(vr, ELGEN_FMU_NB)) {
    fmu_error(s, "unknown Boolean value reference %lu", vr);
    return FMU_ERROR;
  }
  if (fmu_live(s) && model_evaluate(s) != 0) {
    s->mode = MODE_ERROR;
    return FMU_ERROR;
  }
  *v = s->bools[vr];
  return FMU_OK;
}

/* every variable at its start value (instantiation and reset) */
static void fmu_set_starts(fmu_t* s) {
  for (int k = 0; k < ELGEN_FMU_NR; ++k) s->r[k] = elgen_fmu_real_start[k];
  for (int k = 0; k < ELGEN_FMU_NI; ++k) s->ints[k] = elgen_fmu_int_start[k];
  for (int k = 0; k < ELGEN_FMU_NB; ++k) s->bools[k] = 0;
  s->time = 0.0; s->start = 0.0; s->stop = 0.0; s->stop_defined = 0;
}
