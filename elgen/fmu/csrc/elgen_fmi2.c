/*
 * elgen FMI 2.0 layer: Co-Simulation or Model Exchange (hand-written, shipped with elgen, copied into every
 * FMI 2.0 FMU). Generic over the model behind elgen_fmu_model.h; included by the FMU's unity file last.
 *
 * State machine (FMI 2.0 sections 4.2.4 and 3.2.3): instantiated -> initialization mode -> step mode (CS) or
 * event mode <-> continuous-time mode (ME) -> terminated. Every function checks that it is allowed in the
 * current mode, its pointers and its sizes: a call that is not allowed, a bad argument or a value outside
 * its valid set is an error (fmi2Error, a message through the logger) that changes nothing; a legal call
 * that fails (the model cannot be built, the simulation stops) moves the instance to the error state,
 * where only the getters, fmi2SetFMUstate, fmi2Reset and fmi2FreeInstance are allowed.
 * Memory: the instance and the FMU states come from the master's allocateMemory; the model's buffers from
 * calloc, freed by fmi2FreeInstance and fmi2Reset.
 */
#include "fmi2Functions.h"

static void emit2(const fmu_t* s, int status, const char* category, const char* text) {
  fmi2CallbackLogger log = (fmi2CallbackLogger)s->logger;
  if (log) log((fmi2ComponentEnvironment)s->env, s->name, (fmi2Status)status, category, "%s", text);
}

static int allowed(fmu_t* s, const char* fn, int mask) {
  if (!s) return 0;
  if (!(MODE_BIT(s->mode) & mask)) {
    static const char* const names[] = {"?", "instantiated", "initialization mode", "step mode", "event mode",
                                        "continuous-time mode", "terminated", "error"};
    fmu_error(s, "%s is not allowed in %s", fn, names[s->mode >= 1 && s->mode <= 7 ? s->mode : 0]);
    return 0;
  }
  return 1;
}

static int not_null(fmu_t* s, const char* fn, const char* arg, const void* p) {
  if (p) return 1;
  fmu_error(s, "%s: %s must not be NULL", fn, arg);
  return 0;
}

/* a failed legal call: the error state */
static fmi2Status failed(fmu_t* s) {
  s->mode = MODE_ERROR;
  return fmi2Error;
}

#define M_ALIVE (MODE_BIT(MODE_INSTANTIATED) | MODE_BIT(MODE_INIT) | MODE_BIT(MODE_STEP) | MODE_BIT(MODE_EVENT) | \
                 MODE_BIT(MODE_CONTINUOUS) | MODE_BIT(MODE_TERMINATED))
#define M_RUNNING (MODE_BIT(MODE_STEP) | MODE_BIT(MODE_EVENT) | MODE_BIT(MODE_CONTINUOUS))
#define M_SET (MODE_BIT(MODE_INSTANTIATED) | MODE_BIT(MODE_INIT) | M_RUNNING)

const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char* fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
  fmu_t* s = (fmu_t*)c;
  if (!s) return fmi2Error;
  if (nCategories > 0 && !not_null(s, "fmi2SetDebugLogging", "categories", categories)) return fmi2Error;
  for (size_t k = 0; k < nCategories; ++k) {
    const char* cat = categories[k];
    if (!cat || (strcmp(cat, "logEvents") != 0 && strcmp(cat, "logStatusError") != 0 && strcmp(cat, "logAll") != 0)) {
      fmu_error(s, "fmi2SetDebugLogging: unknown log category %s (logEvents, logStatusError, logAll)",
                cat ? cat : "(null)");
      return fmi2Error;
    }
  }
  s->logging = loggingOn ? 1 : 0;
  return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions* functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
  (void)fmuResourceLocation; (void)visible;
  if (!functions || !functions->allocateMemory || !functions->freeMemory) return NULL;
  fmu_t* s = (fmu_t*)functions->allocateMemory(1, sizeof(fmu_t));
  if (!s) return NULL;
  memset(s, 0, sizeof *s);
  s->emit = emit2;
  s->logger = (void (*)(void))functions->logger;
  s->env = functions->componentEnvironment;
  s->alloc = functions->allocateMemory;
  s->dealloc = functions->freeMemory;
  snprintf(s->name, sizeof s->name, "%s", instanceName ? instanceName : "elgen");
  s->logging = loggingOn ? 1 : 0;
  s->interface = ELGEN_FMU_INTERFACE;
  const fmi2Type mine = ELGEN_FMU_INTERFACE == FMU_ME ? fmi2ModelExchange : fmi2CoSimulation;
  if (fmuType != mine) {
    fmu_error(s, "this FMU supports %s only", ELGEN_FMU_INTERFACE == FMU_ME ? "Model Exchange" : "Co-Simulation");
    functions->freeMemory(s);
    return NULL;
  }
  if (!fmuGUID || strcmp(fmuGUID, ELGEN_FMU_GUID) != 0) {
    fmu_error(s, "GUID %s does not match this binary (%s)", fmuGUID ? fmuGUID : "(null)", ELGEN_FMU_GUID);
    functions->freeMemory(s);
    return NULL;
  }
  fmu_set_starts(s);
  s->mode = MODE_INSTANTIATED;
  fmu_log(s, FMU_OK, "logAll", "instantiated %s (%s)", ELGEN_FMU_MODEL, ELGEN_FMU_GUID);
  return s;
}

