/*
 * Test program: the call-sequence fuzz of an elgen FMI 3.0 Co-Simulation FMU (the FMI 2.0 one is
 * tests/csrc/fmu_fuzz.c, whose rules this follows). Random sequences of FMI 3.0 calls with random values,
 * value references, array sizes (nValues), NULL pointers and corrupted FMU states; the program keeps its own
 * model of the state machine and of the variables (a metadata file written by the test: per FMI 3.0 value
 * reference its type, causality, element count and the valid set of each element) and requires an error for
 * every illegal call and success for every legal call that computes nothing.
 *
 *   fmu_fuzz3 BINARY.so TOKEN META SEQUENCES SEED
 *
 * Prints "sequences S calls C errors E illegal I accepted_illegal A failed_sure F probes P restores R".
 */
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3FunctionTypes.h"   /* the types only: the functions are pointers from dlsym */

#define FNS(X)                                                                                              \
  X(fmi3InstantiateCoSimulation) X(fmi3InstantiateModelExchange) X(fmi3FreeInstance)                      \
  X(fmi3EnterInitializationMode) X(fmi3ExitInitializationMode) X(fmi3Terminate) X(fmi3Reset)              \
  X(fmi3GetFloat64) X(fmi3SetFloat64) X(fmi3GetInt32) X(fmi3SetInt32) X(fmi3GetBoolean) X(fmi3SetBoolean)  \
  X(fmi3GetFloat32) X(fmi3SetInt64) X(fmi3GetString) X(fmi3GetFMUState) X(fmi3SetFMUState)                 \
  X(fmi3FreeFMUState) X(fmi3SerializedFMUStateSize) X(fmi3SerializeFMUState) X(fmi3DeserializeFMUState)    \
  X(fmi3SetDebugLogging) X(fmi3DoStep) X(fmi3EnterEventMode) X(fmi3EnterStepMode)                          \
  X(fmi3UpdateDiscreteStates) X(fmi3GetDirectionalDerivative) X(fmi3SetTime) X(fmi3GetNumberOfContinuousStates)
#define DECL(f) static f##TYPE* f;
FNS(DECL)

enum { C_PARAMETER, C_INPUT, C_OUTPUT, C_LOCAL, C_INDEPENDENT };
enum { T_TIME, T_FLOAT64, T_INT32, T_BOOLEAN };
static int nv, network, total_elements;
static double H;
static int *vtype, *vcaus, *vcount, *vfirst, *evalid;
static long long mis_start = -1;
static int vr_mis = -1;
static int verbose;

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
  static const double special[] = {0.0, -0.0, 1.0, -1.0, 0.5, 2.0, 1e308, -1e308, 0.6, 4.0};
  switch (rnd(6)) {
    case 0: return NAN;
    case 1: return rnd(2) ? INFINITY : -INFINITY;
    case 2: return special[rnd((int)(sizeof special / sizeof special[0]))];
    default: return rnd(3) ? 0.6 + 0.1 * unif() : (unif() - 0.3) * 10.0;    /* mostly valid values */
  }
}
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

enum { M_INST = 1, M_INIT, M_STEP, M_TERM, M_ERROR };
typedef struct { int mode; double start, time; long long k, mis; } model_t;

static long long calls, errors, illegal, accepted_illegal, failed_sure, probes, restores;
static void check(int bad, fmi3Status st, const char* what) {
  calls++;
  if (st >= fmi3Error) errors++;
  if (bad) {
    illegal++;
    if (st < fmi3Error) { accepted_illegal++; fprintf(stderr, "ILLEGAL CALL ACCEPTED: %s\n", what); }
  }
  if (verbose) fprintf(stderr, "%s %s -> %d\n", bad ? "illegal" : "legal", what, (int)st);
}
static void sure(int bad, fmi3Status st, const char* what) {
  if (!bad && st >= fmi3Error) { failed_sure++; fprintf(stderr, "LEGAL CALL FAILED: %s\n", what); }
}
static void logmsg(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
  (void)env; (void)status; (void)category;
  if (verbose) fprintf(stderr, "  message: %s\n", message);
}
static void probe(fmi3Instance c, model_t* m) {
  fmi3FMUState st = NULL;
  probes++;
  calls++;
  if (fmi3GetFMUState(c, &st) >= fmi3Error) { errors++; m->mode = M_ERROR; }
  if (st) { fmi3FreeFMUState(c, &st); calls++; }
}
#define ALIVE(m) ((m)->mode >= M_INST && (m)->mode <= M_TERM)
#define SETTABLE(m) ((m)->mode == M_INST || (m)->mode == M_INIT || (m)->mode == M_STEP)

