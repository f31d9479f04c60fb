/*
 * Test program: a call-sequence fuzz of an elgen FMI 2.0 FMU (Co-Simulation or Model Exchange). Random
 * sequences of FMI calls, legal and illegal, with random values (NaN, infinities, out-of-range parameters,
 * unknown value references, NULL pointers, wrong sizes, corrupted FMU states). The program keeps its own model
 * of the FMI 2.0 state machine and of the variables (from a metadata file written by the test) and classifies
 * every call before it makes it:
 *   illegal  (not allowed in the current mode, a bad argument, a value outside its valid set): the FMU must
 *            return fmi2Error (or worse) -- counted, and any illegal call it accepts is a failure;
 *   legal    the FMU may succeed or fail where a computation can go wrong (building the model from the
 *            parameters, a step, an evaluation: a guard, a trigger that is not finite at extreme values); after
 *            a failure the program probes the mode (fmi2GetFMUstate is allowed in every mode but the error
 *            state) and follows the FMU. The calls that compute nothing (mode changes, setting values, the
 *            FMU-state functions, ...) must succeed when legal -- any that fails is a failure.
 * Run under AddressSanitizer and LeakSanitizer by tests/test_sanitize.py (no crash, no leak) and without them
 * by tests/test_fmu_fuzz.py.
 *
 *   fmu_fuzz BINARY.so GUID META SEQUENCES SEED
 *
 * Prints "sequences S calls C errors E illegal I accepted_illegal A failed_sure F probes P restores R ...";
 * exit 0 when A = F = 0.
 */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"   /* the types only: the functions are pointers from dlsym */

/* ---- the FMU's functions --------------------------------------------------------------------------- */
#define FNS(X)                                                                                              \
  X(fmi2Instantiate) X(fmi2FreeInstance) X(fmi2SetupExperiment) X(fmi2EnterInitializationMode)             \
  X(fmi2ExitInitializationMode) X(fmi2Terminate) X(fmi2Reset) X(fmi2GetReal) X(fmi2GetInteger)             \
  X(fmi2GetBoolean) X(fmi2SetReal) X(fmi2SetInteger) X(fmi2SetBoolean) X(fmi2GetFMUstate)                  \
  X(fmi2SetFMUstate) X(fmi2FreeFMUstate) X(fmi2SerializedFMUstateSize) X(fmi2SerializeFMUstate)            \
  X(fmi2DeSerializeFMUstate) X(fmi2SetDebugLogging) X(fmi2GetDirectionalDerivative) X(fmi2DoStep)          \
  X(fmi2CancelStep) X(fmi2GetRealStatus) X(fmi2EnterEventMode) X(fmi2NewDiscreteStates)                    \
  X(fmi2EnterContinuousTimeMode) X(fmi2CompletedIntegratorStep) X(fmi2SetTime) X(fmi2SetContinuousStates)  \
  X(fmi2GetDerivatives) X(fmi2GetEventIndicators) X(fmi2GetContinuousStates) X(fmi2GetNominalsOfContinuousStates)
#define DECL(f) static f##TYPE* f;
FNS(DECL)

/* ---- metadata (written by the test from the FMU's layout) -------------------------------------------- */
enum { C_PARAMETER, C_INPUT, C_OUTPUT, C_LOCAL };
static int me, network, nr, ni, nb, nx, nz;
static int verbose;
static double H;
static int *rcaus, *rvalid, *icaus, *ivalid;
static long long istart_mis = -1;      /* the start value of max_internal_steps (network CS), else -1 */
static int vr_mis = -1;

