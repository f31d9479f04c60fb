/* The roofline of `make bench`: the paper's Simulation 2 written by hand, for the bench only (not generated,
   not used by elgen's simulations).

   Five two-link arms (Section VI: m1 = 1, m2 = 2, d1 = 1.5, d2 = 1, g = 0), the constant-gain controller
   tau_i = -z_i(t_k) with z_i = s_q,i + mu s_v,i (eq. agent_control_law_direct, mu = 4), the mixed trigger
   ||e_i||^2 - mu^-2 beta1^2 ||s_q,i||^2 - beta2^2 ||s_v,i||^2 - 1.8 exp(-0.2 t) >= 0 (eq. agent_trigger_direct,
   beta1 = beta2 = 0.6), classical RK4 at h with tau held over each step and the triggers checked at every
   step's end (the paper's fixed-step semantics), samples of the state every `stride` steps.
   What a careful engineer would write in plain C for this one problem: constants folded, the graph as
   unrolled sums, q_ddot from the closed-form 2 x 2 inverse. */
#include <math.h>
#include <string.h>
#include <time.h>

#define N 5
#define NX 4

static const double A_ = 8.75, B_ = 3.0, C_ = 2.0;   /* M11 = A + 2B cos q2, M12 = C + B cos q2, M22 = C */
static const double MU = 4.0, B1 = 0.6, B2 = 0.6, OMEGA_A = 1.8, OMEGA_K = 0.2;
static const double Q0[2] = {M_PI / 6.0, M_PI / 3.0};

/* s_q,i and s_v,i of the spec's graph (a_ij = -L_ij; j = 0 the leader, at rest) */
static void sums(const double x[N][NX], double sq[N][2], double sv[N][2]) {
  for (int c = 0; c < 2; ++c) {
    const double q1 = x[0][c], q2 = x[1][c], q3 = x[2][c], q4 = x[3][c], q5 = x[4][c], l = Q0[c];
    const double v1 = x[0][2 + c], v2 = x[1][2 + c], v3 = x[2][2 + c], v4 = x[3][2 + c], v5 = x[4][2 + c];
    sq[0][c] = 1.0 * (q1 - l) + 1.55 * (q1 - q2);
    sv[0][c] = 1.0 * v1 + 1.55 * (v1 - v2);
    sq[1][c] = 1.0 * (q2 - l) + 2.1 * (q2 - q3);
    sv[1][c] = 1.0 * v2 + 2.1 * (v2 - v3);
    sq[2][c] = 2.1 * (q3 - q2);
    sv[2][c] = 2.1 * (v3 - v2);
    sq[3][c] = 1.35 * (q4 - q1) + 1.75 * (q4 - q2) + 2.35 * (q4 - q3);
    sv[3][c] = 1.35 * (v4 - v1) + 1.75 * (v4 - v2) + 2.35 * (v4 - v3);
    sq[4][c] = 2.9 * (q5 - q3) + 1.25 * (q5 - q4);
    sv[4][c] = 2.9 * (v5 - v3) + 1.25 * (v5 - v4);
  }
}

/* x_dot of every arm: M(q) q_ddot = tau - C(q, q_dot) q_dot, with C from the Christoffel symbols
   (c = -B sin q2: C = [c dq2, c (dq1 + dq2); -c dq1, 0]) and M^-1 = adj(M) / det M */
static void rhs(const double x[N][NX], const double tau[N][2], double xd[N][NX]) {
  for (int i = 0; i < N; ++i) {
    const double c2 = cos(x[i][1]), s2 = sin(x[i][1]), v1 = x[i][2], v2 = x[i][3];
    const double m11 = A_ + 2.0 * B_ * c2, m12 = C_ + B_ * c2, m22 = C_;
    const double w1 = B_ * v1 * s2, w2 = B_ * v2 * s2;         /* -c dq1, -c dq2 */
    const double r1 = tau[i][0] + (w2 * v1 + (w1 + w2) * v2), r2 = tau[i][1] - w1 * v1;
    const double det = m11 * m22 - m12 * m12;
    xd[i][0] = v1;
    xd[i][1] = v2;
    xd[i][2] = m22 / det * r1 - m12 / det * r2;
    xd[i][3] = m11 / det * r2 - m12 / det * r1;
  }
}

