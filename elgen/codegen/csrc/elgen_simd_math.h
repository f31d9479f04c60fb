/*
 * elgen's SIMD form: the vector type of W doubles, its loads and stores, and elgen's vector sine and cosine
 * (hand-written, shipped with elgen; included by elgen_simd.h inside an elgen_simd_<isa>.c unit, which defines
 * ELGEN_W, the lanes).
 */
#ifndef ELGEN_SIMD_MATH_H
#define ELGEN_SIMD_MATH_H

#ifndef ELGEN_W
#error "define ELGEN_W (the lanes) before including elgen_simd_math.h"
#endif

#include <math.h>
#include <string.h>

typedef double elgen_vd __attribute__((vector_size(ELGEN_W * sizeof(double))));
#define ELGEN_ALIGN __attribute__((aligned(ELGEN_W * sizeof(double))))

static inline elgen_vd elgen_vload(const double* p) {
  elgen_vd v;
  memcpy(&v, p, sizeof v);
  return v;
}
static inline void elgen_vstore(double* p, elgen_vd v) { memcpy(p, &v, sizeof v); }
static inline elgen_vd elgen_vsplat(double c) {
  elgen_vd v;
  for (int l = 0; l < ELGEN_W; ++l) v[l] = c;
  return v;
}

/* elgen's vector sine and cosine (the SIMD form with vector math, elgen_exec.math = 1; not bit-identical to libm,
   error below one ulp: tests/test_simd.py). x = k pi/2 + r, k the nearest integer to x 2/pi, r by Cody-Waite in
   three parts of pi/2 (33 + 33 + 53 bits, k C1 and k C2 exact for |k| < 2^20) kept as a double-double r + rl;
   Taylor polynomials of sin r and cos r to r^17 and r^16 on |r| <= pi/4 (truncation below 1e-18 relative),
   evaluated by Estrin's scheme;
   the quadrant k mod 4 from the rounding constant's low bits. Lanes with |x| > 2^19, not finite, or within 2^-27
   of a multiple of pi/2 other than 0 (where the reduction loses relative accuracy) take libm's sincos. Only + - x
   and no contraction: the same results with 4 or 8 lanes. */
typedef long long elgen_vi __attribute__((vector_size(ELGEN_W * sizeof(long long))));

static inline void elgen_vsincos(elgen_vd x, elgen_vd* so, elgen_vd* co, int nl) {
  const double two_over_pi = 0.6366197723675814, shift = 6755399441055744.0;     /* 0x1.8p52 */
  const double c1 = 1.5707963267341256, c2 = 6.077100506303966e-11, c3 = 2.0222662487959506e-21;
  const elgen_vd t = x * two_over_pi + shift;
  const elgen_vd k = t - shift;
  const elgen_vi q = (elgen_vi)t;                          /* the low bits of t's mantissa: k mod 4 */
  const elgen_vd t1 = x - k * c1;
  const elgen_vd p2 = k * c2, p3 = k * c3;
  const elgen_vd t2 = t1 - p2;
  const elgen_vd r = t2 - p3;
  const elgen_vd rl = ((t1 - t2) - p2) + ((t2 - r) - p3);
  const elgen_vd z = r * r, z2 = z * z, z4 = z2 * z2;       /* Estrin's scheme: short dependency chains */
  const elgen_vd ps = (-0.16666666666666666 + z * 0.008333333333333333) +
                      z2 * (-0.0001984126984126984 + z * 2.7557319223985893e-06) +
                      z4 * ((-2.505210838544172e-08 + z * 1.6059043836821613e-10) +
                            z2 * (-7.647163731819816e-13 + z * 2.8114572543455206e-15));
  const elgen_vd sr = r + (rl + (r * z) * ps);
  const elgen_vd pc = (0.041666666666666664 + z * -0.001388888888888889) +
                      z2 * (2.48015873015873e-05 + z * -2.755731922398589e-07) +
                      z4 * ((2.08767569878681e-09 + z * -1.1470745597729725e-11) + z2 * 4.779477332387385e-14);
  const elgen_vd hz = 0.5 * z, w = 1.0 - hz;
  const elgen_vd cr = w + (((1.0 - w) - hz) + ((z * z) * pc - r * rl));
  const elgen_vi zero = q - q;
  const elgen_vi swap = (q & 1) != zero, neg_s = (q & 2) != zero, neg_c = ((q + 1) & 2) != zero;
  const elgen_vi sign = zero + (-9223372036854775807LL - 1);
  const elgen_vi s_ = (((elgen_vi)cr & swap) | ((elgen_vi)sr & ~swap)) ^ (sign & neg_s);
  const elgen_vi c_ = (((elgen_vi)sr & swap) | ((elgen_vi)cr & ~swap)) ^ (sign & neg_c);
  elgen_vd s = (elgen_vd)s_, c = (elgen_vd)c_;
  const elgen_vi abs_mask = zero + 0x7fffffffffffffffLL;
  const elgen_vd ax = (elgen_vd)((elgen_vi)x & abs_mask), ar = (elgen_vd)((elgen_vi)r & abs_mask);
  const elgen_vi libm = ~(ax <= 524288.0) | ((k != 0.0) & (ar < 7.450580596923828e-09));
  long long any = 0;
  for (int l = 0; l < ELGEN_W; ++l) any |= libm[l];
  if (any)
    for (int l = 0; l < nl; ++l)
      if (libm[l]) {
        double sl, cl;
        sincos(x[l], &sl, &cl);
        s[l] = sl; c[l] = cl;
      }
  *so = s;
  *co = c;
}

#endif