void fmi2FreeInstance(fmi2Component c) {
  fmu_t* s = (fmu_t*)c;
  if (!s) return;
  model_free(s);
  s->dealloc(s);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
  fmu_t* s = (fmu_t*)c;
  (void)toleranceDefined; (void)tolerance;
  if (!allowed(s, "fmi2SetupExperiment", MODE_BIT(MODE_INSTANTIATED))) return fmi2Error;
  if (!isfinite(startTime) || (stopTimeDefined && !(stopTime > startTime && isfinite(stopTime)))) {
    fmu_error(s, "fmi2SetupExperiment: bad experiment times (start %g, stop %g)", startTime, stopTime);
    return fmi2Error;
  }
  s->start = s->time = startTime;
  s->stop_defined = stopTimeDefined ? 1 : 0;
  s->stop = stopTimeDefined ? stopTime : 0.0;
  return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
  fmu_t* s = (fmu_t*)c;
  if (!allowed(s, "fmi2EnterInitializationMode", MODE_BIT(MODE_INSTANTIATED))) return fmi2Error;
  s->mode = MODE_INIT;
  return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
  fmu_t* s = (fmu_t*)c;
  if (!allowed(s, "fmi2ExitInitializationMode", MODE_BIT(MODE_INIT))) return fmi2Error;
  if (model_exit_init(s) != 0) return failed(s);
  s->mode = ELGEN_FMU_INTERFACE == FMU_ME ? MODE_EVENT : MODE_STEP;
  return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
  fmu_t* s = (fmu_t*)c;
  if (!allowed(s, "fmi2Terminate", M_RUNNING | MODE_BIT(MODE_INIT))) return fmi2Error;
  s->mode = MODE_TERMINATED;
  return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
  fmu_t* s = (fmu_t*)c;
  if (!s) return fmi2Error;
  model_free(s);
  fmu_set_starts(s);
  s->mode = MODE_INSTANTIATED;
  return fmi2OK;
}

