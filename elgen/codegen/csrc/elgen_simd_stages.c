/*
 * elgen's SIMD form: rk4's stage combinations on the structure-of-arrays stage arrays (hand-written, shipped with
 * elgen; included by each elgen_simd_<isa>.c unit, so they run with its vector instructions). Each entry is the
 * scalar expression of rk4_step, operand for operand: xs = xa + (a k) with a = 0.5 hk or hk computed by the caller
 * as rk4_step computes it, and xs = xa + (hk / 6) (((k1 + 2 k2) + 2 k3) + k4), with the new state's check.
 */
void ELGEN_SIMD(elgen_simd_axpy)(double* restrict xs, const double* restrict xa, const double* restrict k, double a,
                                 elgen_int c0, elgen_int c1) {
  for (elgen_int c = c0; c < c1; ++c) xs[c] = xa[c] + a * k[c];
}

/* ... and whether an entry of the new state is not finite or beyond lim (the driver's state check then runs
   state_ok for the message; padding lanes repeat a follower's values, so they add no false alarm) */
int ELGEN_SIMD(elgen_simd_rk4_final)(double* restrict xs, const double* restrict xa, const double* restrict k1,
                                     const double* restrict k2, const double* restrict k3, const double* restrict k4,
                                     double a, double lim, elgen_int c0, elgen_int c1) {
  int bad = 0;
  for (elgen_int c = c0; c < c1; ++c) {
    const double v = xa[c] + a * (k1[c] + 2.0 * k2[c] + 2.0 * k3[c] + k4[c]);
    xs[c] = v;
    bad |= !(fabs(v) <= lim);
  }
  return bad;
}
