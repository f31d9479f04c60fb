/* The second-order Taylor bound of elgen.proof.trig_box for many boxes: the same IEEE double operations as
 * TrigMatrix._taylor_numpy (the module docstring's a-priori margins cover them in any summation order), with
 * the terms' sums done per entry across a chunk of boxes.  Compiled with -ffp-contract=off and without
 * -ffast-math, so every operation is one correctly rounded IEEE operation. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define NMAX 12          /* matrix size and coordinates at most (larger ones use the NumPy path) */
#define PMAX (NMAX * (NMAX + 1) / 2)
#define KMAX 4096       /* distinct sub-frequencies of a group at most */
#define NB 8             /* boxes per chunk of the series loop */
#define U 1.1102230246251565e-16   /* 2^-53 */
#define TINY 1e-300

typedef struct {
    int n, nz, ne, T, np, ng, D;      /* D: table stride 2D + 1 per coordinate */
    const int *gsize, *gcoord, *gnkeys, *gkeys, *inv;   /* groups, their keys (table columns), term -> key */
    const double *wr, *wi;            /* coefficients, terms sorted by entry */
    const int *ent_start;             /* ne + 1 */
    const int *wptr, *widx;           /* sparse weights per term: slot 0 value, 1..nz gradient, then pairs */
    const double *wval;
    const int *pi, *pj;               /* entry -> (i, j) */
    const int *ki, *li, *kk;          /* pair -> (k, l); k -> pair (k, k) */
    const double *ck;                 /* ½ on the diagonal pairs, 1 else */
    const double *mw0, *mw1, *mw3;    /* moments of |w|: ne, ne x nz, ne x nz^3 */
    const double *me0, *me1, *me2;    /* moments of the rounding weights: ne, ne x nz, ne x nz^2 */
    const double *const_rad, *weight_k;
    double infl;                      /* 1 + 4(T + nz^3 + 16)u */
} model;

static double up(double v) { return v + fabs(v) * (4 * U) + TINY; }

/* cyclic Jacobi: A (n x n, destroyed) -> eigenvalues ascending in w, eigenvectors in the columns of V */
static void jacobi(int n, double *A, double *w, double *V) {
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) V[i * n + j] = (i == j);
    for (int sweep = 0; sweep < 60; sweep++) {
        double off = 0, tot = 0;
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) {
                tot += A[i * n + j] * A[i * n + j];
                if (i != j) off += A[i * n + j] * A[i * n + j];
            }
        if (off <= 1e-30 * tot) break;
        for (int p = 0; p < n; p++)
            for (int q = p + 1; q < n; q++) {
                double apq = A[p * n + q];
                if (apq == 0) continue;
                double theta = (A[q * n + q] - A[p * n + p]) / (2 * apq);
                double t = (theta >= 0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1));
                double c = 1 / sqrt(t * t + 1), s = t * c;
                for (int k = 0; k < n; k++) {          /* A <- A R */
                    double akp = A[k * n + p], akq = A[k * n + q];
                    A[k * n + p] = c * akp - s * akq;
                    A[k * n + q] = s * akp + c * akq;
                }
                for (int k = 0; k < n; k++) {          /* A <- Rᵀ A */
                    double apk = A[p * n + k], aqk = A[q * n + k];
                    A[p * n + k] = c * apk - s * aqk;
                    A[q * n + k] = s * apk + c * aqk;
                }
                for (int k = 0; k < n; k++) {
                    double vkp = V[k * n + p], vkq = V[k * n + q];
                    V[k * n + p] = c * vkp - s * vkq;
                    V[k * n + q] = s * vkp + c * vkq;
                }
            }
    }
    int idx[NMAX];
    for (int i = 0; i < n; i++) { idx[i] = i; w[i] = A[i * n + i]; }
    for (int i = 1; i < n; i++)                        /* insertion sort, ascending */
        for (int j = i; j > 0 && w[idx[j]] < w[idx[j - 1]]; j--) { int t = idx[j]; idx[j] = idx[j - 1]; idx[j - 1] = t; }
    double ws[NMAX], Vs[NMAX * NMAX];
    for (int j = 0; j < n; j++) {
        ws[j] = w[idx[j]];
        for (int i = 0; i < n; i++) Vs[i * n + j] = V[i * n + idx[j]];
    }
    memcpy(w, ws, n * sizeof(double));
    memcpy(V, Vs, n * n * sizeof(double));
}

