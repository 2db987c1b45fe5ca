"""Nearest neighbours of delay vectors outside a Theiler window (Theiler 1986).

Both estimators need, for every delay vector, its nearest neighbour among the vectors
more than ``theiler`` samples away in time: false nearest neighbours
(:func:`~.dimension.fnn_dimension`, with the window 0 of Kennel et al. or the mean period)
and Rosenstein's divergence (:func:`~.lyapunov.max_lyapunov`). :func:`theiler_neighbors`
answers that one query exactly with a k-d tree written for it. Its kernels are plain
functions run as their C translation (or compiled by numba where no C compiler is;
:mod:`~.native`), loaded on first use, so importing :mod:`trunkdyn.stability` compiles
and loads nothing.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .embedding import _check_int
from .native import kernel

__all__ = ["theiler_neighbors"]


def _kd_build_kernel(pts, leafsize):
    """Median-split k-d tree over the rows of ``pts`` (m, d).

    Node ``nd`` holds the points ``perm[start[nd]:end[nd]]``; an inner node has children
    ``child[nd]`` and ``child[nd] + 1`` split along ``sdim[nd]``: every point of the first
    has coordinate ≤ ``divlow[nd]`` (its largest), every point of the second ≥
    ``divhigh[nd]`` (its smallest). Leaves (``child == -1``) hold at most ``leafsize``
    points (more only if they are all identical). ``xt`` (d, m) is the coordinates in tree
    order, one contiguous row per dimension.
    """
    m, d = pts.shape
    perm = np.arange(m)
    minleaf = max(1, (leafsize + 1) // 2)
    maxnodes = 2 * (m // minleaf + 1)
    start = np.empty(maxnodes, np.int64)
    end = np.empty(maxnodes, np.int64)
    child = np.full(maxnodes, -1, np.int64)
    sdim = np.zeros(maxnodes, np.int64)
    divlow = np.zeros(maxnodes)
    divhigh = np.zeros(maxnodes)
    keys = np.empty(m)
    lo = np.empty(d)
    hi = np.empty(d)
    stack = np.empty(128, np.int64)
    start[0] = 0
    end[0] = m
    nnodes = 1
    stack[0] = 0
    sp = 1
    while sp > 0:
        sp -= 1
        nd = stack[sp]
        s = start[nd]
        e = end[nd]
        if e - s <= leafsize:
            continue
        # Split the dimension of largest spread, estimated on at most ~256 of the points
        # (the choice only shapes the tree; the search is exact whatever it is). If the
        # sample is degenerate (no spread), look again at all points.
        step = max(1, (e - s) // 256)
        while True:
            for k in range(d):
                lo[k] = pts[perm[s], k]
                hi[k] = lo[k]
            for t in range(s + step, e, step):
                p = perm[t]
                for k in range(d):
                    v = pts[p, k]
                    if v < lo[k]:
                        lo[k] = v
                    elif v > hi[k]:
                        hi[k] = v
            dim = 0
            spread = hi[0] - lo[0]
            for k in range(1, d):
                if hi[k] - lo[k] > spread:
                    spread = hi[k] - lo[k]
                    dim = k
            if spread > 0.0 or step == 1:
                break
            step = 1
        if spread <= 0.0:
            continue  # all points identical: one leaf
        for t in range(s, e):
            keys[t] = pts[perm[t], dim]
        # Quickselect (median of three, Hoare partition): keys[s:mid] <= keys[mid] <=
        # keys[mid+1:e].
        mid = (s + e) // 2
        left = s
        right = e - 1
        while right > left:
            a = keys[left]
            b = keys[(left + right) // 2]
            c = keys[right]
            if a < b:
                pivot = b if b < c else (c if a < c else a)
            else:
                pivot = a if a < c else (c if b < c else b)
            i = left
            j = right
            while i <= j:
                while keys[i] < pivot:
                    i += 1
                while keys[j] > pivot:
                    j -= 1
                if i <= j:
                    tk = keys[i]
                    keys[i] = keys[j]
                    keys[j] = tk
                    tp = perm[i]
                    perm[i] = perm[j]
                    perm[j] = tp
                    i += 1
                    j -= 1
            if mid <= j:
                right = j
            elif mid >= i:
                left = i
            else:
                break
        dl = keys[s]
        for t in range(s + 1, mid):
            if keys[t] > dl:
                dl = keys[t]
        sdim[nd] = dim
        divlow[nd] = dl
        divhigh[nd] = keys[mid]
        c0 = nnodes
        nnodes += 2
        child[nd] = c0
        start[c0] = s
        end[c0] = mid
        start[c0 + 1] = mid
        end[c0 + 1] = e
        stack[sp] = c0
        stack[sp + 1] = c0 + 1
        sp += 2
    xt = np.empty((d, m))
    for t in range(m):
        p = perm[t]
        for k in range(d):
            xt[k, t] = pts[p, k]
    return (perm, xt, start[:nnodes].copy(), end[:nnodes].copy(), child[:nnodes].copy(),
            sdim[:nnodes].copy(), divlow[:nnodes].copy(), divhigh[:nnodes].copy())


def _kd_theiler_nn_kernel(pts, theiler, perm, xt, start, end, child, sdim, divlow, divhigh):
    """Exact nearest neighbour of each row i of ``pts`` among rows j with |i − j| > theiler.

    Returns (index, squared distance). Squared distances are summed in the order of
    scipy's cKDTree (four running sums over the dimensions, then the remainder), so they
    are bit-identical to cKDTree's. Ties go to the smallest index.

    The points are queried in time order, and the search for i starts from the bound
    given by ``neighbour(i − 1) + 1`` — neighbouring trajectories stay neighbours, so that
    is usually the answer or close to it — and then visits every node that could hold a
    closer point (depth first, nearer child first, with the incremental box distance of
    Arya & Mount). The bound only prunes: the result is exact whatever its quality.
    """
    m, d = pts.shape
    out = np.empty(m, np.int64)
    outd = np.empty(m)
    maxst = 128                 # > tree depth + 1 (median splits: depth ≤ log2 m + 1)
    stk = np.empty(maxst, np.int64)
    stb = np.empty(maxst)
    std = np.empty((maxst, d))
    dists = np.empty(d)
    q = np.empty(d)
    maxleaf = 1
    for nd in range(child.size):
        if child[nd] < 0 and end[nd] - start[nd] > maxleaf:
            maxleaf = end[nd] - start[nd]
    acc0 = np.empty(maxleaf)
    acc1 = np.empty(maxleaf)
    acc2 = np.empty(maxleaf)
    acc3 = np.empty(maxleaf)
    slack = 1.0 + 1e-12        # prune only what is farther than the bound beyond rounding
    prev = -1
    for i in range(m):
        for k in range(d):
            q[k] = pts[i, k]
        best = np.inf
        bj = -1
        c = prev + 1
        if prev >= 0 and c < m and (c - i > theiler or i - c > theiler):
            s0 = 0.0
            s1 = 0.0
            s2 = 0.0
            s3 = 0.0
            k = 0
            while k + 4 <= d:
                a0 = q[k] - pts[c, k]
                a1 = q[k + 1] - pts[c, k + 1]
                a2 = q[k + 2] - pts[c, k + 2]
                a3 = q[k + 3] - pts[c, k + 3]
                s0 += a0 * a0
                s1 += a1 * a1
                s2 += a2 * a2
                s3 += a3 * a3
                k += 4
            s = s0 + s1 + s2 + s3
            while k < d:
                a0 = q[k] - pts[c, k]
                s += a0 * a0
                k += 1
            best = s
            bj = c
        for k in range(d):          # the query is one of the points: inside the root box
            std[0, k] = 0.0
        stk[0] = 0
        stb[0] = 0.0
        sp = 1
        while sp > 0:
            sp -= 1
            nd = stk[sp]
            md = stb[sp]
            if md > best * slack:
                continue
            for k in range(d):
                dists[k] = std[sp, k]
            ch = child[nd]
            while ch >= 0:          # descend to the nearer leaf, stacking the far sides
                dim = sdim[nd]
                v = q[dim]
                d1 = v - divlow[nd]
                d2 = v - divhigh[nd]
                if d1 + d2 < 0.0:
                    near = ch
                    far = ch + 1
                    cut = d2 * d2
                else:
                    near = ch + 1
                    far = ch
                    cut = d1 * d1
                mfar = md + cut - dists[dim]
                if mfar <= best * slack:
                    stk[sp] = far
                    stb[sp] = mfar
                    for k in range(d):
                        std[sp, k] = dists[k]
                    std[sp, dim] = cut
                    sp += 1
                nd = near
                ch = child[nd]
            t0 = start[nd]
            nl = end[nd] - t0
            if d == 6:              # the dissertation's dimension: one pass, in registers
                q0 = q[0]
                q1 = q[1]
                q2 = q[2]
                q3 = q[3]
                q4 = q[4]
                q5 = q[5]
                x0 = xt[0, t0:t0 + nl]
                x1 = xt[1, t0:t0 + nl]
                x2 = xt[2, t0:t0 + nl]
                x3 = xt[3, t0:t0 + nl]
                x4 = xt[4, t0:t0 + nl]
                x5 = xt[5, t0:t0 + nl]
                below = 0
                for t in range(nl):
                    a0 = q0 - x0[t]
                    a1 = q1 - x1[t]
                    a2 = q2 - x2[t]
                    a3 = q3 - x3[t]
                    a4 = q4 - x4[t]
                    a5 = q5 - x5[t]
                    s = a0 * a0 + a1 * a1 + a2 * a2 + a3 * a3 + a4 * a4 + a5 * a5
                    acc0[t] = s
                    below += s <= best
            else:
                for t in range(nl):
                    acc0[t] = 0.0
                    acc1[t] = 0.0
                    acc2[t] = 0.0
                    acc3[t] = 0.0
                g = 0
                while g + 4 <= d:
                    q0 = q[g]
                    q1 = q[g + 1]
                    q2 = q[g + 2]
                    q3 = q[g + 3]
                    x0 = xt[g, t0:t0 + nl]
                    x1 = xt[g + 1, t0:t0 + nl]
                    x2 = xt[g + 2, t0:t0 + nl]
                    x3 = xt[g + 3, t0:t0 + nl]
                    for t in range(nl):
                        a0 = q0 - x0[t]
                        a1 = q1 - x1[t]
                        a2 = q2 - x2[t]
                        a3 = q3 - x3[t]
                        acc0[t] += a0 * a0
                        acc1[t] += a1 * a1
                        acc2[t] += a2 * a2
                        acc3[t] += a3 * a3
                    g += 4
                for t in range(nl):
                    acc0[t] = acc0[t] + acc1[t] + acc2[t] + acc3[t]
                while g < d:
                    q0 = q[g]
                    x0 = xt[g, t0:t0 + nl]
                    for t in range(nl):
                        a0 = q0 - x0[t]
                        acc0[t] += a0 * a0
                    g += 1
                below = 0           # vectorised count first: most leaves hold no candidate
                for t in range(nl):
                    below += acc0[t] <= best
            if below == 0:
                continue
            for t in range(nl):
                s = acc0[t]
                if s <= best:
                    j = perm[t0 + t]
                    if (j - i > theiler or i - j > theiler) and (s < best or j < bj):
                        best = s
                        bj = j
        out[i] = bj
        outd[i] = best
        prev = bj
    return out, outd


_kd_build = kernel("kd_build", _kd_build_kernel)
_kd_theiler_nn = kernel("kd_theiler_nn", _kd_theiler_nn_kernel)


def theiler_neighbors(points: np.ndarray, theiler: int, *,
                      leafsize: int = 96) -> tuple[np.ndarray, np.ndarray]:
    """Exact nearest neighbour of every point among points more than ``theiler`` samples away.

    A compiled k-d tree that skips the points inside the window ``|i − j| ≤ theiler``
    while it searches, so that every point needs one query, which starts from the bound
    given by the previous point's neighbour shifted by one sample. Exact ties go to the
    smallest index. Memory is linear in the number of points. ``leafsize`` 96: trunkdyn
    choice, measured on the benchmark series (docs/decisions.md, "k-d tree leaf size").

    Returns
    -------
    index : ndarray of int (M,)
    distance : ndarray (M,)
    """
    pts = np.ascontiguousarray(points, dtype=float)
    if pts.ndim == 1:
        pts = pts[:, None]
    m = pts.shape[0]
    theiler = _check_int(theiler, "Theiler window", 0)
    if m <= 2 * theiler + 1:
        raise InputError(f"{m} delay vectors leave no neighbour outside the Theiler window "
                         f"of {theiler} samples; the series is too short")
    tree = _kd_build(pts, int(leafsize))
    index, d2 = _kd_theiler_nn(pts, theiler, *tree)
    return index.astype(np.intp, copy=False), np.sqrt(d2)
