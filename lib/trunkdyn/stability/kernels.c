/* The stability estimators' loops in C: the k-d tree of trunkdyn.stability.neighbours and
 * the divergence-curve kernels of trunkdyn.stability.lyapunov.
 *
 * Each function is a line-by-line translation of the Python kernel of the same name
 * (``_<name>_kernel``), which stays the reference and the fallback (compiled by numba):
 * the same operations in the same order, so that the results are the same bits
 * (tests/test_native.py). Compiled without fast-math and with floating-point contraction
 * off (no fused multiply-add), as numba compiles the Python kernels.
 *
 * Arrays are C-contiguous; integers int64_t, reals double. Scratch memory is allocated
 * here and freed before returning; a function that cannot allocate returns -1.
 */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>

typedef int64_t i64;

/* Median-split k-d tree over the rows of pts (m, d); see _kd_build_kernel. The caller
 * allocates perm (m), start, end, child (filled with -1), sdim, divlow, divhigh (maxnodes)
 * and xt (d, m). Returns the number of nodes, or -1. */
i64 kd_build(const double *restrict pts, i64 m, i64 d, i64 leafsize, i64 *restrict perm,
             i64 *restrict start, i64 *restrict end, i64 *restrict child, i64 *restrict sdim,
             double *restrict divlow, double *restrict divhigh, double *restrict xt)
{
    double *keys = malloc(sizeof(double) * (size_t)(m > 0 ? m : 1));
    double *lo = malloc(sizeof(double) * (size_t)d);
    double *hi = malloc(sizeof(double) * (size_t)d);
    i64 stack[128];
    if (!keys || !lo || !hi) {
        free(keys); free(lo); free(hi);
        return -1;
    }
    for (i64 t = 0; t < m; t++)
        perm[t] = t;
    start[0] = 0;
    end[0] = m;
    i64 nnodes = 1;
    stack[0] = 0;
    i64 sp = 1;
    while (sp > 0) {
        sp -= 1;
        i64 nd = stack[sp];
        i64 s = start[nd];
        i64 e = end[nd];
        if (e - s <= leafsize)
            continue;
        i64 step = (e - s) / 256;
        if (step < 1)
            step = 1;
        i64 dim;
        double spread;
        for (;;) {
            for (i64 k = 0; k < d; k++) {
                lo[k] = pts[perm[s] * d + k];
                hi[k] = lo[k];
            }
            for (i64 t = s + step; t < e; t += step) {
                i64 p = perm[t];
                for (i64 k = 0; k < d; k++) {
                    double v = pts[p * d + k];
                    if (v < lo[k])
                        lo[k] = v;
                    else if (v > hi[k])
                        hi[k] = v;
                }
            }
            dim = 0;
            spread = hi[0] - lo[0];
            for (i64 k = 1; k < d; k++) {
                if (hi[k] - lo[k] > spread) {
                    spread = hi[k] - lo[k];
                    dim = k;
                }
            }
            if (spread > 0.0 || step == 1)
                break;
            step = 1;
        }
        if (spread <= 0.0)
            continue;
        for (i64 t = s; t < e; t++)
            keys[t] = pts[perm[t] * d + dim];
        i64 mid = (s + e) / 2;
        i64 left = s;
        i64 right = e - 1;
        while (right > left) {
            double a = keys[left];
            double b = keys[(left + right) / 2];
            double c = keys[right];
            double pivot;
            if (a < b)
                pivot = b < c ? b : (a < c ? c : a);
            else
                pivot = a < c ? a : (b < c ? c : b);
            i64 i = left;
            i64 j = right;
            while (i <= j) {
                while (keys[i] < pivot)
                    i += 1;
                while (keys[j] > pivot)
                    j -= 1;
                if (i <= j) {
                    double tk = keys[i];
                    keys[i] = keys[j];
                    keys[j] = tk;
                    i64 tp = perm[i];
                    perm[i] = perm[j];
                    perm[j] = tp;
                    i += 1;
                    j -= 1;
                }
            }
            if (mid <= j)
                right = j;
            else if (mid >= i)
                left = i;
            else
                break;
        }
        double dl = keys[s];
        for (i64 t = s + 1; t < mid; t++)
            if (keys[t] > dl)
                dl = keys[t];
        sdim[nd] = dim;
        divlow[nd] = dl;
        divhigh[nd] = keys[mid];
        i64 c0 = nnodes;
        nnodes += 2;
        child[nd] = c0;
        start[c0] = s;
        end[c0] = mid;
        start[c0 + 1] = mid;
        end[c0 + 1] = e;
        stack[sp] = c0;
        stack[sp + 1] = c0 + 1;
        sp += 2;
    }
    for (i64 t = 0; t < m; t++) {
        i64 p = perm[t];
        for (i64 k = 0; k < d; k++)
            xt[k * m + t] = pts[p * d + k];
    }
    free(keys); free(lo); free(hi);
    return nnodes;
}