/* Y = Vᵀ X V (n x n) */
static void congruence(int n, const double *V, const double *X, double *Y) {
    double XV[NMAX * NMAX];
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double s = 0;
            for (int k = 0; k < n; k++) s += X[i * n + k] * V[k * n + j];
            XV[i * n + j] = s;
        }
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double s = 0;
            for (int k = 0; k < n; k++) s += V[k * n + i] * XV[k * n + j];
            Y[i * n + j] = s;
        }
}

static void sym(const model *m, const double *flat, double *X) {
    int n = m->n;
    for (int e = 0; e < m->ne; e++) {
        X[m->pi[e] * n + m->pj[e]] = flat[e];
        X[m->pj[e] * n + m->pi[e]] = flat[e];
    }
}

/* the best 2 x 2 compression bound over the splits {last k indices} */
static double compression(int n, const double *Ud, const double *O) {
    double best = INFINITY;
    for (int k = 1; k <= n; k++) {
        int s0 = n - k;
        double a = -INFINITY, d = -INFINITY, beta2 = 0;
        for (int i = s0; i < n; i++) {
            double v = 0;
            for (int j = s0; j < n; j++) v += O[i * n + j];
            v = Ud[i] + v;
            if (v > a) a = v;
        }
        double v;
        if (s0 > 0) {
            for (int i = 0; i < s0; i++) {
                double x = 0;
                for (int j = 0; j < s0; j++) x += O[i * n + j];
                x = Ud[i] + x;
                if (x > d) d = x;
            }
            for (int i = s0; i < n; i++)
                for (int j = 0; j < s0; j++) beta2 += O[i * n + j] * O[i * n + j];
            v = 0.5 * (a + d) + sqrt(0.25 * (a - d) * (a - d) + beta2);
        } else {
            v = a;
        }
        if (v < best) best = v;
    }
    return best;
}

/* Collatz–Wielandt: λ_max(K) <= max_i (Kx)_i / x_i for x > 0, K = diag(Ud) + O (O >= 0); x from power iteration */
static double collatz(int n, const double *Ud, const double *O) {
    double K[NMAX * NMAX], x[NMAX], y[NMAX];
    double shift = 0;
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) {
            K[i * n + j] = i == j ? Ud[i] : O[i * n + j];
            if (!isfinite(K[i * n + j])) return INFINITY;
        }
        if (-Ud[i] > shift) shift = -Ud[i];
    }
    for (int i = 0; i < n; i++) x[i] = 1.0;
    for (int it = 0; it < 60; it++) {                  /* the Perron vector of K + shift I (non-negative) */
        double nrm = 0;
        for (int i = 0; i < n; i++) {
            double s = shift * x[i];
            for (int j = 0; j < n; j++) s += K[i * n + j] * x[j];
            y[i] = s;
            nrm += s * s;
        }
        nrm = sqrt(nrm);
        if (!(nrm > 0) || !isfinite(nrm)) break;
        for (int i = 0; i < n; i++) x[i] = y[i] / nrm;
    }
    double out = -INFINITY;
    for (int i = 0; i < n; i++) x[i] = fabs(x[i]) + 1e-3 / sqrt((double)n);
    for (int i = 0; i < n; i++) {
        double kx = 0, ak = 0;
        for (int j = 0; j < n; j++) {
            kx += K[i * n + j] * x[j];
            ak += fabs(K[i * n + j]) * x[j];
        }
        double err = 2 * (n + 2) * U * ak;
        double v = up((kx + err) / x[i]);
        if (v > out) out = v;
    }
    return out;
}

/* AVX2 where the CPU has it (the same operations lane by lane, no FMA: -ffp-contract=off), chosen at load time */
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__SANITIZE_ADDRESS__)
#define WIDE __attribute__((target_clones("avx2", "default")))
#else
#define WIDE
#endif