/* ---- random ------------------------------------------------------------------------------------------ */
static unsigned long long rng;
static unsigned long long next64(void) {
  unsigned long long z = (rng += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}
static int rnd(int n) { return (int)(next64() % (unsigned long long)n); }
static double unif(void) { return (double)(next64() >> 11) * (1.0 / 9007199254740992.0); }
static double wild(void) {
  static const double special[] = {0.0, -0.0, 1.0, -1.0, 0.5, 2.0, 1e-300, 1e308, -1e308, 5e-5, 0.6, 4.0};
  switch (rnd(6)) {
    case 0: return NAN;
    case 1: return rnd(2) ? INFINITY : -INFINITY;
    case 2: return special[rnd((int)(sizeof special / sizeof special[0]))];
    default: return (unif() - 0.3) * 10.0;
  }
}

/* ---- the program's model of the FMU ------------------------------------------------------------------ */
enum { M_NONE, M_INST, M_INIT, M_STEP, M_EVENT, M_CONT, M_TERM, M_ERROR };
typedef struct {
  int mode, has_model;
  double start, time;          /* CS: time = start + k H */
  long long k, mis;            /* CS steps of H so far; max_internal_steps */
} model_t;

static int valid_value(int rule, double v) {
  if (!isfinite(v)) return 0;
  switch (rule) {
    case 1: return v > 0.0;
    case 2: return v >= 0.0;
    case 3: return v > 0.0 && v < 1.0;
    case 4: return v >= 1.0;
    default: return 1;
  }
}

static long long calls, errors, illegal, accepted_illegal, probes, restores, failed_sure;

/* a legal call that cannot fail (no computation can go wrong in it): its failure is a failure of the FMU */
static void sure(int is_illegal, fmi2Status st, const char* what) {
  if (!is_illegal && st >= fmi2Error) {
    failed_sure++;
    fprintf(stderr, "LEGAL CALL FAILED: %s (status %d)\n", what, (int)st);
  }
}

static void check(int is_illegal, fmi2Status st, const char* what) {
  calls++;
  if (st >= fmi2Error) errors++;
  if (is_illegal) {
    illegal++;
    if (st < fmi2Error) {
      accepted_illegal++;
      fprintf(stderr, "ILLEGAL CALL ACCEPTED: %s (status %d)\n", what, (int)st);
    }
  }
  if (verbose) fprintf(stderr, "%s %s -> %d\n", is_illegal ? "illegal" : "legal", what, (int)st);
}

static int messages;
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
  (void)env; (void)name; (void)status; (void)category;
  messages++;
  if (verbose) {                      /* elgen's FMUs log with the format "%s" and the text */
    va_list ap;
    va_start(ap, message);
    fprintf(stderr, "  message: %s\n", strcmp(message, "%s") == 0 ? va_arg(ap, const char*) : message);
    va_end(ap);
  }
}
static const fmi2CallbackFunctions cbs = {logger, calloc, free, NULL, NULL};

/* after a legal call failed: is the FMU in the error state? (fmi2GetFMUstate is allowed in every other mode) */
static void probe(fmi2Component c, model_t* m) {
  fmi2FMUstate st = NULL;
  probes++;
  fmi2Status r = fmi2GetFMUstate(c, &st);
  calls++;
  if (r >= fmi2Error) { errors++; m->mode = M_ERROR; }
  if (st) { fmi2FreeFMUstate(c, &st); calls++; }
}

static void after_legal(fmi2Component c, model_t* m, fmi2Status st) {
  if (st >= fmi2Error) probe(c, m);
}

#define ALIVE(m) ((m)->mode >= M_INST && (m)->mode <= M_TERM)
#define RUNNING(m) ((m)->mode == M_STEP || (m)->mode == M_EVENT || (m)->mode == M_CONT)
#define SETTABLE_MODE(m) ((m)->mode == M_INST || (m)->mode == M_INIT || RUNNING(m))

/* ---- snapshots the program keeps --------------------------------------------------------------------- */
#define NSNAP 3
typedef struct { fmi2FMUstate st; model_t m; } snap_t;
static snap_t snaps[NSNAP];

