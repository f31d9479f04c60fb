/*
 * elgen FMU: the instance every FMI layer shares and the interface between a layer and a model
 * (hand-written, shipped with elgen, copied into every FMU).
 *
 * Layers (one per FMI version, generic over the model): elgen_fmi2.c (FMI 2.0 Co-Simulation and Model
 * Exchange), elgen_fmi3.c (FMI 3.0 Co-Simulation). Models (what elgen generates code for):
 * elgen_fmu_controller.c (one follower's controller), elgen_fmu_network.c (the closed loop stepped by rk4)
 * and elgen_fmu_network_me.c (the closed loop as a Model Exchange model). The FMU's unity file includes
 * this header, elgen_fmu_values.c, elgen_fmu_state.c, one model and one layer.
 *
 * The variables are three arrays indexed by the FMI 2.0 value reference (Real, Integer, Boolean) with the
 * tables of elgen_fmu_config.h (generated per FMU: sizes, start values, causalities, valid sets, names);
 * FMI 3.0 maps its array variables onto the same arrays.
 *
 * Contract of the model functions: they return 0 on success; on failure they log a message through
 * fmu_log (status FMU_ERROR) and return non-zero, and the layer decides the mode (a failed legal call
 * moves the instance to MODE_ERROR; an illegal call returns an error and changes nothing).
 */
#ifndef ELGEN_FMU_MODEL_H
#define ELGEN_FMU_MODEL_H

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "elgen_fmu_config.h"

/* statuses: the values of fmi2Status and fmi3Status */
#define FMU_OK 0
#define FMU_WARNING 1
#define FMU_DISCARD 2
#define FMU_ERROR 3
#define FMU_FATAL 4

/* modes of the FMI state machines (FMI 2.0 section 4.2.4 / 3.2.3, FMI 3.0 section 4.2) */
#define MODE_INSTANTIATED 1
#define MODE_INIT 2
#define MODE_STEP 3             /* Co-Simulation: step mode (FMI 2.0 stepComplete) */
#define MODE_EVENT 4            /* Model Exchange: event mode */
#define MODE_CONTINUOUS 5       /* Model Exchange: continuous-time mode */
#define MODE_TERMINATED 6
#define MODE_ERROR 7
#define MODE_BIT(m) (1 << (m))
#define MODES_ANY 0xff

/* causality codes of the config tables */
#define C_PARAMETER 0
#define C_INPUT 1
#define C_OUTPUT 2
#define C_LOCAL 3

/* the valid set of a parameter (the spec loader's rule for the key it comes from) */
#define V_FINITE 0
#define V_POSITIVE 1
#define V_NONNEGATIVE 2
#define V_OPEN_UNIT 3           /* 0 < v < 1 */
#define V_AT_LEAST_ONE 4        /* an integer >= 1 */

#define FMU_CS 0
#define FMU_ME 1

typedef struct fmu fmu_t;
/* the layer's logger: calls the master's callback with its FMI version's signature */
typedef void (*fmu_emit_fn)(const fmu_t* s, int status, const char* category, const char* text);
struct fmu_model;

struct fmu {
  /* the layer's: not part of the FMU state */
  fmu_emit_fn emit;
  void (*logger)(void);               /* the master's logger, cast back by emit */
  void* env;                          /* the master's environment pointer */
  void* (*alloc)(size_t, size_t);     /* FMI 2.0 allocateMemory (FMI 3.0: calloc) */
  void (*dealloc)(void*);
  char name[128];
  int logging;                        /* debug logging on (errors are always reported) */
  int interface;                      /* FMU_CS | FMU_ME */
  /* the FMU state (elgen_fmu_state.c saves and restores these and the model's) */
  int mode;
  double time, start, stop;
  int stop_defined;
  double r[ELGEN_DIM(ELGEN_FMU_NR)];
  long long ints[ELGEN_DIM(ELGEN_FMU_NI)];
  int bools[ELGEN_DIM(ELGEN_FMU_NB)];
  struct fmu_model* model;            /* built by model_exit_init from the parameters */
};

static void fmu_log(const fmu_t* s, int status, const char* category, const char* fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
static void fmu_log(const fmu_t* s, int status, const char* category, const char* fmt, ...) {
  char buf[600];
  va_list ap;
  if (!s || !s->emit) return;
  if (status == FMU_OK && !s->logging) return;
  va_start(ap, fmt);
  vsnprintf(buf, sizeof buf, fmt, ap);
  va_end(ap);
  s->emit(s, status, category, buf);
}

#define fmu_error(s, ...) fmu_log((s), FMU_ERROR, "logStatusError", __VA_ARGS__)

/* ---- the model interface (each model defines these; static, one translation unit) ---------------- */
static int model_exit_init(fmu_t* s);               /* build the model from the parameters at s->time */
static void model_free(fmu_t* s);
static void model_input_changed(fmu_t* s);          /* an input was set in step mode */
static int model_evaluate(fmu_t* s);                /* the outputs at the current time */
static size_t model_state_size(const fmu_t* s);     /* the model's part of the FMU state (0: no model) */
static int model_state_save(const fmu_t* s, unsigned char* buf, size_t size);
static int model_state_load(fmu_t* s, const unsigned char* buf, size_t size);   /* s->r etc. already restored */
#if ELGEN_FMU_INTERFACE == FMU_CS
static int model_do_step(fmu_t* s, double t, double h);   /* 0 ok, 1 refused, 2 failed */
#else
static int model_set_time(fmu_t* s, double t);
static int model_get_x(fmu_t* s, double* x);
static int model_set_x(fmu_t* s, const double* x);
static int model_derivatives(fmu_t* s, double* dx);
static int model_indicators(fmu_t* s, double* z);
/* an event instant: *changed when a follower had an event; the next time event (periodic rule) */
static int model_event_update(fmu_t* s, int* changed, int* next_defined, double* next_time);
static int model_completed_step(fmu_t* s);          /* after an accepted integrator step: the guards */
#endif

#endif