/* the centre data of a chunk of boxes: acc (nb x ne x (1 + nz + np)): value, gradient, Hessian (upper pairs) */
WIDE static void series(const model *m, int nb, const double *tabr, const double *tabi, double *acc,
                   double (*pr)[KMAX][NB], double (*pim)[KMAX][NB]) {
    int nz = m->nz, stride = 2 * m->D + 1, ns = 1 + nz + m->np;
    int off = 0, koff = 0;
    for (int g = 0; g < m->ng; g++) {
        int gs = m->gsize[g];
        for (int key = 0; key < m->gnkeys[g]; key++) {
            const int *kc = m->gkeys + koff + key * gs;
            for (int b = 0; b < nb; b++) {
                const double *tr = tabr + (size_t)b * nz * stride, *ti = tabi + (size_t)b * nz * stride;
                int k0 = m->gcoord[off];
                double xr = tr[k0 * stride + kc[0]], xi = ti[k0 * stride + kc[0]];
                for (int j = 1; j < gs; j++) {
                    int k = m->gcoord[off + j];
                    double yr = tr[k * stride + kc[j]], yi = ti[k * stride + kc[j]];
                    double zr = xr * yr - xi * yi, zi = xr * yi + xi * yr;
                    xr = zr; xi = zi;
                }
                pr[g][key][b] = xr;
                pim[g][key][b] = xi;
            }
        }
        off += gs;
        koff += m->gnkeys[g] * gs;
    }
    for (int e = 0; e < m->ne; e++) {
        double a[1 + NMAX + PMAX][NB];
        memset(a, 0, sizeof(a));
        for (int t = m->ent_start[e]; t < m->ent_start[e + 1]; t++) {
            double zr[NB], zi[NB];
            int i0 = m->inv[t * m->ng];
            double wr = m->wr[t], wi = m->wi[t];
            if (m->ng == 2) {
                int i1 = m->inv[t * m->ng + 1];
                for (int b = 0; b < NB; b++) {
                    double er = pr[0][i0][b] * pr[1][i1][b] - pim[0][i0][b] * pim[1][i1][b];
                    double ei = pr[0][i0][b] * pim[1][i1][b] + pim[0][i0][b] * pr[1][i1][b];
                    zr[b] = er * wr - ei * wi;
                    zi[b] = er * wi + ei * wr;
                }
            } else {
                for (int b = 0; b < NB; b++) {
                    double er = pr[0][i0][b], ei = pim[0][i0][b];
                    zr[b] = er * wr - ei * wi;
                    zi[b] = er * wi + ei * wr;
                }
            }
            for (int q = m->wptr[t]; q < m->wptr[t + 1]; q++) {
                int s = m->widx[q];
                double v = m->wval[q];
                const double *z = (s >= 1 && s <= nz) ? zi : zr;
                for (int b = 0; b < NB; b++) a[s][b] += v * z[b];
            }
        }
        for (int b = 0; b < nb; b++)
            for (int s = 0; s < ns; s++)
                acc[((size_t)b * m->ne + e) * ns + s] = s == 0 ? a[s][b] : -a[s][b];
    }
}