/* ---- one random call ----------------------------------------------------------------------------------- */
static void call_set_real(fmi2Component c, model_t* m) {
  fmi2ValueReference vr[3];
  fmi2Real v[3];
  int n = rnd(4), bad = !SETTABLE_MODE(m);
  int null_vr = n > 0 && rnd(20) == 0;
  for (int k = 0; k < n; ++k) {
    vr[k] = rnd(10) == 0 ? (fmi2ValueReference)(nr + rnd(5)) : (fmi2ValueReference)rnd(nr > 0 ? nr : 1);
    v[k] = wild();
    if ((int)vr[k] >= nr) { bad = 1; continue; }
    int cau = rcaus[vr[k]];
    if (cau == C_OUTPUT || cau == C_LOCAL) bad = 1;
    else if (cau == C_PARAMETER && !(m->mode == M_INST || m->mode == M_INIT)) bad = 1;
    else if (cau == C_PARAMETER && !valid_value(rvalid[vr[k]], v[k])) bad = 1;
    else if (cau == C_INPUT && !isfinite(v[k])) bad = 1;
  }
  if (null_vr) bad = 1;
  fmi2Status st = fmi2SetReal(c, null_vr ? NULL : vr, (size_t)n, v);
  check(bad, st, "fmi2SetReal");
  sure(bad, st, "fmi2SetReal");
  if (!bad) after_legal(c, m, st);
}

static void call_set_integer(fmi2Component c, model_t* m) {
  fmi2ValueReference vr[2];
  fmi2Integer v[2];
  int n = rnd(3), bad = !SETTABLE_MODE(m);
  for (int k = 0; k < n; ++k) {
    vr[k] = (fmi2ValueReference)rnd(ni + 2);
    v[k] = rnd(3) == 0 ? -rnd(5) : (rnd(2) ? 1 + rnd(60) : 10000000);
    if ((int)vr[k] >= ni) { bad = 1; continue; }
    if (icaus[vr[k]] != C_PARAMETER || !(m->mode == M_INST || m->mode == M_INIT)) bad = 1;
    else if (!valid_value(ivalid[vr[k]], (double)v[k])) bad = 1;
  }
  fmi2Status st = fmi2SetInteger(c, vr, (size_t)n, v);
  check(bad, st, "fmi2SetInteger");
  sure(bad, st, "fmi2SetInteger");
  if (!bad) {
    after_legal(c, m, st);
    if (st < fmi2Error)
      for (int k = 0; k < n; ++k)
        if ((int)vr[k] == vr_mis) m->mis = v[k];
  }
}

static void call_get(fmi2Component c, model_t* m) {
  fmi2ValueReference vr[4];
  fmi2Real rv[4];
  fmi2Integer iv[4];
  fmi2Boolean bv[4];
  int type = rnd(3), n = rnd(5), count = type == 0 ? nr : type == 1 ? ni : nb;
  int bad = !(ALIVE(m) || m->mode == M_ERROR);
  for (int k = 0; k < n; ++k) {
    vr[k] = rnd(12) == 0 ? (fmi2ValueReference)(count + rnd(3)) : (fmi2ValueReference)rnd(count > 0 ? count : 1);
    if ((int)vr[k] >= count) bad = 1;
  }
  int null_out = n > 0 && rnd(25) == 0;
  if (null_out) bad = 1;
  fmi2Status st = type == 0 ? fmi2GetReal(c, vr, (size_t)n, null_out ? NULL : rv)
                 : type == 1 ? fmi2GetInteger(c, vr, (size_t)n, null_out ? NULL : iv)
                             : fmi2GetBoolean(c, vr, (size_t)n, null_out ? NULL : bv);
  check(bad, st, "fmi2Get*");
  if (!bad) after_legal(c, m, st);
}

static void call_do_step(fmi2Component c, model_t* m) {
  int bad = me || m->mode != M_STEP, kind = rnd(8);
  long long steps = 1 + rnd(40);
  double t = m->time, h = (double)steps * H;
  if (kind == 0) { t += 1.0; bad = 1; }
  else if (kind == 1) { h = rnd(2) ? -h : (rnd(2) ? NAN : 0.0); bad = 1; }
  else if (kind == 2 && network) { h = 1.5 * H; bad = 1; }
  else if (kind == 3 && network) { h = 1e9; bad = 1; }
  else if (network && steps > m->mis) bad = 1;
  fmi2Status st = fmi2DoStep(c, t, h, fmi2True);
  check(bad, st, "fmi2DoStep");
  if (!bad) {
    if (st < fmi2Error) {
      m->k += steps;
      m->time = m->start + (double)m->k * H;
    } else {
      probe(c, m);
    }
  }
}

