/*
 * elgen's SIMD form of the fast path (hand-written, shipped with elgen, copied into builds that have it).
 *
 * The closed loop and the trigger of W followers at once, one follower per lane of GCC vector types, inputs in
 * structure-of-arrays blocks. The kernels and the per-structure group functions are generated
 * (elgen_simd_kernels.c, elgen/codegen/simd.py) and compiled once per instruction set (elgen_simd_avx2.c: 4
 * lanes, elgen_simd_avx512.c: 8 lanes); the driver picks one at run time from the CPU (__builtin_cpu_supports)
 * and falls back to the scalar fast path. A lane computes bit for bit what the scalar fast function computes.
 *
 * A group is up to W followers of one structure; its last lanes, when it has fewer than W followers, repeat
 * the first follower's inputs and their results are dropped. Events stay per follower: the driver takes them
 * from the trigger values in follower order, through its one hold path (call_hold).
 */
#ifndef ELGEN_SIMD_H
#define ELGEN_SIMD_H

#include "elgen.h"

#include <math.h>
#include <string.h>

/* followers i0 .. i0 + nl - 1 (nl <= W) of structure s, and the group's parameter and gain blocks (entry e of
   lane l at [e * W + l]; built once per run by the driver) */
typedef struct {
  elgen_int i0;
  int nl, s;
  const double* pc_rhs;
  const double* pc_trigger;
  const double* k;
  elgen_int xb, pb, mb, tb;   /* the group's block in the SoA stage arrays (elgen_simd_soa): state, P-, NM-, tt-wide */
} elgen_simd_group;

/* what a call reads and writes: the driver's row-major arrays */
typedef struct {
  const double* x;            /* agent states; follower i's row at xoff[i] (mixed builds) or i * nx */
  const elgen_int* xoff;
  double* xdot;               /* rhs: the derivatives, rows as x */
  const double *sq, *sv;      /* (n, P) neighbour sums */
  const double *tau, *mem;    /* (n, P) held inputs, (n, NM) event memories */
  const double* tt;           /* the time-only values: follower i's at tt + tt_at[i] */
  const elgen_int* tt_at;
  double* f;                  /* trigger: the values (n) */
  int vecmath;                /* 1: sin and cos by elgen_vsincos (not bit-identical to libm) */
} elgen_simd_args;

/* the rk4 stages' arrays, structure-of-arrays: group g's block of an array at its offset in g (xb, pb, mb, tb),
   entry e of lane l at [offset + e * W + l] */
typedef struct {
  const double* x;            /* a stage's state */
  double* xdot;               /* its derivative */
  const double *sq, *sv;      /* the stage's neighbour sums (closed loops that read them) */
  const double *tau, *mem;    /* held inputs, event memories */
  const double* tt;           /* the stage's time-only values */
  int vecmath;
} elgen_simd_soa;

/* rk4's whole step a group at a time (closed loops that read their own follower only): rows in, rows out */
typedef struct {
  const double* x;            /* the state, rows as elgen_simd_args.x */
  const elgen_int* xoff;
  double* xs;                 /* the new state, the same rows */
  const double *tau, *mem;    /* (n, P), (n, NM) */
  double half, hk, sixth;     /* 0.5 * hk, hk, hk / 6.0 as rk4_step computes them */
  double lim;                 /* the state check's bound */
  int vecmath;
} elgen_simd_rk4;

/* the trigger round a group at a time: each lane's neighbour sums (as the driver's neighbour_sums forms them),
   written to sq, sv (the driver's rows, for the holds), and the trigger values */
typedef struct {
  const double* x;            /* the state, rows as elgen_simd_args.x */
  const elgen_int* xoff;
  const elgen_int *indptr, *indices;   /* elgen_problem's CSR adjacency */
  const double *weights, *q0;
  double *sq, *sv;            /* out: (n, P) */
  const double* mem;          /* (n, NM) */
  const double* tt;           /* follower i's time-only values at tt + tt_at[i] */
  const elgen_int* tt_at;
  double* f;                  /* out: (n) */
  int vecmath;
} elgen_simd_trig;

typedef void (*elgen_simd_fn)(const elgen_simd_args* a, const elgen_simd_group* g, elgen_int ngroups);
typedef void (*elgen_simd_trig_fn)(const elgen_simd_trig* a, const elgen_simd_group* g, elgen_int ngroups);
void elgen_simd_trigger_round_avx2(const elgen_simd_trig* a, const elgen_simd_group* g, elgen_int ngroups);
void elgen_simd_trigger_round_avx512(const elgen_simd_trig* a, const elgen_simd_group* g, elgen_int ngroups);
typedef int (*elgen_simd_rk4_fn)(const elgen_simd_rk4* a, const elgen_simd_group* g, elgen_int ngroups);
int elgen_simd_rk4_local_avx2(const elgen_simd_rk4* a, const elgen_simd_group* g, elgen_int ngroups);
int elgen_simd_rk4_local_avx512(const elgen_simd_rk4* a, const elgen_simd_group* g, elgen_int ngroups);
/* rk4's stage combinations (elgen_simd_stages.c) */
typedef void (*elgen_simd_axpy_fn)(double* xs, const double* xa, const double* k, double a, elgen_int c0, elgen_int c1);
typedef int (*elgen_simd_final_fn)(double* xs, const double* xa, const double* k1, const double* k2, const double* k3,
                                   const double* k4, double a, double lim, elgen_int c0, elgen_int c1);
typedef void (*elgen_simd_soa_fn)(const elgen_simd_soa* a, const elgen_simd_group* g, elgen_int ngroups);

void elgen_simd_axpy_avx2(double* xs, const double* xa, const double* k, double a, elgen_int c0, elgen_int c1);
void elgen_simd_axpy_avx512(double* xs, const double* xa, const double* k, double a, elgen_int c0, elgen_int c1);
int elgen_simd_rk4_final_avx2(double* xs, const double* xa, const double* k1, const double* k2, const double* k3,
                              const double* k4, double a, double lim, elgen_int c0, elgen_int c1);
int elgen_simd_rk4_final_avx512(double* xs, const double* xa, const double* k1, const double* k2, const double* k3,
                                const double* k4, double a, double lim, elgen_int c0, elgen_int c1);
void elgen_simd_rhs_avx2(const elgen_simd_args* a, const elgen_simd_group* g, elgen_int ngroups);
void elgen_simd_rhs_soa_avx2(const elgen_simd_soa* a, const elgen_simd_group* g, elgen_int ngroups);
void elgen_simd_rhs_soa_avx512(const elgen_simd_soa* a, const elgen_simd_group* g, elgen_int ngroups);
void elgen_simd_rhs_avx512(const elgen_simd_args* a, const elgen_simd_group* g, elgen_int ngroups);

#ifdef ELGEN_W   /* inside an elgen_simd_<isa>.c unit */
#include "elgen_simd_math.h"
#endif

#endif