/* one box: its centre data (value, gradient, Hessian per entry) -> ub, score (nz), λ_max(H(c)) */
WIDE static void box(const model *m, const double *r, const double *acc, double *ub, double *score, double *lamc) {
    int n = m->n, nz = m->nz, ne = m->ne, np = m->np, ns = 1 + nz + np, nn = n * n;
    double Hc[NMAX * NMAX], A[NMAX * NMAX], V[NMAX * NMAX], lam[NMAX], flat[PMAX];
    double B0[NMAX * NMAX], X[NMAX * NMAX];
    double Tk[NMAX][NMAX * NMAX], Wk[PMAX][NMAX * NMAX];
    double R3[PMAX], R0[PMAX], RR[PMAX], crr[PMAX], r2[NMAX * NMAX];
    double magG = 0, magW = 0, magH = 0, magR = 0;
    for (int e = 0; e < ne; e++) flat[e] = acc[e * ns];
    sym(m, flat, Hc);
    for (int i = 0; i < nn; i++) { A[i] = Hc[i]; if (fabs(Hc[i]) > magH) magH = fabs(Hc[i]); }
    jacobi(n, A, lam, V);
    congruence(n, V, Hc, B0);
    for (int k = 0; k < nz; k++) {
        double mx = 0;
        for (int e = 0; e < ne; e++) { flat[e] = acc[e * ns + 1 + k]; if (fabs(flat[e]) > mx) mx = fabs(flat[e]); }
        sym(m, flat, X);
        congruence(n, V, X, Tk[k]);
        magG += mx * r[k];
    }
    for (int p = 0; p < np; p++) {
        crr[p] = r[m->ki[p]] * r[m->li[p]] * m->ck[p];
        double mx = 0;
        for (int e = 0; e < ne; e++) { flat[e] = acc[e * ns + 1 + nz + p]; if (fabs(flat[e]) > mx) mx = fabs(flat[e]); }
        sym(m, flat, X);
        congruence(n, V, X, Wk[p]);
        magW += mx * crr[p];
    }
    /* the remainders per entry (forms in r with the precomputed moments) */
    for (int k = 0; k < nz; k++)
        for (int l = 0; l < nz; l++) r2[k * nz + l] = r[k] * r[l];
    for (int e = 0; e < ne; e++) {
        double s3 = 0;
        const double *w3 = m->mw3 + (size_t)e * nz * nz * nz;
        for (int k = 0; k < nz; k++)
            for (int l = 0; l < nz; l++) {
                double rkl = r2[k * nz + l];
                for (int q = 0; q < nz; q++) s3 += (rkl * r[q]) * w3[(k * nz + l) * nz + q];
            }
        R3[e] = s3 * (m->infl / 6);
        double s1 = 0;
        for (int k = 0; k < nz; k++) s1 += r[k] * m->mw1[e * nz + k];
        R0[e] = fmin(2 * m->mw0[e], s1) * m->infl;
        double e1 = 0, e2 = 0;
        for (int k = 0; k < nz; k++) e1 += r[k] * m->me1[e * nz + k];
        for (int k = 0; k < nz * nz; k++) e2 += r2[k] * m->me2[e * nz * nz + k];
        RR[e] = 2 * (m->me0[e] + e1 + e2) * m->infl + m->const_rad[e];
        double t = R0[e] + R3[e] + RR[e];
        if (t > magR) magR = t;
    }
    double S3[NMAX * NMAX], S0[NMAX * NMAX], R3t[NMAX * NMAX], R0t[NMAX * NMAX], aV[NMAX * NMAX];
    for (int e = 0; e < ne; e++) { flat[e] = R3[e] + RR[e]; }
    sym(m, flat, S3);
    for (int e = 0; e < ne; e++) { flat[e] = R0[e] + RR[e]; }
    sym(m, flat, S0);
    for (int i = 0; i < nn; i++) aV[i] = fabs(V[i]);
    congruence(n, aV, S3, R3t);
    congruence(n, aV, S0, R0t);
    double mag = magH + magG + magW + magR;
    double eps_tr = 64.0 * n * n * U * mag * 4 + TINY;
    double Ud[NMAX], O[NMAX * NMAX];
    int ext = n - 1;
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) {
            if (i == j) { O[i * n + j] = 0; continue; }
            double lin = 0, quad = 0;
            for (int k = 0; k < nz; k++) lin += fabs(Tk[k][i * n + j]) * r[k];
            for (int p = 0; p < np; p++) quad += fabs(Wk[p][i * n + j]) * crr[p];
            double off = lin + quad + R3t[i * n + j];
            O[i * n + j] = fabs(B0[i * n + j]) + fmin(off, R0t[i * n + j]) + eps_tr;
        }
        double one = 0, cross = 0;
        for (int k = 0; k < nz; k++) {
            double t = Tk[k][i * n + i], wd = Wk[m->kk[k]][i * n + i], rk = r[k];
            if (wd < 0 && fabs(t) < -wd * rk) one += t * t / (-2 * wd);
            else one += fabs(t) * rk + 0.5 * wd * rk * rk;
        }
        for (int p = 0; p < np; p++)
            if (m->ki[p] != m->li[p]) cross += fabs(Wk[p][i * n + i]) * crr[p];
        double inc3 = one + cross + R3t[i * n + i], inc0 = R0t[i * n + i];
        Ud[i] = B0[i * n + i] + fmin(inc3, inc0) + eps_tr;
    }
    /* a NaN or infinity anywhere (fmin and the comparisons below would skip a NaN): no finite bound */
    int finite = isfinite(eps_tr);
    for (int i = 0; i < n && finite; i++) finite = isfinite(Ud[i]);
    for (int i = 0; i < nn && finite; i++) finite = isfinite(O[i]);
    double lamB = finite ? fmin(compression(n, Ud, O), collatz(n, Ud, O)) : INFINITY;
    double scale = 0, osum = 0;
    for (int i = 0; i < n; i++) if (fabs(Ud[i]) > scale) scale = fabs(Ud[i]);
    for (int i = 0; i < nn; i++) osum += O[i];
    scale = scale + osum;
    lamB = up(lamB + 64.0 * n * n * U * scale);
    double F2 = 0;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double s = 0;
            for (int k = 0; k < n; k++) s += V[k * n + i] * V[k * n + j];
            double f = s - (i == j);
            F2 += f * f;
        }
    double eps = sqrt(F2) * (1 + 8 * U) + 4.0 * n * (n + 2) * U;
    double u = up(lamB >= 0 ? lamB / (1 - eps) : lamB / (1 + eps));
    *ub = (eps < 0.5 && isfinite(u)) ? u : INFINITY;
    /* split scores: the extreme row's linear coupling, its curvature, a share of the remainder */
    double tot = 0;
    for (int k = 0; k < nz; k++) {
        double s = 0;
        for (int j = 0; j < n; j++) s += fabs(Tk[k][ext * n + j]);
        score[k] = s * r[k];
        tot += r[k] * m->weight_k[k];
    }
    for (int p = 0; p < np; p++) {
        double v = fabs(Wk[p][ext * n + ext]) * crr[p];
        score[m->ki[p]] += v;
        if (m->li[p] != m->ki[p]) score[m->li[p]] += v;
    }
    /* the remainder's share of coordinate k: r_k ∂/∂r_k of the extreme diagonal's Σ|w|ρ³ (cubic in r, so a
     * coordinate left wide, like a last joint with a small inertia, gets its share); a heuristic, not a bound */
    double share[NMAX] = {0}, stot = 0;
    for (int e = 0; e < ne; e++) {
        int i = m->pi[e], j = m->pj[e];
        double a = fabs(V[i * n + ext]) * fabs(V[j * n + ext]) * (i == j ? 1.0 : 2.0);
        if (a == 0) continue;
        const double *w3 = m->mw3 + (size_t)e * nz * nz * nz;
        for (int q = 0; q < nz; q++) {
            double d = 0;
            for (int k = 0; k < nz * nz; k++) d += r2[k] * w3[k * nz + q];
            share[q] += a * r[q] * d;
        }
    }
    for (int k = 0; k < nz; k++) stot += share[k];
    for (int k = 0; k < nz; k++)
        score[k] += R3t[ext * n + ext] * (stot > 0 ? share[k] / stot
                                          : tot > 0 ? r[k] * m->weight_k[k] / tot : 1.0 / nz);
    *lamc = lam[n - 1];
}