/* ---- variables ------------------------------------------------------------------------------------- */
static int vector_args(fmu_t* s, const char* fn, const void* vr, size_t nvr, const void* value) {
  return nvr == 0 || (not_null(s, fn, "vr", vr) && not_null(s, fn, "value", value));
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
  fmu_t* s = (fmu_t*)c;
  if (!allowed(s, "fmi2GetReal", MODES_GET) || !vector_args(s, "fmi2GetReal", vr, nvr, value)) return fmi2Error;
  for (size_t k = 0; k < nvr; ++k)
    if (fmu_get_real(s, vr[k], &value[k]) != FMU_OK) return fmi2Error;
  return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
  fmu_t* s = (fmu_t*)c;
  if (!allowed(s, "fmi2GetInteger", MODES_GET) || !vector_args(s, "fmi2GetInteger", vr, nvr, value)) return fmi2Error;
  for (size_t k = 0; k < nvr; ++k) {
    long long v = 0;
    if (fmu_get_integer(s, vr[k], &v) != FMU_OK) return fmi2Error;
    value[k] = (fmi2Integer)v;
  }
  return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
  fmu_t* s = (fmu_t*)c;
  if (!allowed(s, "fmi2GetBoolean", MODES_GET) || !vector_args(s, "fmi2GetBoolean", vr, nvr, value)) return fmi2Error;
  for (size_t k = 0; k < nvr; ++k) {
    int v = 0;
    if (fmu_get_boolean(s, vr[k], &v) != FMU_OK) return fmi2Error;
    value[k] = v ? fmi2True : fmi2False;
  }
  return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
  fmu_t* s = (fmu_t*)c;
  (void)vr; (void)value;
  if (!allowed(s, "fmi2GetString", MODES_GET)) return fmi2Error;
  if (nvr == 0) return fmi2OK;
  fmu_error(s, "this FMU has no String variables");
  return fmi2Error;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
  fmu_t* s = (fmu_t*)c;
  if (!allowed(s, "fmi2SetReal", M_SET) || !vector_args(s, "fmi2SetReal", vr, nvr, value)) return fmi2Error;
  for (size_t k = 0; k < nvr; ++k)
    if (fmu_check_real(s, vr[k], value[k]) != FMU_OK) return fmi2Error;
  for (size_t k = 0; k < nvr; ++k) fmu_store_real(s, vr[k], value[k]);
  return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
  fmu_t* s = (fmu_t*)c;
  if (!allowed(s, "fmi2SetInteger", M_SET) || !vector_args(s, "fmi2SetInteger", vr, nvr, value)) return fmi2Error;
  for (size_t k = 0; k < nvr; ++k)
    if (fmu_check_integer(s, vr[k], (long long)value[k]) != FMU_OK) return fmi2Error;
  for (size_t k = 0; k < nvr; ++k) fmu_store_integer(s, vr[k], (long long)value[k]);
  return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
  fmu_t* s = (fmu_t*)c;
  if (!allowed(s, "fmi2SetBoolean", M_SET) || !vector_args(s, "fmi2SetBoolean", vr, nvr, value)) return fmi2Error;
  (void)value;
  return nvr == 0 ? fmi2OK : (fmu_check_boolean(s, vr[0]), fmi2Error);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
  fmu_t* s = (fmu_t*)c;
  (void)vr; (void)value;
  if (!allowed(s, "fmi2SetString", M_SET)) return fmi2Error;
  if (nvr == 0) return fmi2OK;
  fmu_error(s, "this FMU has no String variables");
  return fmi2Error;
}

