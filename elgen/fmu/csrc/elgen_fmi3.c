/*
 * elgen FMI 3.0 layer: Co-Simulation (hand-written, shipped with elgen, copied into every FMI 3.0 FMU). Generic
 * over the model behind elgen_fmu_model.h, the same models as the FMI 2.0 layer; included by the FMU's unity
 * file last.
 *
 * Variables: FMI 3.0 value reference 0 is time; every other one is a scalar or an array variable whose
 * elements (row-major) are the FMI 2.0 variables the model reads and writes (elgen_fmu3_* tables of
 * elgen_fmu_config.h), so an FMI 3.0 FMU computes exactly what the FMI 2.0 one computes.
 * State machine (FMI 3.0 section 4.2, no event mode): instantiated -> initialization mode -> step mode ->
 * terminated. As in the FMI 2.0 layer, a call that is not allowed, a bad argument or a value outside its
 * valid set is an error that changes nothing; a legal call that fails moves the instance to the error state
 * (getters, fmi3SetFMUState, fmi3Reset and fmi3FreeInstance remain). Memory: calloc / free.
 */
#include "fmi3Functions.h"

#define T3_TIME 0
#define T3_FLOAT64 1
#define T3_INT32 2
#define T3_BOOLEAN 3

static void emit3(const fmu_t* s, int status, const char* category, const char* text) {
  fmi3LogMessageCallback log = (fmi3LogMessageCallback)s->logger;
  if (log) log((fmi3InstanceEnvironment)s->env, (fmi3Status)status, category, text);
}

static void* fmu3_calloc(size_t n, size_t size) { return calloc(n, size); }

static int allowed3(fmu_t* s, const char* fn, int mask) {
  if (!s) return 0;
  if (!(MODE_BIT(s->mode) & mask)) {
    static const char* const names[] = {"?", "instantiated", "initialization mode", "step mode", "event mode",
                                        "continuous-time mode", "terminated", "error"};
    fmu_error(s, "%s is not allowed in %s", fn, names[s->mode >= 1 && s->mode <= 7 ? s->mode : 0]);
    return 0;
  }
  return 1;
}

static int not_null3(fmu_t* s, const char* fn, const char* arg, const void* p) {
  if (p) return 1;
  fmu_error(s, "%s: %s must not be NULL", fn, arg);
  return 0;
}

static fmi3Status failed3(fmu_t* s) {
  s->mode = MODE_ERROR;
  return fmi3Error;
}

#define M3_ALIVE (MODE_BIT(MODE_INSTANTIATED) | MODE_BIT(MODE_INIT) | MODE_BIT(MODE_STEP) | MODE_BIT(MODE_TERMINATED))
#define M3_SET (MODE_BIT(MODE_INSTANTIATED) | MODE_BIT(MODE_INIT) | MODE_BIT(MODE_STEP))

const char* fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
  fmu_t* s = (fmu_t*)instance;
  if (!s) return fmi3Error;
  if (nCategories > 0 && !not_null3(s, "fmi3SetDebugLogging", "categories", categories)) return fmi3Error;
  for (size_t k = 0; k < nCategories; ++k) {
    const char* cat = categories[k];
    if (!cat || (strcmp(cat, "logEvents") != 0 && strcmp(cat, "logStatusError") != 0 && strcmp(cat, "logAll") != 0)) {
      fmu_error(s, "fmi3SetDebugLogging: unknown log category %s (logEvents, logStatusError, logAll)",
                cat ? cat : "(null)");
      return fmi3Error;
    }
  }
  s->logging = loggingOn ? 1 : 0;
  return fmi3OK;
}