static void call_state(fmi2Component c, model_t* m) {
  int slot = rnd(NSNAP);
  switch (rnd(6)) {
    case 0: case 1: {                                    /* get (into a new or an existing snapshot) */
      fmi2Status st = fmi2GetFMUstate(c, &snaps[slot].st);
      int bad = !ALIVE(m);
      check(bad, st, "fmi2GetFMUstate");
      sure(bad, st, "fmi2GetFMUstate");
      if (st < fmi2Error) snaps[slot].m = *m;
      else if (!bad) probe(c, m);
      break;
    }
    case 2: {                                            /* set */
      if (!snaps[slot].st) {
        char fake[64];
        memset(fake, 0x5a, sizeof fake);
        check(1, fmi2SetFMUstate(c, (fmi2FMUstate)fake), "fmi2SetFMUstate(foreign)");
        break;
      }
      fmi2Status st = fmi2SetFMUstate(c, snaps[slot].st);
      int bad = !(ALIVE(m) || m->mode == M_ERROR);
      check(bad, st, "fmi2SetFMUstate");
      sure(bad, st, "fmi2SetFMUstate");
      if (!bad && st < fmi2Error) { *m = snaps[slot].m; restores++; }
      else if (!bad) probe(c, m);
      break;
    }
    case 3: {                                            /* free */
      fmi2Status st = fmi2FreeFMUstate(c, &snaps[slot].st);
      check(0, st, "fmi2FreeFMUstate");
      sure(0, st, "fmi2FreeFMUstate");
      break;
    }
    default: {                                           /* serialise, deserialise (intact or corrupted) */
      if (!snaps[slot].st) {
        size_t sz = 0;
        check(1, fmi2SerializedFMUstateSize(c, NULL, &sz), "fmi2SerializedFMUstateSize(NULL)");
        break;
      }
      size_t size = 0;
      fmi2Status st = fmi2SerializedFMUstateSize(c, snaps[slot].st, &size);
      check(0, st, "fmi2SerializedFMUstateSize");
      sure(0, st, "fmi2SerializedFMUstateSize");
      if (st >= fmi2Error || size == 0) break;
      fmi2Byte* b = (fmi2Byte*)malloc(size);
      st = fmi2SerializeFMUstate(c, snaps[slot].st, b, size);
      check(0, st, "fmi2SerializeFMUstate");
      sure(0, st, "fmi2SerializeFMUstate");
      if (rnd(3) == 0) check(1, fmi2SerializeFMUstate(c, snaps[slot].st, b, size - 1), "fmi2SerializeFMUstate(short)");
      int corrupt = rnd(2);
      size_t use = size;
      if (corrupt) {
        switch (rnd(3)) {
          case 0: b[rnd((int)size)] ^= (fmi2Byte)(1 + rnd(255)); break;
          case 1: use = (size_t)rnd((int)size); break;
          default: for (size_t k = 0; k < size; ++k) b[k] = (fmi2Byte)next64(); break;
        }
      }
      int to = rnd(NSNAP);
      model_t keep = snaps[slot].m;
      st = fmi2DeSerializeFMUstate(c, b, use, &snaps[to].st);
      check(corrupt, st, corrupt ? "fmi2DeSerializeFMUstate(corrupted)" : "fmi2DeSerializeFMUstate");
      sure(corrupt, st, "fmi2DeSerializeFMUstate");
      if (!corrupt && st < fmi2Error) snaps[to].m = keep;
      free(b);
      break;
    }
  }
}

