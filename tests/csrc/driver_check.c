/*
 * Test program: elgen_simulate and elgen_stepper exercised from C, for the sanitizer run (make
 * test-sanitize, tests/test_sanitize.py) and the warnings build. Built against a build folder (-I folder;
 * example_data.h holds the spec's numbers) and its library.
 *
 *   driver_check STEPS
 *
 * Prints one line per case: "CASE name status steps events t_final", and for the rk4 case "X i x..." (the
 * final state, %.17g). Cases: rk4 and dopri5 runs; the guards (divergence, Zeno, step limit, event limit,
 * stop); small output buffers; sizes and settings the driver must refuse (status ELGEN_BAD_INPUT with a
 * message); elgen_stepper against elgen_simulate. Exit 0 when every case had its expected status.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "elgen.h"
#include "example_data.h"

typedef struct {
  elgen_result r;
  elgen_int cap_out, max_events;
} buffers;

static int failures = 0;

static void setup(elgen_problem* pb, elgen_int steps) {
  memset(pb, 0, sizeof *pb);
  pb->n = EX_N; pb->p = ELGEN_P; pb->nx = ELGEN_NX; pb->nm = ELGEN_NM; pb->npar = ELGEN_NPAR; pb->nk = ELGEN_NK;
  pb->indptr = ex_indptr; pb->indices = ex_indices; pb->weights = ex_weights;
  pb->q0 = ex_q0; pb->x0 = ex_x0; pb->par = ex_par; pb->gains = ex_gains;
  pb->method = ELGEN_RK4;
  pb->h = EX_H;
  pb->t_end = EX_H * (double)steps;
  pb->out_dt = EX_H * 10;
  pb->cap_out = steps / 10 + 3;
  pb->rtol = 1e-8; pb->atol = 1e-10; pb->event_tol = 1e-12;
  pb->event_samples = 4; pb->event_resolution = 1e-3;
  pb->divergence_bound = 1e6;
  pb->zeno_window = 0.0; pb->zeno_events = 1000000; pb->zeno_min_interval = 0.0;
  pb->max_steps = steps + 10;
  pb->max_events = EX_N * (steps + 2);
}

static void alloc(buffers* b, const elgen_problem* pb) {
  const elgen_int n = pb->n > 0 ? pb->n : 1, cap = pb->cap_out > 0 ? pb->cap_out : 1;
  const elgen_int ev = pb->max_events > 0 ? pb->max_events : 1;
  memset(b, 0, sizeof *b);
  b->r.t = malloc(sizeof(double) * cap);
  b->r.x = malloc(sizeof(double) * cap * n * ELGEN_NX);
  b->r.tau = malloc(sizeof(double) * cap * n * ELGEN_P);
  b->r.mem = malloc(sizeof(double) * (cap * n * ELGEN_NM + 1));
  b->r.ev_agent = malloc(sizeof(elgen_int) * ev);
  b->r.ev_time = malloc(sizeof(double) * ev);
  b->r.ev_step = malloc(sizeof(elgen_int) * ev);
  b->r.x_final = malloc(sizeof(double) * n * ELGEN_NX);
  b->r.tau_final = malloc(sizeof(double) * n * ELGEN_P);
  b->r.mem_final = malloc(sizeof(double) * (n * ELGEN_NM + 1));
  b->r.ev_sample = malloc(sizeof(double) * ev * 2 * ELGEN_P);   /* the sampled q, dq of every event */
}

static void release(buffers* b) {
  free(b->r.t); free(b->r.x); free(b->r.tau); free(b->r.mem); free(b->r.ev_agent); free(b->r.ev_time);
  free(b->r.ev_step); free(b->r.x_final); free(b->r.tau_final); free(b->r.mem_final); free(b->r.ev_sample);
}

/* run pb; expect one of the statuses in want[0..nwant-1]; returns the status */
static int run_case(const char* name, const elgen_problem* pb, const int* want, int nwant, int stop_first,
                    buffers* keep) {
  buffers b;
  alloc(&b, pb);
  b.r.stop = stop_first;
  int status = elgen_simulate(pb, &b.r);
  int ok = 0;
  for (int k = 0; k < nwant; ++k) ok = ok || status == want[k];
  if (status != ELGEN_OK && b.r.message[0] == 0) ok = 0;           /* a non-zero status says why */
  printf("CASE %s %d %lld %lld %.17g %s\n", name, status, (long long)b.r.steps, (long long)b.r.n_events,
         b.r.t_final, ok ? "ok" : "UNEXPECTED");
  if (!ok) {
    fprintf(stderr, "case %s: status %d (%s)\n", name, status, b.r.message);
    failures++;
  }
  if (keep) *keep = b; else release(&b);
  return status;
}