static void refuse_instance(fmi3LogMessageCallback log, fmi3InstanceEnvironment env, const char* why) {
  if (log) log(env, fmi3Error, "logStatusError", why);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
  (void)resourcePath; (void)visible; (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
  (void)intermediateUpdate;
  if (eventModeUsed) {
    refuse_instance(logMessage, instanceEnvironment, "this FMU has no event mode (hasEventMode = false)");
    return NULL;
  }
  if (nRequiredIntermediateVariables > 0) {
    refuse_instance(logMessage, instanceEnvironment, "this FMU provides no intermediate updates");
    return NULL;
  }
  if (!instantiationToken || strcmp(instantiationToken, ELGEN_FMU_GUID) != 0) {
    refuse_instance(logMessage, instanceEnvironment, "the instantiation token does not match this binary");
    return NULL;
  }
  fmu_t* s = (fmu_t*)calloc(1, sizeof(fmu_t));
  if (!s) return NULL;
  s->emit = emit3;
  s->logger = (void (*)(void))logMessage;
  s->env = instanceEnvironment;
  s->alloc = fmu3_calloc;
  s->dealloc = free;
  snprintf(s->name, sizeof s->name, "%s", instanceName ? instanceName : "elgen");
  s->logging = loggingOn ? 1 : 0;
  s->interface = FMU_CS;
  fmu_set_starts(s);
  s->mode = MODE_INSTANTIATED;
  fmu_log(s, FMU_OK, "logAll", "instantiated %s (%s)", ELGEN_FMU_MODEL, ELGEN_FMU_GUID);
  return s;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
  (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
  refuse_instance(logMessage, instanceEnvironment, "this FMU supports Co-Simulation only");
  return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
  (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
  (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
  refuse_instance(logMessage, instanceEnvironment, "this FMU supports Co-Simulation only");
  return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
  fmu_t* s = (fmu_t*)instance;
  if (!s) return;
  model_free(s);
  free(s);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
  fmu_t* s = (fmu_t*)instance;
  (void)toleranceDefined; (void)tolerance;
  if (!allowed3(s, "fmi3EnterInitializationMode", MODE_BIT(MODE_INSTANTIATED))) return fmi3Error;
  if (!isfinite(startTime) || (stopTimeDefined && !(stopTime > startTime && isfinite(stopTime)))) {
    fmu_error(s, "fmi3EnterInitializationMode: bad experiment times (start %g, stop %g)", startTime, stopTime);
    return fmi3Error;
  }
  s->start = s->time = startTime;
  s->stop_defined = stopTimeDefined ? 1 : 0;
  s->stop = stopTimeDefined ? stopTime : 0.0;
  s->mode = MODE_INIT;
  return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
  fmu_t* s = (fmu_t*)instance;
  if (!allowed3(s, "fmi3ExitInitializationMode", MODE_BIT(MODE_INIT))) return fmi3Error;
  if (model_exit_init(s) != 0) return failed3(s);
  s->mode = MODE_STEP;
  return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
  fmu_t* s = (fmu_t*)instance;
  if (!allowed3(s, "fmi3Terminate", MODE_BIT(MODE_STEP) | MODE_BIT(MODE_INIT))) return fmi3Error;
  s->mode = MODE_TERMINATED;
  return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
  fmu_t* s = (fmu_t*)instance;
  if (!s) return fmi3Error;
  model_free(s);
  fmu_set_starts(s);
  s->mode = MODE_INSTANTIATED;
  return fmi3OK;
}

/* ---- variables ------------------------------------------------------------------------------------- */
/* the value references name variables of type t and hold nValues elements in all */
static int check_refs(fmu_t* s, const char* fn, const fmi3ValueReference vr[], size_t nvr, const void* values,
                      size_t nValues, int t) {
  size_t total = 0;
  if (nvr > 0 && !not_null3(s, fn, "valueReferences", vr)) return 0;
  for (size_t k = 0; k < nvr; ++k) {
    if (vr[k] >= (fmi3ValueReference)ELGEN_FMU3_NV) {
      fmu_error(s, "%s: unknown value reference %u", fn, (unsigned)vr[k]);
      return 0;
    }
    const int vt = elgen_fmu3_type[vr[k]];
    if (vt != t && !(t == T3_FLOAT64 && vt == T3_TIME)) {
      fmu_error(s, "%s: %s (value reference %u) is not of this type", fn, elgen_fmu3_name[vr[k]], (unsigned)vr[k]);
      return 0;
    }
    total += vt == T3_TIME ? 1 : (size_t)elgen_fmu3_count[vr[k]];
  }
  if (total != nValues) {
    fmu_error(s, "%s: the value references hold %zu values, nValues = %zu", fn, total, nValues);
    return 0;
  }
  return nValues == 0 || not_null3(s, fn, "values", values);
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 values[],
                          size_t nValues) {
  fmu_t* s = (fmu_t*)instance;
  if (!allowed3(s, "fmi3GetFloat64", MODES_GET) || !check_refs(s, "fmi3GetFloat64", vr, nvr, values, nValues,
                                                                T3_FLOAT64))
    return fmi3Error;
  size_t at = 0;
  for (size_t k = 0; k < nvr; ++k) {
    if (elgen_fmu3_type[vr[k]] == T3_TIME) { values[at++] = s->time; continue; }
    for (int e = 0; e < elgen_fmu3_count[vr[k]]; ++e)
      if (fmu_get_real(s, (unsigned long)elgen_fmu3_element[elgen_fmu3_first[vr[k]] + e], &values[at++]) != FMU_OK)
        return fmi3Error;
  }
  return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Int32 values[],
                        size_t nValues) {
  fmu_t* s = (fmu_t*)instance;
  if (!allowed3(s, "fmi3GetInt32", MODES_GET) || !check_refs(s, "fmi3GetInt32", vr, nvr, values, nValues, T3_INT32))
    return fmi3Error;
  size_t at = 0;
  for (size_t k = 0; k < nvr; ++k)
    for (int e = 0; e < elgen_fmu3_count[vr[k]]; ++e) {
      long long v = 0;
      if (fmu_get_integer(s, (unsigned long)elgen_fmu3_element[elgen_fmu3_first[vr[k]] + e], &v) != FMU_OK)
        return fmi3Error;
      values[at++] = (fmi3Int32)v;
    }
  return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Boolean values[],
                          size_t nValues) {
  fmu_t* s = (fmu_t*)instance;
  if (!allowed3(s, "fmi3GetBoolean", MODES_GET) || !check_refs(s, "fmi3GetBoolean", vr, nvr, values, nValues,
                                                                T3_BOOLEAN))
    return fmi3Error;
  size_t at = 0;
  for (size_t k = 0; k < nvr; ++k)
    for (int e = 0; e < elgen_fmu3_count[vr[k]]; ++e) {
      int v = 0;
      if (fmu_get_boolean(s, (unsigned long)elgen_fmu3_element[elgen_fmu3_first[vr[k]] + e], &v) != FMU_OK)
        return fmi3Error;
      values[at++] = v ? fmi3True : fmi3False;
    }
  return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
  fmu_t* s = (fmu_t*)instance;
  if (!allowed3(s, "fmi3SetFloat64", M3_SET) || !check_refs(s, "fmi3SetFloat64", vr, nvr, values, nValues,
                                                             T3_FLOAT64))
    return fmi3Error;
  size_t at = 0;
  for (size_t k = 0; k < nvr; ++k) {                     /* every value checked before any is stored */
    if (elgen_fmu3_type[vr[k]] == T3_TIME) {
      fmu_error(s, "fmi3SetFloat64: time is the independent variable and cannot be set");
      return fmi3Error;
    }
    for (int e = 0; e < elgen_fmu3_count[vr[k]]; ++e, ++at)
      if (fmu_check_real(s, (unsigned long)elgen_fmu3_element[elgen_fmu3_first[vr[k]] + e], values[at]) != FMU_OK)
        return fmi3Error;
  }
  at = 0;
  for (size_t k = 0; k < nvr; ++k)
    for (int e = 0; e < elgen_fmu3_count[vr[k]]; ++e, ++at)
      fmu_store_real(s, (unsigned long)elgen_fmu3_element[elgen_fmu3_first[vr[k]] + e], values[at]);
  return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 values[],
                        size_t nValues) {
  fmu_t* s = (fmu_t*)instance;
  if (!allowed3(s, "fmi3SetInt32", M3_SET) || !check_refs(s, "fmi3SetInt32", vr, nvr, values, nValues, T3_INT32))
    return fmi3Error;
  size_t at = 0;
  for (size_t k = 0; k < nvr; ++k)
    for (int e = 0; e < elgen_fmu3_count[vr[k]]; ++e, ++at)
      if (fmu_check_integer(s, (unsigned long)elgen_fmu3_element[elgen_fmu3_first[vr[k]] + e], values[at]) != FMU_OK)
        return fmi3Error;
  at = 0;
  for (size_t k = 0; k < nvr; ++k)
    for (int e = 0; e < elgen_fmu3_count[vr[k]]; ++e, ++at)
      fmu_store_integer(s, (unsigned long)elgen_fmu3_element[elgen_fmu3_first[vr[k]] + e], values[at]);
  return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Boolean values[], size_t nValues) {
  fmu_t* s = (fmu_t*)instance;
  if (!allowed3(s, "fmi3SetBoolean", M3_SET) || !check_refs(s, "fmi3SetBoolean", vr, nvr, values, nValues,
                                                             T3_BOOLEAN))
    return fmi3Error;
  if (nvr == 0) return fmi3OK;
  fmu_check_boolean(s, (unsigned long)elgen_fmu3_element[elgen_fmu3_first[vr[0]]]);
  return fmi3Error;
}

/* the types this FMU has no variables of */
static fmi3Status no_such_type(fmi3Instance instance, const char* fn, size_t nvr) {
  fmu_t* s = (fmu_t*)instance;
  if (!allowed3(s, fn, MODES_GET)) return fmi3Error;
  if (nvr == 0) return fmi3OK;
  fmu_error(s, "%s: this FMU has no variables of this type", fn);
  return fmi3Error;
}

#define NO_SUCH_TYPE(fn, T, CONST)                                                                             \
  fmi3Status fn(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, CONST T values[],          \
                size_t nValues) {                                                                              \
    (void)vr; (void)values; (void)nValues;                                                                     \
    return no_such_type(instance, #fn, nvr);                                                                   \
  }
NO_SUCH_TYPE(fmi3GetFloat32, fmi3Float32, )
NO_SUCH_TYPE(fmi3GetInt8, fmi3Int8, )
NO_SUCH_TYPE(fmi3GetUInt8, fmi3UInt8, )
NO_SUCH_TYPE(fmi3GetInt16, fmi3Int16, )
NO_SUCH_TYPE(fmi3GetUInt16, fmi3UInt16, )
NO_SUCH_TYPE(fmi3GetUInt32, fmi3UInt32, )
NO_SUCH_TYPE(fmi3GetInt64, fmi3Int64, )
NO_SUCH_TYPE(fmi3GetUInt64, fmi3UInt64, )
NO_SUCH_TYPE(fmi3GetString, fmi3String, )
NO_SUCH_TYPE(fmi3SetFloat32, fmi3Float32, const)
NO_SUCH_TYPE(fmi3SetInt8, fmi3Int8, const)
NO_SUCH_TYPE(fmi3SetUInt8, fmi3UInt8, const)
NO_SUCH_TYPE(fmi3SetInt16, fmi3Int16, const)
NO_SUCH_TYPE(fmi3SetUInt16, fmi3UInt16, const)
NO_SUCH_TYPE(fmi3SetUInt32, fmi3UInt32, const)
NO_SUCH_TYPE(fmi3SetInt64, fmi3Int64, const)
NO_SUCH_TYPE(fmi3SetUInt64, fmi3UInt64, const)
NO_SUCH_TYPE(fmi3SetString, fmi3String, const)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                         fmi3Binary values[], size_t nValues) {
  (void)vr; (void)valueSizes; (void)values; (void)nValues;
  return no_such_type(instance, "fmi3GetBinary", nvr);
}
fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues) {
  (void)vr; (void)valueSizes; (void)values; (void)nValues;
  return no_such_type(instance, "fmi3SetBinary", nvr);
}
fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[]) {
  (void)vr; (void)values;
  return no_such_type(instance, "fmi3GetClock", nvr);
}
fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[]) {
  (void)vr; (void)values;
  return no_such_type(instance, "fmi3SetClock", nvr);
}

/* ---- what this FMU does not provide ------------------------------------------------------------------ */
static fmi3Status unsupported3(fmi3Instance instance, const char* what) {
  fmu_t* s = (fmu_t*)instance;
  if (s) fmu_error(s, "%s is not supported by this FMU", what);
  return fmi3Error;
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t* nDependencies) {
  (void)valueReference; (void)nDependencies;
  return unsupported3(instance, "fmi3GetNumberOfVariableDependencies (see ModelStructure)");
}
fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
  (void)dependent; (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents;
  (void)dependencyKinds; (void)nDependencies;
  return unsupported3(instance, "fmi3GetVariableDependencies (see ModelStructure)");
}
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
  (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
  (void)nSensitivity;
  return unsupported3(instance, "fmi3GetDirectionalDerivative (providesDirectionalDerivatives = false)");
}
fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
  (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed; (void)sensitivity;
  (void)nSensitivity;
  return unsupported3(instance, "fmi3GetAdjointDerivative (providesAdjointDerivatives = false)");
}
fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
  return unsupported3(instance, "fmi3EnterConfigurationMode (no structural parameters)");
}
fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
  return unsupported3(instance, "fmi3ExitConfigurationMode (no structural parameters)");
}
fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                  fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) {
  (void)vr; (void)nvr; (void)intervals; (void)qualifiers;
  return unsupported3(instance, "fmi3GetIntervalDecimal (no clocks)");
}
fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                   fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]) {
  (void)vr; (void)nvr; (void)counters; (void)resolutions; (void)qualifiers;
  return unsupported3(instance, "fmi3GetIntervalFraction (no clocks)");
}
fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 shifts[]) {
  (void)vr; (void)nvr; (void)shifts;
  return unsupported3(instance, "fmi3GetShiftDecimal (no clocks)");
}
fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
  (void)vr; (void)nvr; (void)counters; (void)resolutions;
  return unsupported3(instance, "fmi3GetShiftFraction (no clocks)");
}
fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                  const fmi3Float64 intervals[]) {
  (void)vr; (void)nvr; (void)intervals;
  return unsupported3(instance, "fmi3SetIntervalDecimal (no clocks)");
}
fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                   const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
  (void)vr; (void)nvr; (void)counters; (void)resolutions;
  return unsupported3(instance, "fmi3SetIntervalFraction (no clocks)");
}
fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                               const fmi3Float64 shifts[]) {
  (void)vr; (void)nvr; (void)shifts;
  return unsupported3(instance, "fmi3SetShiftDecimal (no clocks)");
}
fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
  (void)vr; (void)nvr; (void)counters; (void)resolutions;
  return unsupported3(instance, "fmi3SetShiftFraction (no clocks)");
}
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
  return unsupported3(instance, "fmi3EvaluateDiscreteStates (no event mode)");
}
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean* discreteStatesNeedUpdate,
                                    fmi3Boolean* terminateSimulation, fmi3Boolean* nominalsOfContinuousStatesChanged,
                                    fmi3Boolean* valuesOfContinuousStatesChanged, fmi3Boolean* nextEventTimeDefined,
                                    fmi3Float64* nextEventTime) {
  (void)discreteStatesNeedUpdate; (void)terminateSimulation; (void)nominalsOfContinuousStatesChanged;
  (void)valuesOfContinuousStatesChanged; (void)nextEventTimeDefined; (void)nextEventTime;
  return unsupported3(instance, "fmi3UpdateDiscreteStates (no event mode)");
}
fmi3Status fmi3EnterEventMode(fmi3Instance instance) { return unsupported3(instance, "fmi3EnterEventMode (no event mode)"); }
fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
  return unsupported3(instance, "fmi3EnterStepMode (no event mode: step mode follows initialization)");
}
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
  return unsupported3(instance, "fmi3EnterContinuousTimeMode (a Co-Simulation FMU)");
}
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean* enterEventMode, fmi3Boolean* terminateSimulation) {
  (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
  return unsupported3(instance, "fmi3CompletedIntegratorStep (a Co-Simulation FMU)");
}
fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
  (void)time;
  return unsupported3(instance, "fmi3SetTime (a Co-Simulation FMU)");
}
fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[], size_t n) {
  (void)continuousStates; (void)n;
  return unsupported3(instance, "fmi3SetContinuousStates (a Co-Simulation FMU)");
}
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[], size_t n) {
  (void)derivatives; (void)n;
  return unsupported3(instance, "fmi3GetContinuousStateDerivatives (a Co-Simulation FMU)");
}
fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t n) {
  (void)eventIndicators; (void)n;
  return unsupported3(instance, "fmi3GetEventIndicators (a Co-Simulation FMU)");
}
fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t n) {
  (void)continuousStates; (void)n;
  return unsupported3(instance, "fmi3GetContinuousStates (a Co-Simulation FMU)");
}
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t n) {
  (void)nominals; (void)n;
  return unsupported3(instance, "fmi3GetNominalsOfContinuousStates (a Co-Simulation FMU)");
}
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t* nEventIndicators) {
  fmu_t* s = (fmu_t*)instance;
  if (!s || !not_null3(s, "fmi3GetNumberOfEventIndicators", "nEventIndicators", nEventIndicators)) return fmi3Error;
  *nEventIndicators = 0;
  return fmi3OK;
}
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t* nContinuousStates) {
  fmu_t* s = (fmu_t*)instance;
  if (!s || !not_null3(s, "fmi3GetNumberOfContinuousStates", "nContinuousStates", nContinuousStates)) return fmi3Error;
  *nContinuousStates = 0;
  return fmi3OK;
}
fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                    const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues) {
  (void)vr; (void)nvr; (void)orders; (void)values; (void)nValues;
  return unsupported3(instance, "fmi3GetOutputDerivatives (maxOutputDerivativeOrder = 0)");
}
fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
  (void)clockReference; (void)activationTime;
  return unsupported3(instance, "fmi3ActivateModelPartition (not Scheduled Execution)");
}