int trig_taylor(const model *m, int b, const double *r, const double *tabr, const double *tabi,
                double *ub, double *score, double *lamc) {
    if (m->n > NMAX || m->nz > NMAX || m->nz < 1 || m->ng < 1 || m->ng > 2) return -1;
    for (int g = 0; g < m->ng; g++) if (m->gnkeys[g] > KMAX) return -1;
    int nz = m->nz, stride = 2 * m->D + 1, ns = 1 + nz + m->np;
    double *acc = malloc(sizeof(double) * NB * m->ne * ns);
    double (*pr)[KMAX][NB] = malloc(sizeof(double) * 2 * KMAX * NB), (*pim)[KMAX][NB] = malloc(sizeof(double) * 2 * KMAX * NB);
    if (!acc || !pr || !pim) { free(acc); free(pr); free(pim); return -2; }
    memset(pr, 0, sizeof(double) * 2 * KMAX * NB);
    memset(pim, 0, sizeof(double) * 2 * KMAX * NB);
    for (int b0 = 0; b0 < b; b0 += NB) {
        int nb = b - b0 < NB ? b - b0 : NB;
        series(m, nb, tabr + (size_t)b0 * nz * stride, tabi + (size_t)b0 * nz * stride, acc, pr, pim);
        for (int j = 0; j < nb; j++)
            box(m, r + (size_t)(b0 + j) * nz, acc + (size_t)j * m->ne * ns, ub + b0 + j, score + (size_t)(b0 + j) * nz,
                lamc + b0 + j);
    }
    free(acc); free(pr); free(pim);
    return 0;
}