/* Exact nearest neighbour of each row i of pts among rows j with |i - j| > theiler; see
 * _kd_theiler_nn_kernel. Writes out (m) and outd (m); returns 0, or -1. */
i64 kd_theiler_nn(const double *restrict pts, i64 m, i64 d, i64 theiler,
                  const i64 *restrict perm, const double *restrict xt,
                  const i64 *restrict start, const i64 *restrict end,
                  const i64 *restrict child, i64 nnodes, const i64 *restrict sdim,
                  const double *restrict divlow, const double *restrict divhigh,
                  i64 *restrict out, double *restrict outd)
{
    enum { MAXST = 128 };
    i64 stk[MAXST];
    double stb[MAXST];
    i64 maxleaf = 1;
    for (i64 nd = 0; nd < nnodes; nd++)
        if (child[nd] < 0 && end[nd] - start[nd] > maxleaf)
            maxleaf = end[nd] - start[nd];
    double *std_ = malloc(sizeof(double) * (size_t)(MAXST * d));
    double *dists = malloc(sizeof(double) * (size_t)d);
    double *q = malloc(sizeof(double) * (size_t)d);
    double *acc0 = malloc(sizeof(double) * (size_t)maxleaf);
    double *acc1 = malloc(sizeof(double) * (size_t)maxleaf);
    double *acc2 = malloc(sizeof(double) * (size_t)maxleaf);
    double *acc3 = malloc(sizeof(double) * (size_t)maxleaf);
    if (!std_ || !dists || !q || !acc0 || !acc1 || !acc2 || !acc3) {
        free(std_); free(dists); free(q); free(acc0); free(acc1); free(acc2); free(acc3);
        return -1;
    }
    const double slack = 1.0 + 1e-12;
    i64 prev = -1;
    for (i64 i = 0; i < m; i++) {
        for (i64 k = 0; k < d; k++)
            q[k] = pts[i * d + k];
        double best = INFINITY;
        i64 bj = -1;
        i64 c = prev + 1;
        if (prev >= 0 && c < m && (c - i > theiler || i - c > theiler)) {
            double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
            i64 k = 0;
            while (k + 4 <= d) {
                double a0 = q[k] - pts[c * d + k];
                double a1 = q[k + 1] - pts[c * d + k + 1];
                double a2 = q[k + 2] - pts[c * d + k + 2];
                double a3 = q[k + 3] - pts[c * d + k + 3];
                s0 += a0 * a0;
                s1 += a1 * a1;
                s2 += a2 * a2;
                s3 += a3 * a3;
                k += 4;
            }
            double s = s0 + s1 + s2 + s3;
            while (k < d) {
                double a0 = q[k] - pts[c * d + k];
                s += a0 * a0;
                k += 1;
            }
            best = s;
            bj = c;
        }
        for (i64 k = 0; k < d; k++)
            std_[k] = 0.0;
        stk[0] = 0;
        stb[0] = 0.0;
        i64 sp = 1;
        while (sp > 0) {
            sp -= 1;
            i64 nd = stk[sp];
            double md = stb[sp];
            if (md > best * slack)
                continue;
            for (i64 k = 0; k < d; k++)
                dists[k] = std_[sp * d + k];
            i64 ch = child[nd];
            while (ch >= 0) {
                i64 dim = sdim[nd];
                double v = q[dim];
                double d1 = v - divlow[nd];
                double d2 = v - divhigh[nd];
                i64 near, far;
                double cut;
                if (d1 + d2 < 0.0) {
                    near = ch;
                    far = ch + 1;
                    cut = d2 * d2;
                } else {
                    near = ch + 1;
                    far = ch;
                    cut = d1 * d1;
                }
                double mfar = md + cut - dists[dim];
                if (mfar <= best * slack) {
                    stk[sp] = far;
                    stb[sp] = mfar;
                    for (i64 k = 0; k < d; k++)
                        std_[sp * d + k] = dists[k];
                    std_[sp * d + dim] = cut;
                    sp += 1;
                }
                nd = near;
                ch = child[nd];
            }
            i64 t0 = start[nd];
            i64 nl = end[nd] - t0;
            i64 below = 0;
            if (d == 6) {
                double q0 = q[0], q1 = q[1], q2 = q[2], q3 = q[3], q4 = q[4], q5 = q[5];
                const double *restrict x0 = xt + 0 * m + t0, *restrict x1 = xt + 1 * m + t0,
                             *restrict x2 = xt + 2 * m + t0, *restrict x3 = xt + 3 * m + t0,
                             *restrict x4 = xt + 4 * m + t0, *restrict x5 = xt + 5 * m + t0;
                for (i64 t = 0; t < nl; t++) {
                    double a0 = q0 - x0[t];
                    double a1 = q1 - x1[t];
                    double a2 = q2 - x2[t];
                    double a3 = q3 - x3[t];
                    double a4 = q4 - x4[t];
                    double a5 = q5 - x5[t];
                    double s = a0 * a0 + a1 * a1 + a2 * a2 + a3 * a3 + a4 * a4 + a5 * a5;
                    acc0[t] = s;
                    below += s <= best;
                }
            } else {
                for (i64 t = 0; t < nl; t++) {
                    acc0[t] = 0.0;
                    acc1[t] = 0.0;
                    acc2[t] = 0.0;
                    acc3[t] = 0.0;
                }
                i64 g = 0;
                while (g + 4 <= d) {
                    double q0 = q[g], q1 = q[g + 1], q2 = q[g + 2], q3 = q[g + 3];
                    const double *restrict x0 = xt + g * m + t0,
                                 *restrict x1 = xt + (g + 1) * m + t0;
                    const double *restrict x2 = xt + (g + 2) * m + t0,
                                 *restrict x3 = xt + (g + 3) * m + t0;
                    for (i64 t = 0; t < nl; t++) {
                        double a0 = q0 - x0[t];
                        double a1 = q1 - x1[t];
                        double a2 = q2 - x2[t];
                        double a3 = q3 - x3[t];
                        acc0[t] += a0 * a0;
                        acc1[t] += a1 * a1;
                        acc2[t] += a2 * a2;
                        acc3[t] += a3 * a3;
                    }
                    g += 4;
                }
                for (i64 t = 0; t < nl; t++)
                    acc0[t] = acc0[t] + acc1[t] + acc2[t] + acc3[t];
                while (g < d) {
                    double q0 = q[g];
                    const double *restrict x0 = xt + g * m + t0;
                    for (i64 t = 0; t < nl; t++) {
                        double a0 = q0 - x0[t];
                        acc0[t] += a0 * a0;
                    }
                    g += 1;
                }
                for (i64 t = 0; t < nl; t++)
                    below += acc0[t] <= best;
            }
            if (below == 0)
                continue;
            for (i64 t = 0; t < nl; t++) {
                double s = acc0[t];
                if (s <= best) {
                    i64 j = perm[t0 + t];
                    if ((j - i > theiler || i - j > theiler) && (s < best || j < bj)) {
                        best = s;
                        bj = j;
                    }
                }
            }
        }
        out[i] = bj;
        outd[i] = best;
        prev = bj;
    }
    free(std_); free(dists); free(q); free(acc0); free(acc1); free(acc2); free(acc3);
    return 0;
}