int main(int argc, char** argv) {
  const elgen_int steps = argc > 1 ? atoll(argv[1]) : 2000;
  elgen_problem pb;
  const int OK[] = {ELGEN_OK}, BAD[] = {ELGEN_BAD_INPUT}, DIV[] = {ELGEN_DIVERGED}, ZENO[] = {ELGEN_ZENO, ELGEN_OK};
  const int STEPL[] = {ELGEN_STEP_LIMIT}, EVL[] = {ELGEN_EVENT_LIMIT, ELGEN_OK}, STOP[] = {ELGEN_INTERRUPTED};
  const int ANY[] = {ELGEN_OK, ELGEN_ZENO, ELGEN_EVENT_LIMIT, ELGEN_STEP_LIMIT};
  /* dopri5 locates every crossing: a state-only trigger may fire densely (the event log fills) */
  const int DOPRI[] = {ELGEN_OK, ELGEN_EVENT_LIMIT, ELGEN_ZENO};

  /* rk4, the paper's semantics; its final state is printed for the comparison with elgen.simulate */
  buffers rk4;
  setup(&pb, steps);
  run_case("rk4", &pb, OK, 1, 0, &rk4);
  for (elgen_int i = 0; i < EX_N; ++i) {
    printf("X %lld", (long long)i);
    for (int c = 0; c < ELGEN_NX; ++c) printf(" %.17g", rk4.r.x_final[i * ELGEN_NX + c]);
    printf("\n");
  }

  /* dopri5 over the same horizon, with a first step and a largest step given, and automatic */
  setup(&pb, steps);
  pb.method = ELGEN_DOPRI5; pb.cap_out = steps + 10;
  pb.max_steps = 10000000;
  run_case("dopri5", &pb, DOPRI, 3, 0, NULL);
  pb.h_init = 1e-4; pb.h_max = 1e-3;
  run_case("dopri5_hinit_hmax", &pb, DOPRI, 3, 0, NULL);
  pb.rtol = 1e-3; pb.atol = 1e-3; pb.event_resolution = 0.0; pb.event_samples = 1;
  run_case("dopri5_loose", &pb, ANY, 4, 0, NULL);

  /* guards */
  setup(&pb, steps);
  pb.divergence_bound = 1e-9;
  run_case("rk4_diverged", &pb, DIV, 1, 0, NULL);
  pb.method = ELGEN_DOPRI5; pb.max_steps = 10000000;
  run_case("dopri5_diverged", &pb, DIV, 1, 0, NULL);
  setup(&pb, steps);
  pb.zeno_min_interval = 1e9;
  run_case("rk4_zeno_interval", &pb, ZENO, 2, 0, NULL);
  setup(&pb, steps);
  pb.zeno_window = EX_H * 4; pb.zeno_events = 1;
  run_case("rk4_zeno_window", &pb, ZENO, 2, 0, NULL);
  pb.method = ELGEN_DOPRI5; pb.max_steps = 10000000; pb.cap_out = steps + 10;
  run_case("dopri5_zeno_window", &pb, DOPRI, 3, 0, NULL);
  setup(&pb, steps);
  pb.max_steps = 5;
  run_case("rk4_step_limit", &pb, STEPL, 1, 0, NULL);
  pb.method = ELGEN_DOPRI5;
  run_case("dopri5_step_limit", &pb, STEPL, 1, 0, NULL);
  setup(&pb, steps);
  pb.max_events = EX_N + 1;
  run_case("rk4_event_limit", &pb, EVL, 2, 0, NULL);
  pb.method = ELGEN_DOPRI5; pb.max_steps = 10000000; pb.cap_out = steps + 10;
  run_case("dopri5_event_limit", &pb, EVL, 2, 0, NULL);
  setup(&pb, steps);
  run_case("rk4_stopped", &pb, STOP, 1, 1, NULL);
  pb.method = ELGEN_DOPRI5; pb.max_steps = 10000000;
  run_case("dopri5_stopped", &pb, STOP, 1, 1, NULL);

  /* output buffers smaller than the run: the samples stop at cap_out rows, nothing is written beyond */
  setup(&pb, steps);
  pb.cap_out = 2; pb.out_dt = EX_H;
  run_case("rk4_small_output", &pb, OK, 1, 0, NULL);
  pb.method = ELGEN_DOPRI5; pb.max_steps = 10000000;
  run_case("dopri5_small_output", &pb, DOPRI, 3, 0, NULL);

  /* sensing: noise and quantisation (rk4 every step, rk4 difference velocities every 5 steps, dopri5 at the
     sensing period), and the settings it refuses */
  {
    double sd[2 * ELGEN_P], qt[2 * ELGEN_P], sd_bad[2 * ELGEN_P];
    for (int c = 0; c < 2 * ELGEN_P; ++c) { sd[c] = c < ELGEN_P ? 1e-3 : 1e-2; qt[c] = c < ELGEN_P ? 1e-4 : 0.0; }
    for (int c = 0; c < 2 * ELGEN_P; ++c) sd_bad[c] = c == 1 ? -1.0 : 0.0;
    setup(&pb, steps);
    pb.sense = 1; pb.sense_period = EX_H; pb.sense_sd = sd; pb.sense_quantum = qt; pb.sense_seed = 5;
    run_case("rk4_sensing", &pb, ANY, 4, 0, NULL);
    pb.sense_period = 5 * EX_H; pb.sense_difference = 1; pb.sense_sd = sd_bad; sd_bad[1] = 0.0;
    run_case("rk4_sensing_difference", &pb, ANY, 4, 0, NULL);
    pb.method = ELGEN_DOPRI5; pb.max_steps = 10000000; pb.cap_out = steps + 10;
    pb.trigger_period = pb.sense_period = 20 * EX_H; pb.sense_sd = sd; pb.sense_difference = 0;
    run_case("dopri5_sensing", &pb, DOPRI, 3, 0, NULL);
    pb.trigger_period = 0.0;
    run_case("bad_dopri5_sensing_period", &pb, BAD, 1, 0, NULL);
    setup(&pb, steps);
    pb.sense = 1; pb.sense_period = 1.5 * EX_H; pb.sense_sd = sd; pb.sense_quantum = qt;
    run_case("bad_sensing_not_a_multiple", &pb, BAD, 1, 0, NULL);
    pb.sense_period = EX_H; sd_bad[1] = -1.0; pb.sense_sd = sd_bad;
    run_case("bad_sensing_negative_sd", &pb, BAD, 1, 0, NULL);
    pb.sense_sd = NULL;
    run_case("bad_sensing_no_sd", &pb, BAD, 1, 0, NULL);
    pb.sense_sd = sd;
    int st_s = -1;
    char msg_s[256];
    elgen_stepper* ss = elgen_stepper_new(&pb, &st_s, msg_s, (int)sizeof msg_s);
    printf("CASE stepper_sensing %d 0 0 0 %s\n", st_s, (!ss && st_s == ELGEN_BAD_INPUT && msg_s[0]) ? "ok" : "UNEXPECTED");
    if (ss || st_s != ELGEN_BAD_INPUT) { failures++; elgen_stepper_free(ss); }
  }

  /* sizes and settings the driver refuses */
  struct { const char* name; int field; double value; } bad[] = {
    {"n_zero", 0, 0}, {"n_negative", 0, -3}, {"p_wrong", 1, ELGEN_P + 1}, {"nx_wrong", 2, ELGEN_NX + 1},
    {"nm_wrong", 3, ELGEN_NM + 1}, {"npar_wrong", 4, ELGEN_NPAR + 1}, {"nk_wrong", 5, ELGEN_NK + 1},
    {"t_end_zero", 6, 0.0}, {"t_end_nan", 6, NAN}, {"t_end_negative", 6, -1.0}, {"h_zero", 7, 0.0},
    {"h_nan", 7, NAN}, {"cap_out_one", 8, 1}, {"out_dt_zero", 9, 0.0}, {"out_dt_nan", 9, NAN},
    {"method_unknown", 10, 7}, {"method_negative", 10, -1},
  };
  for (size_t k = 0; k < sizeof bad / sizeof bad[0]; ++k) {
    setup(&pb, steps);
    switch (bad[k].field) {
      case 0: pb.n = (elgen_int)bad[k].value; break;
      case 1: pb.p = (elgen_int)bad[k].value; break;
      case 2: pb.nx = (elgen_int)bad[k].value; break;
      case 3: pb.nm = (elgen_int)bad[k].value; break;
      case 4: pb.npar = (elgen_int)bad[k].value; break;
      case 5: pb.nk = (elgen_int)bad[k].value; break;
      case 6: pb.t_end = bad[k].value; break;
      case 7: pb.h = bad[k].value; break;
      case 8: pb.cap_out = (elgen_int)bad[k].value; break;
      case 9: pb.out_dt = bad[k].value; break;
      default: pb.method = (elgen_int)bad[k].value; break;
    }
    char name[64];
    snprintf(name, sizeof name, "bad_%s", bad[k].name);
    run_case(name, &pb, BAD, 1, 0, NULL);
  }

  /* elgen_stepper: the rk4 run in pieces equals elgen_simulate's, bit for bit */
  setup(&pb, steps);
  int st = -1;
  char msg[256];
  elgen_stepper* s = elgen_stepper_new(&pb, &st, msg, (int)sizeof msg);
  if (!s || st != ELGEN_OK) {
    fprintf(stderr, "elgen_stepper_new: %d %s\n", st, msg);
    failures++;
  } else {
    for (elgen_int k = 1; k <= steps; k += 97) elgen_stepper_advance(s, k);
    elgen_stepper_advance(s, steps + 50);   /* capped at the horizon */
    int same = elgen_stepper_step_index(s) == steps &&
               memcmp(elgen_stepper_state(s), rk4.r.x_final, sizeof(double) * EX_N * ELGEN_NX) == 0;
    printf("CASE stepper %d %lld 0 %.17g %s\n", elgen_stepper_status(s), (long long)elgen_stepper_step_index(s),
           elgen_stepper_time(s), same ? "ok" : "UNEXPECTED");
    if (!same) failures++;
    elgen_stepper_free(s);
  }
  pb.method = ELGEN_DOPRI5;
  s = elgen_stepper_new(&pb, &st, msg, (int)sizeof msg);
  printf("CASE stepper_dopri5 %d 0 0 0 %s\n", st, (!s && st == ELGEN_BAD_INPUT && msg[0]) ? "ok" : "UNEXPECTED");
  if (s || st != ELGEN_BAD_INPUT) failures++;
  elgen_stepper_free(s);
  setup(&pb, steps);
  pb.nx = ELGEN_NX + 1;
  s = elgen_stepper_new(&pb, &st, msg, (int)sizeof msg);
  printf("CASE stepper_bad_size %d 0 0 0 %s\n", st, (!s && st == ELGEN_BAD_INPUT) ? "ok" : "UNEXPECTED");
  if (s || st != ELGEN_BAD_INPUT) failures++;

  /* execution forms (elgen_simulate_ex): one follower at a time, the SIMD form (4 lanes, the widest the CPU
     runs), threads (at least one follower per thread asked): the same runs bit for bit, rk4 and dopri5 */
  for (int m = 0; m < 2; ++m) {
    const elgen_int simd[3] = {0, 4, -1}, threads[2] = {1, 3};
    buffers ref;
    int have_ref = 0;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 2; ++b) {
        setup(&pb, steps);
        if (m) { pb.method = ELGEN_DOPRI5; pb.cap_out = steps + 10; pb.max_steps = 10000000; }
        elgen_exec ex;
        memset(&ex, 0, sizeof ex);
        ex.simd = simd[a]; ex.threads = threads[b]; ex.min_agents = 1;
        buffers cur;
        alloc(&cur, &pb);
        int status = elgen_simulate_ex(&pb, &cur.r, &ex);
        int same = 1;
        if (!have_ref) {
          ref = cur;
          have_ref = 1;
        } else {
          same = status == (int)ref.r.status && cur.r.n_events == ref.r.n_events && cur.r.n_out == ref.r.n_out &&
                 memcmp(cur.r.x_final, ref.r.x_final, sizeof(double) * EX_N * ELGEN_NX) == 0 &&
                 memcmp(cur.r.ev_time, ref.r.ev_time, sizeof(double) * (size_t)cur.r.n_events) == 0 &&
                 memcmp(cur.r.ev_agent, ref.r.ev_agent, sizeof(elgen_int) * (size_t)cur.r.n_events) == 0 &&
                 memcmp(cur.r.x, ref.r.x, sizeof(double) * (size_t)(cur.r.n_out * EX_N * ELGEN_NX)) == 0;
        }
        printf("CASE forms_%s_simd%lld:%lld_threads%lld:%lld %d %lld %lld %.17g %s\n", m ? "dopri5" : "rk4",
               (long long)simd[a], (long long)ex.simd_lanes, (long long)threads[b], (long long)ex.threads_used,
               status, (long long)cur.r.steps,
               (long long)cur.r.n_events, cur.r.t_final, same ? "ok" : "UNEXPECTED");
        if (!same) failures++;
        if (ref.r.x_final != cur.r.x_final) release(&cur);
      }
    release(&ref);
  }

  release(&rk4);
  printf("driver_check: %d unexpected\n", failures);
  return failures ? 1 : 0;
}