static void call_me(fmi2Component c, model_t* m) {
  static double x[4096], dx[4096], z[4096];
  int evalable = (m->mode == M_EVENT || m->mode == M_CONT || m->mode == M_TERM) && m->has_model;
  switch (rnd(10)) {
    case 0: {
      fmi2Status st = fmi2EnterEventMode(c);
      int bad = !me || m->mode != M_CONT;
      check(bad, st, "fmi2EnterEventMode");
      sure(bad, st, "fmi2EnterEventMode");
      if (!bad && st < fmi2Error) m->mode = M_EVENT;
      break;
    }
    case 1: {
      fmi2EventInfo info;
      int null_info = rnd(15) == 0;
      fmi2Status st = fmi2NewDiscreteStates(c, null_info ? NULL : &info);
      int bad = !me || m->mode != M_EVENT || null_info;
      check(bad, st, "fmi2NewDiscreteStates");
      if (!bad) after_legal(c, m, st);
      break;
    }
    case 2: {
      fmi2Status st = fmi2EnterContinuousTimeMode(c);
      int bad = !me || m->mode != M_EVENT;
      check(bad, st, "fmi2EnterContinuousTimeMode");
      sure(bad, st, "fmi2EnterContinuousTimeMode");
      if (!bad && st < fmi2Error) m->mode = M_CONT;
      break;
    }
    case 3: {
      double t = rnd(5) == 0 ? (rnd(2) ? NAN : m->start - 1.0) : m->start + unif() * 2.0;
      fmi2Status st = fmi2SetTime(c, t);
      int bad = !me || !(m->mode == M_EVENT || m->mode == M_CONT) || !(t >= m->start);
      check(bad, st, "fmi2SetTime");
      sure(bad, st, "fmi2SetTime");
      if (!bad) after_legal(c, m, st);
      break;
    }
    case 4: {                                            /* states: the FMU's own, perturbed, or wild */
      int n = rnd(8) == 0 ? nx + 1 - 2 * rnd(2) : nx, wildx = rnd(4) == 0;
      if (me && evalable) { fmi2GetContinuousStates(c, x, (size_t)nx); calls++; }
      int finite = 1;
      for (int j = 0; j < nx; ++j) {
        if (wildx) x[j] = wild();
        else x[j] += 1e-3 * (unif() - 0.5);
        finite &= isfinite(x[j]) != 0;
      }
      fmi2Status st = fmi2SetContinuousStates(c, x, (size_t)n);
      int bad = !me || m->mode != M_CONT || !m->has_model || n != nx || !finite;
      check(bad, st, "fmi2SetContinuousStates");
      if (!bad) after_legal(c, m, st);
      break;
    }
    case 5: case 6: {
      int which = rnd(4), wrong = rnd(10) == 0;
      size_t n = (size_t)((which == 1 ? nz : nx) + (wrong ? 1 : 0));
      fmi2Status st = which == 0 ? fmi2GetDerivatives(c, dx, n) : which == 1 ? fmi2GetEventIndicators(c, z, n)
                    : which == 2 ? fmi2GetContinuousStates(c, x, n) : fmi2GetNominalsOfContinuousStates(c, x, n);
      int ok_mode = which == 3 ? (m->mode >= M_INST && m->mode <= M_TERM && m->mode != M_STEP) : evalable;
      int bad = !me || !ok_mode || wrong;
      check(bad, st, "fmi2Get{Derivatives,EventIndicators,ContinuousStates,Nominals}");
      if (which >= 2) sure(bad, st, "fmi2Get{ContinuousStates,Nominals}");
      if (!bad) after_legal(c, m, st);
      break;
    }
    default: {
      fmi2Boolean enter = 0, term = 0;
      int null_arg = rnd(15) == 0;
      fmi2Status st = fmi2CompletedIntegratorStep(c, fmi2True, null_arg ? NULL : &enter, &term);
      int bad = !me || m->mode != M_CONT || null_arg;
      check(bad, st, "fmi2CompletedIntegratorStep");
      if (!bad) after_legal(c, m, st);
      break;
    }
  }
}