typedef struct { i64 key, index; } keyed;

static int by_key(const void *a, const void *b)
{
    i64 x = ((const keyed *)a)->key, y = ((const keyed *)b)->key;
    return (x > y) - (x < y);
}

/* Runs of constant offset nb[i] - i and the merged diagonal stretches; see
 * _curve_runs_kernel. The caller allocates ra, rl, order, us, ul, ud (n) and ub (n + 1);
 * counts[0] = runs, counts[1] = stretches. Returns 0, or -1. The sort keys are distinct
 * (one run per start), so every sort gives numba's order. */
i64 curve_runs(const i64 *restrict nb, i64 n, i64 horizon, i64 limit, i64 *restrict ra,
               i64 *restrict rl, i64 *restrict order, i64 *restrict ub, i64 *restrict us,
               i64 *restrict ul, i64 *restrict ud, i64 *restrict counts)
{
    i64 nr = 1;
    for (i64 i = 1; i < n; i++)
        if (nb[i] - i != nb[i - 1] - (i - 1))
            nr += 1;
    i64 *rd = malloc(sizeof(i64) * (size_t)nr);
    keyed *ks = malloc(sizeof(keyed) * (size_t)nr);
    if (!rd || !ks) {
        free(rd); free(ks);
        return -1;
    }
    i64 r = 0;
    ra[0] = 0;
    rd[0] = nb[0];
    for (i64 i = 1; i < n; i++) {
        if (nb[i] - i != rd[r]) {
            rl[r] = i - ra[r];
            r += 1;
            ra[r] = i;
            rd[r] = nb[i] - i;
        }
    }
    rl[r] = n - ra[r];
    for (i64 k = 0; k < nr; k++) {
        ks[k].key = (rd[k] + n) * (n + 1) + ra[k];
        ks[k].index = k;
    }
    qsort(ks, (size_t)nr, sizeof(keyed), by_key);
    for (i64 k = 0; k < nr; k++)
        order[k] = ks[k].index;
    i64 nu = 0;
    i64 g = 0;
    while (g < nr) {
        i64 r0 = order[g];
        i64 off = rd[r0];
        i64 u0 = ra[r0];
        i64 u1 = u0 + rl[r0] + horizon;
        i64 g1 = g + 1;
        while (g1 < nr) {
            i64 r1 = order[g1];
            if (rd[r1] != off || ra[r1] > u1)
                break;
            i64 e1 = ra[r1] + rl[r1] + horizon;
            if (e1 > u1)
                u1 = e1;
            g1 += 1;
        }
        i64 cap = off > 0 ? limit - off : limit;
        if (u1 > cap)
            u1 = cap;
        ub[nu] = g;
        us[nu] = u0;
        ul[nu] = u1 - u0;
        ud[nu] = off;
        nu += 1;
        g = g1;
    }
    ub[nu] = nr;
    counts[0] = nr;
    counts[1] = nu;
    free(rd); free(ks);
    return 0;
}