#define NSNAP 3
static struct { fmi3FMUState st; model_t m; } snaps[NSNAP];

/* value references of type t (mostly), a few unknown or of another type; their element count */
static int pick_refs(int t, fmi3ValueReference* vr, int n, int* bad) {
  int count = 0;
  for (int k = 0; k < n; ++k) {
    int v = rnd(nv + 2);
    for (int tries = 0; tries < 20 && v < nv && vtype[v] != t && !(t == T_FLOAT64 && vtype[v] == T_TIME); ++tries)
      v = rnd(nv);
    vr[k] = (fmi3ValueReference)v;
    if (v >= nv || (vtype[v] != t && !(t == T_FLOAT64 && vtype[v] == T_TIME))) { *bad = 1; continue; }
    count += vtype[v] == T_TIME ? 1 : vcount[v];
  }
  return count;
}

static void call_values(fmi3Instance c, model_t* m) {
  static double f[8192];
  static fmi3Int32 iv[8192];
  static fmi3Boolean bv[8192];
  fmi3ValueReference vr[3];
  int t = 1 + rnd(3), set = rnd(2), n = rnd(4), bad = 0;
  int count = pick_refs(t, vr, n, &bad);
  int nvals = count;
  if (rnd(10) == 0) { nvals = count + (rnd(2) ? 1 : -1); if (nvals < 0) nvals = 1; bad = 1; }
  if (nvals > 8000) return;
  if (!set) {
    if (!(ALIVE(m) || m->mode == M_ERROR)) bad = 1;
    fmi3Status st = t == T_FLOAT64 ? fmi3GetFloat64(c, vr, (size_t)n, f, (size_t)nvals)
                  : t == T_INT32 ? fmi3GetInt32(c, vr, (size_t)n, iv, (size_t)nvals)
                                 : fmi3GetBoolean(c, vr, (size_t)n, bv, (size_t)nvals);
    check(bad, st, "fmi3Get*");
    if (!bad && st >= fmi3Error) probe(c, m);
    return;
  }
  if (!SETTABLE(m)) bad = 1;
  int at = 0;
  for (int k = 0; k < n; ++k) {
    int v = (int)vr[k];
    if (v >= nv || (vtype[v] != t && !(t == T_FLOAT64 && vtype[v] == T_TIME))) continue;
    if (vtype[v] == T_TIME || vcaus[v] == C_OUTPUT || vcaus[v] == C_LOCAL || t == T_BOOLEAN) bad = 1;
    if (vcaus[v] == C_PARAMETER && !(m->mode == M_INST || m->mode == M_INIT)) bad = 1;
    for (int e = 0; e < (vtype[v] == T_TIME ? 1 : vcount[v]); ++e, ++at) {
      if (at >= 8000) return;
      if (t == T_FLOAT64) {
        f[at] = wild();
        if (vtype[v] == T_FLOAT64 && vcaus[v] == C_PARAMETER && !valid_value(evalid[vfirst[v] + e], f[at])) bad = 1;
        if (vtype[v] == T_FLOAT64 && vcaus[v] == C_INPUT && !isfinite(f[at])) bad = 1;
      } else if (t == T_INT32) {
        iv[at] = rnd(3) == 0 ? -rnd(3) : 1 + rnd(60);
        if (vcaus[v] == C_PARAMETER && !valid_value(evalid[vfirst[v] + e], (double)iv[at])) bad = 1;
      } else {
        bv[at] = fmi3True;
      }
    }
  }
  fmi3Status st = t == T_FLOAT64 ? fmi3SetFloat64(c, vr, (size_t)n, f, (size_t)nvals)
                : t == T_INT32 ? fmi3SetInt32(c, vr, (size_t)n, iv, (size_t)nvals)
                               : fmi3SetBoolean(c, vr, (size_t)n, bv, (size_t)nvals);
  check(bad, st, "fmi3Set*");
  sure(bad, st, "fmi3Set*");
  if (!bad && st < fmi3Error && t == T_INT32)
    for (int k = 0, a = 0; k < n; ++k) {
      if ((int)vr[k] == vr_mis) m->mis = iv[a];
      a += vcount[vr[k]];
    }
}

