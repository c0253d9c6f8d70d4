"""Numba kernel for :func:`gavagai.learning.similarity.similarity_tensor`.

For every ordered pair of demonstrations ``(t, k)`` of one framing it sums, over
the moving points ``p`` of ``t``, the squared angle between the heading at ``p``
and the heading at the point of ``k`` nearest to ``p``. The nearest points are
exact. Each demonstration is cut into chunks of consecutive points with
axis-aligned bounding boxes (16 points on the query side, 8 on the searched
side). For a query chunk, an upper bound on every one of its points' nearest
distance (the farthest corner of the chunk's box from the nearest point of the
previous query point, or the best box-to-box far distance for the first chunk)
leaves a short list of candidate chunks of ``k``, sorted by their box-to-box
lower bound. The chunk's points start from the previous chunk's last nearest
point; then every candidate chunk is compared with all 16 query points at once
(8 x 16 distances, no branch, vectorised) until the next chunk's lower bound
exceeds the farthest of the 16 nearest distances so far.

That dense scan replaced (twentieth session) a point-by-point one that tested each
candidate chunk's box against the point and stopped at the point's own bound:
per query point 3 point-box tests and 8 distances (counted), fewer than the dense
scan computes, but a data-dependent branch at each of them, and numba's
negative-index check kept LLVM from vectorising it. Measured on the synthetic experiment-1 data
at N = 200 (``/tmp`` A/B in one process, one thread, same bits): the default
measure 0.91 -> 0.56 s, the paper's 2.28 -> 1.31 s. Chunk sizes 8/16/32 (query)
by 4/8/16 (searched) were measured again: 16/8 and 16/16 the fastest, 16/8 kept.
Earlier, for the point-by-point scan, a branch-free scan per point, a test of the
next point after the previous nearest, capsule (segment plus radius) bounds and
a second level of boxes on the searched side were each slower or no faster.

The kernel reads the coordinates as a tuple of 1-D arrays, one per axis: the
tuple's length is part of its type, so numba compiles one kernel per state
dimension (2 or 4 here) with the loops over axes unrolled, 10-25 % faster than
reading rows of a (M, d) array (same results, bit for bit).

Pairs are spread over threads so that each unordered pair is done by one thread
(both directions together), which makes the result independent of the number of
threads.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

#: Points per chunk on the query and the searched side (see the module docstring).
QUERY_CHUNK = 16
SEARCH_CHUNK = 8


@nb.njit(cache=True)
def _chunk_boxes(points, starts, chunk):
    """Chunks of ``chunk`` consecutive points per demonstration and their boxes."""
    n = len(starts) - 1
    d = points.shape[1]
    first = np.empty(n + 1, np.int64)
    first[0] = 0
    for i in range(n):
        first[i + 1] = first[i] + (starts[i + 1] - starts[i] + chunk - 1) // chunk
    m = first[n]
    lo = np.empty((m, d))
    hi = np.empty((m, d))
    cstart = np.empty(m + 1, np.int64)
    for i in range(n):
        for c in range(first[i + 1] - first[i]):
            a = starts[i] + c * chunk
            b = min(a + chunk, starts[i + 1])
            j = first[i] + c
            cstart[j] = a
            for x in range(d):
                mn = points[a, x]
                mx = mn
                for p in range(a + 1, b):
                    mn = min(mn, points[p, x])
                    mx = max(mx, points[p, x])
                lo[j, x] = mn
                hi[j, x] = mx
    cstart[m] = starts[n]
    return first, cstart, lo, hi


@nb.njit(cache=True, inline="always")
def _chunk_bound(a, prev, b0, b1, P, qlo, qhi, lo, hi, bound):
    """Upper bound on the squared nearest distance of every point in query chunk ``a``."""
    ub = bound
    d = len(P)
    if prev >= 0:
        far = 0.0
        for x in range(d):
            f = max(qhi[a, x] - P[x][prev], P[x][prev] - qlo[a, x])
            far += f * f
        return min(ub, far)
    for b in range(b0, b1):
        far = 0.0
        for x in range(d):
            f = max(qhi[a, x] - lo[b, x], hi[b, x] - qlo[a, x])
            far += f * f
        ub = min(ub, far)
    return ub


@nb.njit(cache=True, inline="always")
def _candidates(a, b0, b1, ub, qlo, qhi, lo, hi, order, lower, d):
    """Chunks of ``k`` whose box may hold a point within ``ub``, sorted by lower bound."""
    nc = 0
    for b in range(b0, b1):
        low = 0.0
        for x in range(d):
            g = max(lo[b, x] - qhi[a, x], qlo[a, x] - hi[b, x], 0.0)
            low += g * g
        if low <= ub:
            j = nc
            while j > 0 and lower[j - 1] > low:
                lower[j] = lower[j - 1]
                order[j] = order[j - 1]
                j -= 1
            lower[j] = low
            order[j] = b
            nc += 1
    return nc


@nb.njit(cache=True, inline="always")
def _scan_chunk(P, p0, m, q0, q1, best, idx):
    """Update the nearest point so far (``best``: squared distance, ``idx``: index) of
    each query point ``p0 .. p0 + m - 1`` with the points ``q0 .. q1 - 1``.

    Every pair is compared, without a branch: of several points at exactly the same
    distance the earliest is kept (a brute-force ``argmin``, whatever the order in
    which chunks are scanned; scipy's k-d tree gives no such guarantee, so the
    reference may take another one on constructed data with exact ties). Unsigned
    indices let numba drop its negative-index wraparound, and LLVM then vectorises
    the loop over the query points.
    """
    for q in range(q0, q1):
        for i in range(m):
            j = nb.uint64(p0 + i)
            u = nb.uint64(i)
            d2 = 0.0
            for x in range(len(P)):
                diff = P[x][j] - P[x][q]
                d2 += diff * diff
            bi = best[u]
            ii = idx[u]
            take = (d2 < bi) | ((d2 == bi) & ((ii < 0) | (q < ii)))
            best[u] = d2 if take else bi
            idx[u] = q if take else ii


@nb.njit(cache=True, inline="always")
def _worst(best, m):
    w = best[0]
    for i in range(1, m):
        w = max(w, best[i])
    return w


@nb.njit(cache=True, inline="always")
def _chunk_nearest(a, prev, k, P, query, search, bound, work):
    """Nearest point of ``k`` within ``bound`` of each point of query chunk ``a``: its
    squared distance in ``best[:m]`` and index in ``idx[:m]`` (-1: none), with
    ``work = (order, lower, best, idx)``; returns ``m``."""
    _, qcstart, qlo, qhi = query
    first, cstart, lo, hi = search
    order, lower, best, idx = work
    ub = _chunk_bound(a, prev, first[k], first[k + 1], P, qlo, qhi, lo, hi, bound)
    nc = _candidates(a, first[k], first[k + 1], ub, qlo, qhi, lo, hi, order, lower, len(P))
    p0 = qcstart[a]
    m = qcstart[a + 1] - p0
    for i in range(m):
        best[i] = ub
        idx[i] = -1
    if prev >= 0:  # a tight start: the previous chunk's last nearest point
        _scan_chunk(P, p0, m, prev, prev + 1, best, idx)
    worst = _worst(best, m)
    for c in range(nc):
        if lower[c] > worst:  # sorted: no later chunk can hold a nearer point either
            break
        b = order[c]
        _scan_chunk(P, p0, m, cstart[b], cstart[b + 1], best, idx)
        worst = _worst(best, m)
    return m


@nb.njit(cache=True, inline="always")
def _one_way(t, k, P, heading, query, search, gap, chance, work, stop):
    """Sum of squared angles over the points of ``t`` against their nearest points in ``k``.

    Returns early, with a partial sum above ``stop``, once the sum exceeds ``stop``:
    the terms are non-negative, so the full sum would be larger still.
    """
    qfirst, qcstart = query[0], query[1]
    best, idx = work[2], work[3]
    bound = (gap * (1.0 + 1e-9)) ** 2 if gap > 0 else np.inf
    total = 0.0
    prev = -1
    for a in range(qfirst[t], qfirst[t + 1]):
        if total > stop:
            return total
        m = _chunk_nearest(a, prev, k, P, query, search, bound, work)
        p0 = qcstart[a]
        for i in range(m):
            j = idx[i]
            # max_gap: the 1e-9 slack above only widens the search; the test is exact.
            if j < 0 or (gap > 0 and math.sqrt(best[i]) > gap):
                total += chance
            else:
                angle = abs(heading[p0 + i] - heading[j])
                if angle > math.pi:
                    angle = 2.0 * math.pi - angle
                total += angle * angle
        prev = idx[m - 1]
    return total


@nb.njit(cache=True)
def _demo_boxes(first, lo, hi):
    """Bounding box of each demonstration from its chunk boxes (empty: an inverted box)."""
    n = len(first) - 1
    dlo = np.full((n, lo.shape[1]), np.inf)
    dhi = np.full((n, lo.shape[1]), -np.inf)
    for i in range(n):
        for c in range(first[i], first[i + 1]):
            for x in range(lo.shape[1]):
                dlo[i, x] = min(dlo[i, x], lo[c, x])
                dhi[i, x] = max(dhi[i, x], hi[c, x])
    return dlo, dhi


@nb.njit(cache=True, inline="always")
def _box_gap2(lo, hi, t, k):
    low = 0.0
    for x in range(lo.shape[1]):
        g = max(lo[k, x] - hi[t, x], lo[t, x] - hi[k, x], 0.0)
        low += g * g
    return low


@nb.njit(cache=True, parallel=True)
def _directed_kernel(points, P, heading, starts, gap, chance, out, use_min):
    n = len(starts) - 1
    query = _chunk_boxes(points, starts, QUERY_CHUNK)
    search = _chunk_boxes(points, starts, SEARCH_CHUNK)
    width = 1
    for i in range(n):
        width = max(width, search[0][i + 1] - search[0][i])
    lo, hi = _demo_boxes(search[0], search[2], search[3])
    gap2 = (gap * (1.0 + 1e-9)) ** 2 if gap > 0 else np.inf
    # Row t does the pairs (t, t + j mod n), j = 1..n/2: each unordered pair once,
    # the same amount of work in every row.
    for t in nb.prange(n):
        order = np.empty(width, np.int64)
        lower = np.empty(width)
        best = np.empty(QUERY_CHUNK)
        idx = np.empty(QUERY_CHUNK, np.int64)
        work = (order, lower, best, idx)
        out[t, t] = 0.0
        for j in range(1, n // 2 + 1):
            if 2 * j == n and t >= j:
                continue
            k = (t + j) % n
            nt = starts[t + 1] - starts[t]
            nk = starts[k + 1] - starts[k]
            # No point of one within max_gap of the other: every point is unexplained.
            if nt == 0 or nk == 0 or _box_gap2(lo, hi, t, k) > gap2:
                out[t, k] = chance
                out[k, t] = chance
                continue
            s = _one_way(t, k, P, heading, query, search, gap, chance, work, np.inf)
            out[t, k] = s / nt
            # With min symmetrisation D_{k;t} only matters if it is below D_{t;k}.
            stop = out[t, k] * nk if use_min else np.inf
            s = _one_way(k, t, P, heading, query, search, gap, chance, work, stop)
            out[k, t] = s / nk


def directed_sums(
    points: np.ndarray,
    heading: np.ndarray,
    starts: np.ndarray,
    gap: float,
    chance: float,
    out: np.ndarray,
    workers: int = -1,
    use_min: bool = False,
) -> None:
    """Fill ``out[t, k]`` with the directed distance ``D_{t;k}`` of one framing.

    ``points`` (M, d) and ``heading`` (M,) hold the moving points of all
    demonstrations one after the other, demonstration ``n`` at rows
    ``starts[n]:starts[n + 1]``; ``gap <= 0`` means no ``max_gap``; ``chance`` is
    the score of an unexplained point or an empty demonstration. With ``use_min``
    (the result will be symmetrised with ``min``), ``D_{k;t}`` for ``k > t`` in the
    kernel's pair order is computed only as far as needed to show that it exceeds
    ``D_{t;k}``: ``out`` then holds a partial value above ``D_{t;k}`` there, and
    ``min(out, out.T)`` is exact.
    """
    limit = nb.config.NUMBA_NUM_THREADS
    threads = limit if workers is None or workers < 1 else min(int(workers), limit)
    before = nb.get_num_threads()
    nb.set_num_threads(threads)
    # Rows are handed out a few at a time rather than split in equal halves up front,
    # so that a thread slowed by other jobs on the machine does not hold up the rest.
    chunksize = nb.set_parallel_chunksize(4)
    try:
        P = tuple(np.ascontiguousarray(points[:, x]) for x in range(points.shape[1]))
        _directed_kernel(points, P, heading, starts, float(gap), float(chance), out, bool(use_min))
    finally:
        nb.set_parallel_chunksize(chunksize)
        nb.set_num_threads(before)


@nb.njit(cache=True)
def _symmetrize_kernel(out, use_max):
    n = out.shape[0]
    for i in range(n):
        out[i, i] = 0.0
        for j in range(i + 1, n):
            a = out[i, j]
            b = out[j, i]
            v = max(a, b) if use_max else min(a, b)
            out[i, j] = v
            out[j, i] = v


def symmetrize_inplace(out: np.ndarray, use_max: bool) -> None:
    """``out <- max(out, out.T)`` (or ``min``) with a zero diagonal, without a copy."""
    _symmetrize_kernel(out, bool(use_max))