static void one_call(fmi2Component c, model_t* m) {
  int r = rnd(100);
  if (r < 6) {
    double start = rnd(6) == 0 ? NAN : (rnd(3) == 0 ? 0.25 : 0.0);
    fmi2Status st = fmi2SetupExperiment(c, fmi2False, 0.0, start, fmi2False, 0.0);
    int bad = m->mode != M_INST || !isfinite(start);
    check(bad, st, "fmi2SetupExperiment");
    sure(bad, st, "fmi2SetupExperiment");
    if (!bad && st < fmi2Error) { m->start = m->time = start; m->k = 0; }
  } else if (r < 12) {
    fmi2Status st = fmi2EnterInitializationMode(c);
    int bad = m->mode != M_INST;
    check(bad, st, "fmi2EnterInitializationMode");
    sure(bad, st, "fmi2EnterInitializationMode");
    if (!bad && st < fmi2Error) m->mode = M_INIT;
  } else if (r < 20) {
    fmi2Status st = fmi2ExitInitializationMode(c);
    int bad = m->mode != M_INIT;
    check(bad, st, "fmi2ExitInitializationMode");
    if (!bad) {
      if (st < fmi2Error) { m->mode = me ? M_EVENT : M_STEP; m->has_model = 1; m->time = m->start; m->k = 0; }
      else probe(c, m);             /* the model could not be built from these parameters */
    }
  } else if (r < 32) {
    call_set_real(c, m);
  } else if (r < 36) {
    call_set_integer(c, m);
  } else if (r < 44) {
    call_get(c, m);
  } else if (r < 46) {
    fmi2ValueReference vr = 0;
    fmi2Boolean v = fmi2True;
    int n = rnd(2);
    fmi2Status st = fmi2SetBoolean(c, &vr, (size_t)n, &v);
    check(n > 0 || !SETTABLE_MODE(m), st, "fmi2SetBoolean");
    sure(n > 0 || !SETTABLE_MODE(m), st, "fmi2SetBoolean");
  } else if (r < (me ? 48 : 62)) {
    call_do_step(c, m);
  } else if (r < (me ? 50 : 64)) {
    fmi2Status st = fmi2Terminate(c);
    int bad = !(RUNNING(m) || m->mode == M_INIT);
    check(bad, st, "fmi2Terminate");
    sure(bad, st, "fmi2Terminate");
    if (!bad && st < fmi2Error) m->mode = M_TERM;
  } else if (r < (me ? 52 : 66)) {
    fmi2Status st = fmi2Reset(c);
    check(0, st, "fmi2Reset");
    sure(0, st, "fmi2Reset");
    if (st < fmi2Error) { m->mode = M_INST; m->has_model = 0; m->start = m->time = 0.0; m->k = 0; m->mis = istart_mis; }
  } else if (r < (me ? 62 : 78)) {
    call_state(c, m);
  } else if (r < (me ? 64 : 80)) {
    const char* cats[2] = {"logEvents", rnd(2) ? "logAll" : "bogus"};
    int n = rnd(3);
    fmi2Status st = fmi2SetDebugLogging(c, (fmi2Boolean)rnd(2), (size_t)n, cats);
    check(n == 2 && strcmp(cats[1], "bogus") == 0, st, "fmi2SetDebugLogging");
    sure(n == 2 && strcmp(cats[1], "bogus") == 0, st, "fmi2SetDebugLogging");
  } else if (r < (me ? 66 : 82)) {
    fmi2ValueReference u = 0, zz = 0;
    fmi2Real du = 1.0, dz = 0.0;
    check(1, fmi2GetDirectionalDerivative(c, &u, 1, &zz, 1, &du, &dz), "fmi2GetDirectionalDerivative");
    check(1, fmi2CancelStep(c), "fmi2CancelStep");
    fmi2Real t = 0.0;
    fmi2Status st = fmi2GetRealStatus(c, fmi2LastSuccessfulTime, &t);
    check(me != 0, st, "fmi2GetRealStatus");
  } else {
    call_me(c, m);
  }
}