static void call_state(fmi3Instance c, model_t* m) {
  int slot = rnd(NSNAP);
  switch (rnd(5)) {
    case 0: {
      fmi3Status st = fmi3GetFMUState(c, &snaps[slot].st);
      check(!ALIVE(m), st, "fmi3GetFMUState");
      sure(!ALIVE(m), st, "fmi3GetFMUState");
      if (st < fmi3Error) snaps[slot].m = *m;
      break;
    }
    case 1: {
      if (!snaps[slot].st) break;
      fmi3Status st = fmi3SetFMUState(c, snaps[slot].st);
      int bad = !(ALIVE(m) || m->mode == M_ERROR);
      check(bad, st, "fmi3SetFMUState");
      sure(bad, st, "fmi3SetFMUState");
      if (!bad && st < fmi3Error) { *m = snaps[slot].m; restores++; }
      break;
    }
    case 2: {
      fmi3Status st = fmi3FreeFMUState(c, &snaps[slot].st);
      check(0, st, "fmi3FreeFMUState");
      sure(0, st, "fmi3FreeFMUState");
      break;
    }
    default: {
      if (!snaps[slot].st) break;
      size_t size = 0;
      fmi3Status st = fmi3SerializedFMUStateSize(c, snaps[slot].st, &size);
      check(0, st, "fmi3SerializedFMUStateSize");
      sure(0, st, "fmi3SerializedFMUStateSize");
      if (st >= fmi3Error || size == 0) break;
      fmi3Byte* b = (fmi3Byte*)malloc(size);
      st = fmi3SerializeFMUState(c, snaps[slot].st, b, size);
      check(0, st, "fmi3SerializeFMUState");
      sure(0, st, "fmi3SerializeFMUState");
      int corrupt = rnd(2);
      size_t use = size;
      if (corrupt) {
        if (rnd(2)) b[rnd((int)size)] ^= (fmi3Byte)(1 + rnd(255));
        else use = (size_t)rnd((int)size);
      }
      int to = rnd(NSNAP);
      model_t keep = snaps[slot].m;
      st = fmi3DeserializeFMUState(c, b, use, &snaps[to].st);
      check(corrupt, st, "fmi3DeserializeFMUState");
      sure(corrupt, st, "fmi3DeserializeFMUState");
      if (!corrupt && st < fmi3Error) snaps[to].m = keep;
      free(b);
      break;
    }
  }
}