/* ---- FMU state --------------------------------------------------------------------------------------- */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* st) {
  fmu_t* s = (fmu_t*)c;
  if (!allowed(s, "fmi2GetFMUstate", M_ALIVE) || !not_null(s, "fmi2GetFMUstate", "FMUstate", st)) return fmi2Error;
  return fmu_snapshot_take(s, st) == 0 ? fmi2OK : fmi2Error;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate st) {
  fmu_t* s = (fmu_t*)c;
  if (!allowed(s, "fmi2SetFMUstate", M_ALIVE | MODE_BIT(MODE_ERROR))) return fmi2Error;
  fmu_snapshot* z = fmu_snapshot_of(s, st);
  if (!z) return fmi2Error;
  const int r = fmu_state_read(s, z->bytes, z->size);
  return r == 0 ? fmi2OK : fmi2Error;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* st) {
  fmu_t* s = (fmu_t*)c;
  if (!s || !not_null(s, "fmi2FreeFMUstate", "FMUstate", st)) return fmi2Error;
  if (*st && !fmu_snapshot_of(s, *st)) return fmi2Error;
  fmu_snapshot_free(s, st);
  return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate st, size_t* size) {
  fmu_t* s = (fmu_t*)c;
  if (!s || !not_null(s, "fmi2SerializedFMUstateSize", "size", size)) return fmi2Error;
  fmu_snapshot* z = fmu_snapshot_of(s, st);
  if (!z) return fmi2Error;
  *size = z->size;
  return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate st, fmi2Byte b[], size_t size) {
  fmu_t* s = (fmu_t*)c;
  if (!s || !not_null(s, "fmi2SerializeFMUstate", "serializedState", b)) return fmi2Error;
  fmu_snapshot* z = fmu_snapshot_of(s, st);
  if (!z) return fmi2Error;
  if (size < z->size) {
    fmu_error(s, "fmi2SerializeFMUstate: %zu bytes given, the state has %zu", size, z->size);
    return fmi2Error;
  }
  memcpy(b, z->bytes, z->size);
  return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate* st) {
  fmu_t* s = (fmu_t*)c;
  if (!s || !not_null(s, "fmi2DeSerializeFMUstate", "FMUstate", st) ||
      !not_null(s, "fmi2DeSerializeFMUstate", "serializedState", b))
    return fmi2Error;
  if (fmu_state_check(s, (const unsigned char*)b, size) != 0) return fmi2Error;
  fmu_snapshot* z = *st ? fmu_snapshot_of(s, *st) : NULL;
  if (*st && !z) return fmi2Error;
  unsigned char* bytes = (unsigned char*)s->alloc(1, size);
  if (!bytes) { fmu_error(s, "out of memory for an FMU state of %zu bytes", size); return fmi2Error; }
  if (!z) {
    z = (fmu_snapshot*)s->alloc(1, sizeof *z);
    if (!z) { s->dealloc(bytes); fmu_error(s, "out of memory for an FMU state"); return fmi2Error; }
    memset(z, 0, sizeof *z);
    memcpy(z->magic, fmu_snapshot_magic, sizeof z->magic);
  }
  if (z->bytes) s->dealloc(z->bytes);
  memcpy(bytes, b, size);
  z->bytes = bytes;
  z->size = size;
  *st = z;
  return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real du[], fmi2Real dz[]) {
  fmu_t* s = (fmu_t*)c;
  (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
  if (s) fmu_error(s, "fmi2GetDirectionalDerivative is not supported (providesDirectionalDerivative = false)");
  return fmi2Error;
}

/* ---- Co-Simulation ------------------------------------------------------------------------------------ */
static fmi2Status not_this_interface(fmi2Component c, const char* fn) {
  fmu_t* s = (fmu_t*)c;
  if (s) fmu_error(s, "%s: this is a %s FMU", fn, ELGEN_FMU_INTERFACE == FMU_ME ? "Model Exchange" : "Co-Simulation");
  return fmi2Error;
}

static fmi2Status unsupported(fmi2Component c, const char* fn) {
  fmu_t* s = (fmu_t*)c;
  if (s) fmu_error(s, "%s is not supported by this FMU", fn);
  return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
  (void)vr; (void)nvr; (void)order; (void)value;
  return unsupported(c, "fmi2SetRealInputDerivatives (canInterpolateInputs = false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
  (void)vr; (void)nvr; (void)order; (void)value;
  return unsupported(c, "fmi2GetRealOutputDerivatives (maxOutputDerivativeOrder = 0)");
}

fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep (canRunAsynchronuously = false)"); }

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
  fmu_t* s = (fmu_t*)c;
  (void)noSetFMUStatePriorToCurrentPoint;
#if ELGEN_FMU_INTERFACE == FMU_CS
  if (!allowed(s, "fmi2DoStep", MODE_BIT(MODE_STEP))) return fmi2Error;
  if (!(h > 0.0) || !isfinite(h) || !isfinite(t) || fabs(t - s->time) > 1e-9 * (1.0 + fabs(t))) {
    fmu_error(s, "fmi2DoStep(%.17g, %.17g): the communication point must be the current time %.17g and the step "
              "positive and finite", t, h, s->time);
    return fmi2Error;
  }
  const int rc = model_do_step(s, t, h);
  return rc == 0 ? fmi2OK : rc == 1 ? fmi2Error : failed(s);
#else
  (void)t; (void)h;
  return not_this_interface(s, "fmi2DoStep");
#endif
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status* value) {
  (void)k; (void)value;
  return unsupported(c, "fmi2GetStatus");
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real* value) {
  fmu_t* s = (fmu_t*)c;
  if (s && k == fmi2LastSuccessfulTime && value && ELGEN_FMU_INTERFACE == FMU_CS) { *value = s->time; return fmi2OK; }
  return unsupported(c, "fmi2GetRealStatus (other than fmi2LastSuccessfulTime)");
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer* value) {
  (void)k; (void)value;
  return unsupported(c, "fmi2GetIntegerStatus");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean* value) {
  fmu_t* s = (fmu_t*)c;
  if (s && k == fmi2Terminated && value && ELGEN_FMU_INTERFACE == FMU_CS) { *value = fmi2False; return fmi2OK; }
  return unsupported(c, "fmi2GetBooleanStatus (other than fmi2Terminated)");
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String* value) {
  (void)k; (void)value;
  return unsupported(c, "fmi2GetStringStatus");
}

/* ---- Model Exchange ------------------------------------------------------------------------------------ */
#if ELGEN_FMU_INTERFACE == FMU_ME
#define M_EVAL (MODE_BIT(MODE_EVENT) | MODE_BIT(MODE_CONTINUOUS) | MODE_BIT(MODE_TERMINATED))

static int me_sized(fmu_t* s, const char* fn, const char* what, size_t n, size_t expected, const void* p) {
  if (!s->model) {
    fmu_error(s, "%s: the model was not initialized", fn);
    return 0;
  }
  if (n != expected) {
    fmu_error(s, "%s: %s = %zu, this FMU has %zu", fn, what, n, expected);
    return 0;
  }
  return n == 0 || not_null(s, fn, "the array", p);
}
#endif

fmi2Status fmi2EnterEventMode(fmi2Component c) {
#if ELGEN_FMU_INTERFACE == FMU_ME
  fmu_t* s = (fmu_t*)c;
  if (!allowed(s, "fmi2EnterEventMode", MODE_BIT(MODE_CONTINUOUS))) return fmi2Error;
  s->mode = MODE_EVENT;
  return fmi2OK;
#else
  return not_this_interface(c, "fmi2EnterEventMode");
#endif
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo* info) {
#if ELGEN_FMU_INTERFACE == FMU_ME
  fmu_t* s = (fmu_t*)c;
  if (!allowed(s, "fmi2NewDiscreteStates", MODE_BIT(MODE_EVENT)) ||
      !not_null(s, "fmi2NewDiscreteStates", "eventInfo", info))
    return fmi2Error;
  int changed = 0, next_defined = 0;
  double next_time = 0.0;
  if (model_event_update(s, &changed, &next_defined, &next_time) != 0) return failed(s);
  info->newDiscreteStatesNeeded = fmi2False;
  info->terminateSimulation = fmi2False;
  info->nominalsOfContinuousStatesChanged = fmi2False;
  info->valuesOfContinuousStatesChanged = fmi2False;      /* the held inputs jump, the states do not */
  info->nextEventTimeDefined = next_defined ? fmi2True : fmi2False;
  info->nextEventTime = next_time;
  return fmi2OK;
#else
  (void)info;
  return not_this_interface(c, "fmi2NewDiscreteStates");
#endif
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
#if ELGEN_FMU_INTERFACE == FMU_ME
  fmu_t* s = (fmu_t*)c;
  if (!allowed(s, "fmi2EnterContinuousTimeMode", MODE_BIT(MODE_EVENT))) return fmi2Error;
  s->mode = MODE_CONTINUOUS;
  return fmi2OK;
#else
  return not_this_interface(c, "fmi2EnterContinuousTimeMode");
#endif
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean* enterEventMode, fmi2Boolean* terminateSimulation) {
  (void)noSetFMUStatePriorToCurrentPoint;
#if ELGEN_FMU_INTERFACE == FMU_ME
  fmu_t* s = (fmu_t*)c;
  if (!allowed(s, "fmi2CompletedIntegratorStep", MODE_BIT(MODE_CONTINUOUS)) ||
      !not_null(s, "fmi2CompletedIntegratorStep", "enterEventMode", enterEventMode) ||
      !not_null(s, "fmi2CompletedIntegratorStep", "terminateSimulation", terminateSimulation))
    return fmi2Error;
  *enterEventMode = fmi2False;
  *terminateSimulation = fmi2False;
  if (model_completed_step(s) != 0) return failed(s);
  return fmi2OK;
#else
  (void)enterEventMode; (void)terminateSimulation;
  return not_this_interface(c, "fmi2CompletedIntegratorStep");
#endif
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
#if ELGEN_FMU_INTERFACE == FMU_ME
  fmu_t* s = (fmu_t*)c;
  if (!allowed(s, "fmi2SetTime", MODE_BIT(MODE_EVENT) | MODE_BIT(MODE_CONTINUOUS))) return fmi2Error;
  if (!isfinite(time) || time < s->start) {
    fmu_error(s, "fmi2SetTime(%g): the time must be finite and not before the start time %g", time, s->start);
    return fmi2Error;
  }
  return model_set_time(s, time) == 0 ? fmi2OK : failed(s);
#else
  (void)time;
  return not_this_interface(c, "fmi2SetTime");
#endif
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
#if ELGEN_FMU_INTERFACE == FMU_ME
  fmu_t* s = (fmu_t*)c;
  if (!allowed(s, "fmi2SetContinuousStates", MODE_BIT(MODE_CONTINUOUS)) ||
      !me_sized(s, "fmi2SetContinuousStates", "nx", nx, ELGEN_FMU_NXTOT, x))
    return fmi2Error;
  return model_set_x(s, x) == 0 ? fmi2OK : fmi2Error;        /* a non-finite state is refused, nothing set */
#else
  (void)x; (void)nx;
  return not_this_interface(c, "fmi2SetContinuousStates");
#endif
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
#if ELGEN_FMU_INTERFACE == FMU_ME
  fmu_t* s = (fmu_t*)c;
  if (!allowed(s, "fmi2GetDerivatives", M_EVAL) || !me_sized(s, "fmi2GetDerivatives", "nx", nx, ELGEN_FMU_NXTOT, dx))
    return fmi2Error;
  return model_derivatives(s, dx) == 0 ? fmi2OK : fmi2Error;
#else
  (void)dx; (void)nx;
  return not_this_interface(c, "fmi2GetDerivatives");
#endif
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) {
#if ELGEN_FMU_INTERFACE == FMU_ME
  fmu_t* s = (fmu_t*)c;
  if (!allowed(s, "fmi2GetEventIndicators", M_EVAL) ||
      !me_sized(s, "fmi2GetEventIndicators", "ni", nz, ELGEN_FMU_NZ, z))
    return fmi2Error;
  return model_indicators(s, z) == 0 ? fmi2OK : fmi2Error;
#else
  (void)z; (void)nz;
  return not_this_interface(c, "fmi2GetEventIndicators");
#endif
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
#if ELGEN_FMU_INTERFACE == FMU_ME
  fmu_t* s = (fmu_t*)c;
  if (!allowed(s, "fmi2GetContinuousStates", M_EVAL) ||
      !me_sized(s, "fmi2GetContinuousStates", "nx", nx, ELGEN_FMU_NXTOT, x))
    return fmi2Error;
  return model_get_x(s, x) == 0 ? fmi2OK : fmi2Error;
#else
  (void)x; (void)nx;
  return not_this_interface(c, "fmi2GetContinuousStates");
#endif
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
#if ELGEN_FMU_INTERFACE == FMU_ME
  fmu_t* s = (fmu_t*)c;
  if (!allowed(s, "fmi2GetNominalsOfContinuousStates", M_EVAL | MODE_BIT(MODE_INSTANTIATED) | MODE_BIT(MODE_INIT)))
    return fmi2Error;
  if (nx != ELGEN_FMU_NXTOT) {                       /* (the nominals need no model) */
    fmu_error(s, "fmi2GetNominalsOfContinuousStates: nx = %zu, this FMU has %d", nx, ELGEN_FMU_NXTOT);
    return fmi2Error;
  }
  if (nx > 0 && !not_null(s, "fmi2GetNominalsOfContinuousStates", "x_nominal", x_nominal)) return fmi2Error;
  for (size_t j = 0; j < nx; ++j) x_nominal[j] = 1.0;
  return fmi2OK;
#else
  (void)x_nominal; (void)nx;
  return not_this_interface(c, "fmi2GetNominalsOfContinuousStates");
#endif
}
