/*
 * Example: link the elgen library of this folder and run a few closed-loop steps.
 *
 *   make          builds ./example_main against the shared library and runs it
 *
 * The network, initial state, parameters and gains in example_data.h are those of the spec this
 * folder was built from (any spec with the same structure reuses the library with its own numbers).
 */
#include <stdio.h>
#include <stdlib.h>

#include "elgen.h"
#include "example_data.h"

int main(void) {
  elgen_int sizes[6];
  elgen_sizes(sizes);
  if (elgen_abi_version() != ELGEN_ABI_VERSION || sizes[1] != ELGEN_NX) {
    fprintf(stderr, "library does not match elgen.h\n");
    return 2;
  }
  const elgen_int n = EX_N, steps = EX_STEPS;
  elgen_problem pb = {0};
  pb.n = n; pb.p = ELGEN_P; pb.nx = EX_NX / n; pb.nm = ELGEN_NM; pb.npar = EX_NPAR / n; pb.nk = EX_NK / n;
#if ELGEN_MIXED
  pb.nx = EX_NX; pb.npar = EX_NPAR; pb.nk = EX_NK;    /* a mixed build: totals, and each agent's structure */
  pb.structure = ex_structure;
#endif
  pb.indptr = ex_indptr; pb.indices = ex_indices; pb.weights = ex_weights;
  pb.q0 = ex_q0; pb.x0 = ex_x0; pb.par = ex_par; pb.gains = ex_gains;
  pb.method = ELGEN_RK4;
  pb.h = EX_H;
  pb.t_end = EX_H * (double)steps;
  pb.out_dt = EX_H;
  pb.cap_out = steps + 3;
  pb.divergence_bound = 1e6;
  pb.zeno_window = 0.0; pb.zeno_events = 1000; pb.zeno_min_interval = 0.0;
  pb.max_steps = steps + 10;
  pb.max_events = n * (steps + 2);
  pb.event_samples = 4; pb.event_resolution = 1e-3; pb.rtol = 1e-8; pb.atol = 1e-10; pb.event_tol = 1e-12;

  elgen_result res = {0};
  res.t = malloc(sizeof(double) * pb.cap_out);
  res.x = malloc(sizeof(double) * pb.cap_out * EX_NX);
  res.tau = malloc(sizeof(double) * pb.cap_out * n * ELGEN_P);
  res.mem = malloc(sizeof(double) * (pb.cap_out * n * ELGEN_NM + 1));
  res.ev_agent = malloc(sizeof(elgen_int) * pb.max_events);
  res.ev_time = malloc(sizeof(double) * pb.max_events);
  res.ev_step = malloc(sizeof(elgen_int) * pb.max_events);
  res.x_final = malloc(sizeof(double) * EX_NX);
  res.tau_final = malloc(sizeof(double) * n * ELGEN_P);
  res.mem_final = malloc(sizeof(double) * (n * ELGEN_NM + 1));

  int status = elgen_simulate(&pb, &res);
  printf("elgen example: controller %s, trigger %s, %lld followers, %lld rk4 steps of h = %g\n",
         ELGEN_CONTROLLER, ELGEN_TRIGGER, (long long)n, (long long)res.steps, pb.h);
  printf("status %d %s\n", status, res.message);
  printf("t_final %.9g, events %lld (incl. t = 0), fast path %lld\n", res.t_final, (long long)res.n_events,
         (long long)res.fast_path);
  for (elgen_int i = 0, off = 0; i < n; off += ex_nx[i], ++i) {
    printf("agent %lld x =", (long long)(i + 1));
    for (elgen_int c = 0; c < ex_nx[i]; ++c) printf(" %.17g", res.x_final[off + c]);
    printf("\n");
  }
  free(res.t); free(res.x); free(res.tau); free(res.mem); free(res.ev_agent); free(res.ev_time);
  free(res.ev_step); free(res.x_final); free(res.tau_final); free(res.mem_final);
  return status == ELGEN_OK ? 0 : 1;
}