/* ---- FMU state --------------------------------------------------------------------------------------- */
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState* st) {
  fmu_t* s = (fmu_t*)instance;
  if (!allowed3(s, "fmi3GetFMUState", M3_ALIVE) || !not_null3(s, "fmi3GetFMUState", "FMUState", st)) return fmi3Error;
  return fmu_snapshot_take(s, st) == 0 ? fmi3OK : fmi3Error;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState st) {
  fmu_t* s = (fmu_t*)instance;
  if (!allowed3(s, "fmi3SetFMUState", M3_ALIVE | MODE_BIT(MODE_ERROR))) return fmi3Error;
  fmu_snapshot* z = fmu_snapshot_of(s, st);
  if (!z) return fmi3Error;
  return fmu_state_read(s, z->bytes, z->size) == 0 ? fmi3OK : fmi3Error;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState* st) {
  fmu_t* s = (fmu_t*)instance;
  if (!s || !not_null3(s, "fmi3FreeFMUState", "FMUState", st)) return fmi3Error;
  if (*st && !fmu_snapshot_of(s, *st)) return fmi3Error;
  fmu_snapshot_free(s, st);
  return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState st, size_t* size) {
  fmu_t* s = (fmu_t*)instance;
  if (!s || !not_null3(s, "fmi3SerializedFMUStateSize", "size", size)) return fmi3Error;
  fmu_snapshot* z = fmu_snapshot_of(s, st);
  if (!z) return fmi3Error;
  *size = z->size;
  return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState st, fmi3Byte b[], size_t size) {
  fmu_t* s = (fmu_t*)instance;
  if (!s || !not_null3(s, "fmi3SerializeFMUState", "serializedState", b)) return fmi3Error;
  fmu_snapshot* z = fmu_snapshot_of(s, st);
  if (!z) return fmi3Error;
  if (size < z->size) {
    fmu_error(s, "fmi3SerializeFMUState: %zu bytes given, the state has %zu", size, z->size);
    return fmi3Error;
  }
  memcpy(b, z->bytes, z->size);
  return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte b[], size_t size, fmi3FMUState* st) {
  fmu_t* s = (fmu_t*)instance;
  if (!s || !not_null3(s, "fmi3DeserializeFMUState", "FMUState", st) ||
      !not_null3(s, "fmi3DeserializeFMUState", "serializedState", b))
    return fmi3Error;
  if (fmu_state_check(s, (const unsigned char*)b, size) != 0) return fmi3Error;
  fmu_snapshot* z = *st ? fmu_snapshot_of(s, *st) : NULL;
  if (*st && !z) return fmi3Error;
  unsigned char* bytes = (unsigned char*)s->alloc(1, size);
  if (!bytes) { fmu_error(s, "out of memory for an FMU state of %zu bytes", size); return fmi3Error; }
  if (!z) {
    z = (fmu_snapshot*)s->alloc(1, sizeof *z);
    if (!z) { s->dealloc(bytes); fmu_error(s, "out of memory for an FMU state"); return fmi3Error; }
    memcpy(z->magic, fmu_snapshot_magic, sizeof z->magic);
  }
  if (z->bytes) s->dealloc(z->bytes);
  memcpy(bytes, b, size);
  z->bytes = bytes;
  z->size = size;
  *st = z;
  return fmi3OK;
}