static void one_call(fmi3Instance c, model_t* m) {
  int r = rnd(100);
  if (r < 8) {
    double start = rnd(6) == 0 ? NAN : (rnd(3) == 0 ? 0.25 : 0.0);
    fmi3Status st = fmi3EnterInitializationMode(c, fmi3False, 0.0, start, fmi3False, 0.0);
    int bad = m->mode != M_INST || !isfinite(start);
    check(bad, st, "fmi3EnterInitializationMode");
    sure(bad, st, "fmi3EnterInitializationMode");
    if (!bad && st < fmi3Error) { m->mode = M_INIT; m->start = m->time = start; m->k = 0; }
  } else if (r < 16) {
    fmi3Status st = fmi3ExitInitializationMode(c);
    int bad = m->mode != M_INIT;
    check(bad, st, "fmi3ExitInitializationMode");
    if (!bad) {
      if (st < fmi3Error) { m->mode = M_STEP; m->k = 0; m->time = m->start; }
      else probe(c, m);
    }
  } else if (r < 44) {
    call_values(c, m);
  } else if (r < 62) {
    int kind = rnd(8), bad = m->mode != M_STEP;
    long long steps = 1 + rnd(40);
    double t = m->time, h = (double)steps * H;
    fmi3Boolean ev = 0, term = 0, early = 0;
    fmi3Float64 last = 0.0;
    int null_arg = rnd(20) == 0;
    if (kind == 0) { t += 1.0; bad = 1; }
    else if (kind == 1) { h = rnd(2) ? -h : NAN; bad = 1; }
    else if (kind == 2 && network) { h = 1.5 * H; bad = 1; }
    else if (kind == 3 && network) { h = 1e9; bad = 1; }
    else if (network && steps > m->mis) bad = 1;
    if (null_arg) bad = 1;
    fmi3Status st = fmi3DoStep(c, t, h, fmi3True, &ev, &term, null_arg ? NULL : &early, &last);
    check(bad, st, "fmi3DoStep");
    if (!bad) {
      if (st < fmi3Error) { m->k += steps; m->time = m->start + (double)m->k * H; }
      else probe(c, m);
    }
  } else if (r < 65) {
    fmi3Status st = fmi3Terminate(c);
    int bad = !(m->mode == M_STEP || m->mode == M_INIT);
    check(bad, st, "fmi3Terminate");
    sure(bad, st, "fmi3Terminate");
    if (!bad && st < fmi3Error) m->mode = M_TERM;
  } else if (r < 68) {
    fmi3Status st = fmi3Reset(c);
    check(0, st, "fmi3Reset");
    sure(0, st, "fmi3Reset");
    m->mode = M_INST; m->start = m->time = 0.0; m->k = 0; m->mis = mis_start;
  } else if (r < 84) {
    call_state(c, m);
  } else if (r < 88) {
    const char* cats[2] = {"logEvents", rnd(2) ? "logAll" : "bogus"};
    int n = rnd(3), bad = n == 2 && strcmp(cats[1], "bogus") == 0;
    fmi3Status st = fmi3SetDebugLogging(c, (fmi3Boolean)rnd(2), (size_t)n, cats);
    check(bad, st, "fmi3SetDebugLogging");
    sure(bad, st, "fmi3SetDebugLogging");
  } else {
    fmi3ValueReference vr = 1;
    float x = 0.0f;
    fmi3Int64 y = 1;
    fmi3String s = NULL;
    fmi3Boolean a = 0, b = 0, d = 0, e = 0, g = 0;
    fmi3Float64 tt = 0.0, seed = 1.0, sens = 0.0;
    size_t n = 0;
    switch (rnd(8)) {
      case 0: check(1, fmi3GetFloat32(c, &vr, 1, &x, 1), "fmi3GetFloat32"); break;
      case 1: check(1, fmi3SetInt64(c, &vr, 1, &y, 1), "fmi3SetInt64"); break;
      case 2: check(1, fmi3GetString(c, &vr, 1, &s, 1), "fmi3GetString"); break;
      case 3: check(1, fmi3EnterEventMode(c), "fmi3EnterEventMode"); break;
      case 4: check(1, fmi3EnterStepMode(c), "fmi3EnterStepMode"); break;
      case 5: check(1, fmi3UpdateDiscreteStates(c, &a, &b, &d, &e, &g, &tt), "fmi3UpdateDiscreteStates"); break;
      case 6: check(1, fmi3GetDirectionalDerivative(c, &vr, 1, &vr, 1, &seed, 1, &sens, 1), "fmi3GetDirectionalDerivative"); break;
      default: {
        check(1, fmi3SetTime(c, 1.0), "fmi3SetTime");
        fmi3Status st = fmi3GetNumberOfContinuousStates(c, &n);
        check(0, st, "fmi3GetNumberOfContinuousStates");
        sure(0, st, "fmi3GetNumberOfContinuousStates");
      }
    }
  }
}