static long trigger_and_hold(const double x[N][NX], double t, double tau[N][2], double mem[N][2], long step,
                            long* ev_agent, long* ev_step, long n_ev, long max_ev) {
  double sq[N][2], sv[N][2];
  sums(x, sq, sv);
  const double omega = OMEGA_A * exp(-(OMEGA_K * t));
  for (int i = 0; i < N; ++i) {
    const double z1 = sq[i][0] + MU * sv[i][0], z2 = sq[i][1] + MU * sv[i][1];
    const double e1 = mem[i][0] - z1, e2 = mem[i][1] - z2;
    const double f = e1 * e1 + e2 * e2 - (B1 * B1 / (MU * MU) * (sq[i][0] * sq[i][0] + sq[i][1] * sq[i][1])
                                          + B2 * B2 * (sv[i][0] * sv[i][0] + sv[i][1] * sv[i][1])) - omega;
    if (step == 0 || f >= 0.0) {            /* t = 0: every agent samples */
      mem[i][0] = z1; mem[i][1] = z2;
      tau[i][0] = -z1; tau[i][1] = -z2;
      if (n_ev < max_ev) { ev_agent[n_ev] = i; ev_step[n_ev] = step; }
      ++n_ev;
    }
  }
  return n_ev;
}

/* Runs the simulation from the paper's initial state; returns the number of events (t = 0 included, the first
   max_ev logged), the wall time of the run in *wall_s and the final state in x_final (N x NX). */
long elgen_sim2_hand(double t_end, double h, long stride, double* samples, long max_samples, long* ev_agent,
                     long* ev_step, long max_ev, double* x_final, double* wall_s) {
  struct timespec t0, t1;
  clock_gettime(CLOCK_MONOTONIC, &t0);
  double x[N][NX] = {{M_PI / 5, M_PI / 6, 0.8, 0.2}, {M_PI / 6, M_PI / 4, -0.2, 0.3}, {M_PI / 9, M_PI / 6, 0.6, -0.4},
                     {M_PI / 8, M_PI / 4, 0.5, 0.1}, {M_PI / 9, M_PI / 6, 0.1, 0.0}};
  double tau[N][2], mem[N][2] = {{0.0}}, k1[N][NX], k2[N][NX], k3[N][NX], k4[N][NX], xs[N][NX];
  long n_ev = trigger_and_hold(x, 0.0, tau, mem, 0, ev_agent, ev_step, 0, max_ev);
  long nsteps = (long)ceil(t_end / h - 1e-9), n_samples = 0;
  if (max_samples > 0) { memcpy(samples, x, sizeof x); n_samples = 1; }
  double t = 0.0;
  for (long k = 0; k < nsteps; ++k) {
    const double t_next = (k + 1 == nsteps) ? t_end : (double)(k + 1) * h, hk = t_next - t;
    rhs(x, tau, k1);
    for (int i = 0; i < N; ++i) for (int c = 0; c < NX; ++c) xs[i][c] = x[i][c] + 0.5 * hk * k1[i][c];
    rhs(xs, tau, k2);
    for (int i = 0; i < N; ++i) for (int c = 0; c < NX; ++c) xs[i][c] = x[i][c] + 0.5 * hk * k2[i][c];
    rhs(xs, tau, k3);
    for (int i = 0; i < N; ++i) for (int c = 0; c < NX; ++c) xs[i][c] = x[i][c] + hk * k3[i][c];
    rhs(xs, tau, k4);
    for (int i = 0; i < N; ++i)
      for (int c = 0; c < NX; ++c) x[i][c] += hk / 6.0 * (k1[i][c] + 2.0 * k2[i][c] + 2.0 * k3[i][c] + k4[i][c]);
    t = t_next;
    n_ev = trigger_and_hold(x, t, tau, mem, k + 1, ev_agent, ev_step, n_ev, max_ev);
    if ((k + 1) % stride == 0 && n_samples < max_samples) memcpy(samples + NX * N * n_samples++, x, sizeof x);
  }
  memcpy(x_final, x, sizeof x);
  clock_gettime(CLOCK_MONOTONIC, &t1);
  *wall_s = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
  return n_ev;
}
