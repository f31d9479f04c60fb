/* The cost of one libm sincos call (elgen/bench/libm_floor.py): n distinct arguments, `rounds` times over,
 * every result used, so no call can be hoisted or dropped. Compiled with elgen's compiler and flags. */
#define _GNU_SOURCE   /* sincos */
#include <math.h>
#include <time.h>

double elgen_sincos_ns(const double *x, long n, long rounds, double *checksum) {
    struct timespec a, b;
    double acc = 0.0;
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (long k = 0; k < rounds; k++)
        for (long i = 0; i < n; i++) {
            double s, c;
            sincos(x[i], &s, &c);
            acc += s * c;
        }
    clock_gettime(CLOCK_MONOTONIC, &b);
    *checksum = acc;
    return ((double)(b.tv_sec - a.tv_sec) * 1e9 + (double)(b.tv_nsec - a.tv_nsec)) / ((double)n * (double)rounds);
}