static int read_meta(const char* path) {
  FILE* f = fopen(path, "r");
  char word[32];
  if (!f) return 0;
  int ok = fscanf(f, "%31s h %lf vars %d elements %d", word, &H, &nv, &total_elements) == 4;
  network = strcmp(word, "network") == 0;
  vtype = (int*)calloc((size_t)nv + 1, sizeof(int));
  vcaus = (int*)calloc((size_t)nv + 1, sizeof(int));
  vcount = (int*)calloc((size_t)nv + 1, sizeof(int));
  vfirst = (int*)calloc((size_t)nv + 1, sizeof(int));
  evalid = (int*)calloc((size_t)total_elements + 1, sizeof(int));
  int at = 0;
  for (int v = 0; ok && v < nv; ++v) {
    long long start = 0;
    ok = fscanf(f, "%d %d %d %lld", &vtype[v], &vcaus[v], &vcount[v], &start) == 4;
    vfirst[v] = at;
    for (int e = 0; ok && e < vcount[v]; ++e) ok = at < total_elements && fscanf(f, "%d", &evalid[at++]) == 1;
    if (ok && vtype[v] == T_INT32 && vcaus[v] == C_PARAMETER) { vr_mis = v; mis_start = start; }
  }
  fclose(f);
  return ok;
}

int main(int argc, char** argv) {
  if (argc < 6) { fprintf(stderr, "usage: fmu_fuzz3 BINARY.so TOKEN META SEQUENCES SEED\n"); return 2; }
  void* lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
  if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 2; }
#define LOAD(f) f = (f##TYPE*)dlsym(lib, #f); if (!f) { fprintf(stderr, "missing %s\n", #f); return 2; }
  FNS(LOAD)
  if (!read_meta(argv[3])) { fprintf(stderr, "bad metadata %s\n", argv[3]); return 2; }
  const long sequences = atol(argv[4]);
  rng = strtoull(argv[5], NULL, 10);
  verbose = getenv("FMU_FUZZ_VERBOSE") != NULL;
  /* refusals at instantiation: event mode asked for, intermediate variables, a wrong token, Model Exchange */
  fmi3ValueReference one = 1;
  if (fmi3InstantiateCoSimulation("x", argv[2], "", 0, 0, fmi3True, 0, NULL, 0, NULL, logmsg, NULL)) accepted_illegal++;
  if (fmi3InstantiateCoSimulation("x", argv[2], "", 0, 0, 0, 0, &one, 1, NULL, logmsg, NULL)) accepted_illegal++;
  if (fmi3InstantiateCoSimulation("x", "{bad}", "", 0, 0, 0, 0, NULL, 0, NULL, logmsg, NULL)) accepted_illegal++;
  if (fmi3InstantiateModelExchange("x", argv[2], "", 0, 0, NULL, logmsg)) accepted_illegal++;
  illegal += 4; calls += 4; errors += 4;
  for (long q = 0; q < sequences; ++q) {
    fmi3Instance c = fmi3InstantiateCoSimulation("fuzz", argv[2], "", 0, (fmi3Boolean)rnd(2), 0, 0, NULL, 0, NULL,
                                                 logmsg, NULL);
    if (!c) { fprintf(stderr, "instantiate failed\n"); return 3; }
    model_t m = {M_INST, 0.0, 0.0, 0, mis_start};
    const int length = 20 + rnd(120);
    for (int k = 0; k < length; ++k) one_call(c, &m);
    for (int s = 0; s < NSNAP; ++s)
      if (snaps[s].st) { fmi3FreeFMUState(c, &snaps[s].st); calls++; }
    fmi3FreeInstance(c);
  }
  check(1, fmi3Reset(NULL), "fmi3Reset(NULL)");
  fmi3FreeInstance(NULL);
  printf("sequences %ld calls %lld errors %lld illegal %lld accepted_illegal %lld failed_sure %lld probes %lld "
         "restores %lld\n", sequences, calls, errors, illegal, accepted_illegal, failed_sure, probes, restores);
  free(vtype); free(vcaus); free(vcount); free(vfirst); free(evalid);
  dlclose(lib);
  return accepted_illegal == 0 && failed_sure == 0 ? 0 : 1;
}