/* Squared distances of stretches u_lo..u_hi-1, back to back in buf; see
 * _curve_d2_kernel. Returns the number written, or -1. */
i64 curve_d2(const double *restrict x, const i64 *restrict us, const i64 *restrict ul,
             const i64 *restrict ud, i64 u_lo, i64 u_hi, i64 dim, i64 delay,
             double *restrict buf)
{
    i64 span = (dim - 1) * delay;
    i64 longest = 0;
    for (i64 u = u_lo; u < u_hi; u++)
        if (ul[u] > longest)
            longest = ul[u];
    double *e = malloc(sizeof(double) * (size_t)(longest + span > 0 ? longest + span : 1));
    if (!e)
        return -1;
    i64 p = 0;
    for (i64 u = u_lo; u < u_hi; u++) {
        i64 u0 = us[u];
        i64 ln = ul[u];
        const double *xa = x + u0;
        const double *xb = x + u0 + ud[u];
        for (i64 v = 0; v < ln + span; v++) {
            double a = xa[v] - xb[v];
            e[v] = a * a;
        }
        double *restrict o = buf + p;
        for (i64 v = 0; v < ln; v++)
            o[v] = e[v];
        for (i64 j = 1; j < dim; j++) {
            const double *restrict ej = e + j * delay;
            for (i64 v = 0; v < ln; v++)
                o[v] += ej[v];
        }
        p += ln;
    }
    free(e);
    return p;
}

/* Add every pair's ln d(k) to total[k] (and 1 to count[k] unless d(k) = 0); see
 * _curve_acc_kernel. Returns 0, or -1. */
i64 curve_acc(double *restrict buf, const i64 *restrict ra, const i64 *restrict rl,
              const i64 *restrict order, const i64 *restrict ub, const i64 *restrict us,
              const i64 *restrict ul, i64 u_lo, i64 u_hi, i64 horizon,
              double *restrict total, i64 *restrict count)
{
    i64 h1 = horizon + 1;
    i64 p = 0;
    for (i64 u = u_lo; u < u_hi; u++) {
        i64 ln = ul[u];
        double *lg = buf + p;
        int zeros = 0;
        for (i64 v = 0; v < ln; v++) {
            if (lg[v] == -INFINITY) {
                zeros = 1;
                break;
            }
        }
        i64 *nz = NULL;
        if (zeros) {
            nz = malloc(sizeof(i64) * (size_t)(ln > 0 ? ln : 1));
            if (!nz)
                return -1;
            for (i64 v = 0; v < ln; v++) {
                if (lg[v] == -INFINITY) {
                    lg[v] = 0.0;
                    nz[v] = 0;
                } else {
                    lg[v] = 0.5 * lg[v];
                    nz[v] = 1;
                }
            }
        } else {
            for (i64 v = 0; v < ln; v++)
                lg[v] = 0.5 * lg[v];
        }
        for (i64 g = ub[u]; g < ub[u + 1]; g++) {
            i64 r = order[g];
            i64 o = ra[r] - us[u];
            i64 rn = rl[r];
            for (i64 t = o; t < o + rn; t++) {
                i64 mm = ln - t;
                if (mm > h1)
                    mm = h1;
                const double *restrict lt = lg + t;
                for (i64 k = 0; k < mm; k++)
                    total[k] += lt[k];
            }
            if (zeros) {
                for (i64 t = o; t < o + rn; t++) {
                    i64 mm = ln - t;
                    if (mm > h1)
                        mm = h1;
                    const i64 *restrict zt = nz + t;
                    for (i64 k = 0; k < mm; k++)
                        count[k] += zt[k];
                }
            } else {
                for (i64 k = 0; k < h1; k++) {
                    i64 c = ln - k - o;
                    if (c > rn)
                        c = rn;
                    if (c <= 0)
                        break;
                    count[k] += c;
                }
            }
        }
        free(nz);
        p += ln;
    }
    return 0;
}