/* ---- stepping ---------------------------------------------------------------------------------------- */
fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean* eventHandlingNeeded, fmi3Boolean* terminateSimulation, fmi3Boolean* earlyReturn,
                      fmi3Float64* lastSuccessfulTime) {
  fmu_t* s = (fmu_t*)instance;
  (void)noSetFMUStatePriorToCurrentPoint;
  if (!allowed3(s, "fmi3DoStep", MODE_BIT(MODE_STEP)) ||
      !not_null3(s, "fmi3DoStep", "eventHandlingNeeded", eventHandlingNeeded) ||
      !not_null3(s, "fmi3DoStep", "terminateSimulation", terminateSimulation) ||
      !not_null3(s, "fmi3DoStep", "earlyReturn", earlyReturn) ||
      !not_null3(s, "fmi3DoStep", "lastSuccessfulTime", lastSuccessfulTime))
    return fmi3Error;
  *eventHandlingNeeded = fmi3False;
  *terminateSimulation = fmi3False;
  *earlyReturn = fmi3False;
  *lastSuccessfulTime = s->time;
  if (!(h > 0.0) || !isfinite(h) || !isfinite(t) || fabs(t - s->time) > 1e-9 * (1.0 + fabs(t))) {
    fmu_error(s, "fmi3DoStep(%.17g, %.17g): the communication point must be the current time %.17g and the step "
              "positive and finite", t, h, s->time);
    return fmi3Error;
  }
  const int rc = model_do_step(s, t, h);
  *lastSuccessfulTime = s->time;
  return rc == 0 ? fmi3OK : rc == 1 ? fmi3Error : failed3(s);
}