/* ---- metadata file ------------------------------------------------------------------------------------ */
static int read_meta(const char* path) {
  FILE* f = fopen(path, "r");
  char word[32];
  if (!f) return 0;
  int ok = fscanf(f, "%31s", word) == 1;
  me = strcmp(word, "me") == 0;
  ok = ok && fscanf(f, "%31s", word) == 1;
  network = strcmp(word, "network") == 0;
  ok = ok && fscanf(f, " h %lf nx %d nz %d real %d", &H, &nx, &nz, &nr) == 4;
  rcaus = (int*)calloc((size_t)nr + 1, sizeof(int));
  rvalid = (int*)calloc((size_t)nr + 1, sizeof(int));
  for (int k = 0; ok && k < nr; ++k) ok = fscanf(f, "%d %d", &rcaus[k], &rvalid[k]) == 2;
  ok = ok && fscanf(f, " int %d", &ni) == 1;
  icaus = (int*)calloc((size_t)ni + 1, sizeof(int));
  ivalid = (int*)calloc((size_t)ni + 1, sizeof(int));
  for (int k = 0; ok && k < ni; ++k) {
    long long start = 0;
    ok = fscanf(f, "%d %d %lld", &icaus[k], &ivalid[k], &start) == 3;
    if (ok && icaus[k] == C_PARAMETER) { vr_mis = k; istart_mis = start; }
  }
  ok = ok && fscanf(f, " bool %d", &nb) == 1;
  fclose(f);
  return ok && nx < 4096 && nz < 4096;
}

int main(int argc, char** argv) {
  if (argc < 6) { fprintf(stderr, "usage: fmu_fuzz BINARY.so GUID META SEQUENCES SEED\n"); return 2; }
  void* lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
  if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 2; }
#define LOAD(f) f = (f##TYPE*)dlsym(lib, #f); if (!f) { fprintf(stderr, "missing %s\n", #f); return 2; }
  FNS(LOAD)
  if (!read_meta(argv[3])) { fprintf(stderr, "bad metadata %s\n", argv[3]); return 2; }
  const long sequences = atol(argv[4]);
  rng = strtoull(argv[5], NULL, 10);
  verbose = getenv("FMU_FUZZ_VERBOSE") != NULL;
  const fmi2Type type = me ? fmi2ModelExchange : fmi2CoSimulation;
  /* refusals at instantiation: the other interface, a wrong GUID, no memory functions */
  if (fmi2Instantiate("x", me ? fmi2CoSimulation : fmi2ModelExchange, argv[2], "", &cbs, 0, 0) != NULL) accepted_illegal++;
  if (fmi2Instantiate("x", type, "{bad}", "", &cbs, 0, 0) != NULL) accepted_illegal++;
  if (fmi2Instantiate("x", type, argv[2], "", NULL, 0, 0) != NULL) accepted_illegal++;
  illegal += 3; calls += 3; errors += 3;
  for (long q = 0; q < sequences; ++q) {
    fmi2Component c = fmi2Instantiate("fuzz", type, argv[2], "", &cbs, fmi2False, (fmi2Boolean)rnd(2));
    if (!c) { fprintf(stderr, "instantiate failed\n"); return 3; }
    model_t m = {M_INST, 0, 0.0, 0.0, 0, istart_mis};
    const int length = 20 + rnd(120);
    for (int k = 0; k < length; ++k) one_call(c, &m);
    for (int s = 0; s < NSNAP; ++s) {
      if (snaps[s].st) { fmi2FreeFMUstate(c, &snaps[s].st); calls++; }
    }
    fmi2FreeInstance(c);
  }
  /* calls on no instance at all */
  check(1, fmi2Reset(NULL), "fmi2Reset(NULL)");
  check(1, fmi2DoStep(NULL, 0.0, 1.0, fmi2True), "fmi2DoStep(NULL)");
  check(1, fmi2SetReal(NULL, NULL, 0, NULL), "fmi2SetReal(NULL)");
  fmi2FreeInstance(NULL);
  printf("sequences %ld calls %lld errors %lld illegal %lld accepted_illegal %lld failed_sure %lld probes %lld "
         "restores %lld messages %d\n", sequences, calls, errors, illegal, accepted_illegal, failed_sure, probes,
         restores, messages);
  free(rcaus); free(rvalid); free(icaus); free(ivalid);
  dlclose(lib);
  return accepted_illegal == 0 && failed_sure == 0 ? 0 : 1;
}
