"""Numba kernels for one step of Algorithm 1 (:class:`~gavagai.learning.grouping.PaperGrouping`).

A step costs ``G N^2`` for ``G`` candidate groups and ``N`` demonstrations
(``G = N``): the joint membership ``max_m m[m, t] m[m, k]`` and, above all, the
multiplicative update ``sum_k log(1 + m[m, k] (xi[t, k] - 1))``. The reference
(numpy) evaluates the latter as ``G N^2`` ``logaddexp`` calls; here the terms are
multiplied in blocks of :data:`BLOCK`, and the blocks into a running product whose
logarithm is taken only when it leaves ``[1e-30, 1e30]``. This is
safe because every term lies in ``[1/e, xi]`` (``xi = exp(gamma / omega_bar - 1)``
with ``gamma >= 0``): a block of 32 terms cannot underflow, and it cannot overflow
as long as ``log xi <= LOG_XI_DIRECT`` (``32 * 20 < 709``). Pairs with a larger
``log xi`` (near-identical demonstrations) are summed in log space, one by one,
exactly as in the reference. The two evaluations differ by rounding only.

The kernels run on one thread: at N = 1000 a step takes about half a second of CPU
(0.12 ns per joint term, 0.43 ns per update term against 17 ns for numpy's
``logaddexp``, measured with ``time.process_time`` at N = 200), and on this shared
2-core machine numba's parallel loops ran up to 30x slower in wall time than
one thread whenever the other core was busy.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

#: Terms multiplied before one logarithm is taken (see the module docstring).
BLOCK = 32
#: Above this ``log xi`` a term is added in log space instead (32 * 20 < 709).
LOG_XI_DIRECT = 20.0
#: A running product of blocks is turned into a logarithm once it leaves
#: ``[1/FLUSH, FLUSH]``; with a block in ``[e^-32, e^640]`` it stays finite.
FLUSH = 1e30
#: Rows of ``t`` handled together, so that each group's row is read once per tile.
TILE = 8


@nb.njit(cache=True)
def joint_membership(m: np.ndarray) -> np.ndarray:
    """``joint[t, k] = max_g m[g, t] m[g, k]`` with a zero diagonal."""
    g_count, n = m.shape
    joint = np.zeros((n, n))
    for tile in range((n + TILE - 1) // TILE):
        t0 = tile * TILE
        t1 = min(t0 + TILE, n)
        for g in range(g_count):
            row = m[g]
            for t in range(t0, t1):
                a = row[t]
                out = joint[t]
                for k in range(n):
                    out[k] = max(out[k], a * row[k])
    for t in range(n):
        joint[t, t] = 0.0
    return joint


@nb.njit(cache=True, inline="always")
def _logaddexp(a, b):
    hi = max(a, b)
    return hi + math.log1p(math.exp(-abs(a - b)))


@nb.njit(cache=True, fastmath={"reassoc", "contract"})
def log_factor(m, log_m, log_1m, expm1_xi, big_ptr, big_k, big_log_xi):
    """``factor[g, t] = sum_{k != t} log(1 + m[g, k] (xi[t, k] - 1))``.

    ``expm1_xi[t, k] = xi - 1`` where ``log xi <= LOG_XI_DIRECT`` and ``k != t``, else
    0 (a factor of 1). The other pairs are listed per ``t`` in CSR form (``big_ptr``,
    ``big_k``, ``big_log_xi``) and added as ``logaddexp(log(1 - m), log m + log xi)``.
    """
    g_count, n = m.shape
    factor = np.empty((g_count, n))
    for tile in range((n + TILE - 1) // TILE):
        t0 = tile * TILE
        t1 = min(t0 + TILE, n)
        for g in range(g_count):
            row = m[g]
            for t in range(t0, t1):
                e = expm1_xi[t]
                acc = 0.0
                run = 1.0
                for base in range(0, n - n % BLOCK, BLOCK):
                    # Four independent products break the multiply latency chain.
                    p0 = 1.0
                    p1 = 1.0
                    p2 = 1.0
                    p3 = 1.0
                    for j in range(base, base + BLOCK, 4):
                        p0 *= 1.0 + row[j] * e[j]
                        p1 *= 1.0 + row[j + 1] * e[j + 1]
                        p2 *= 1.0 + row[j + 2] * e[j + 2]
                        p3 *= 1.0 + row[j + 3] * e[j + 3]
                    run *= (p0 * p1) * (p2 * p3)
                    if run > FLUSH or run < 1.0 / FLUSH:
                        acc += math.log(run)
                        run = 1.0
                for k in range(n - n % BLOCK, n):
                    run *= 1.0 + row[k] * e[k]
                acc += math.log(run)
                for j in range(big_ptr[t], big_ptr[t + 1]):
                    k = big_k[j]
                    acc += _logaddexp(log_1m[g, k], log_m[g, k] + big_log_xi[j])
                factor[g, t] = acc
    return factor


def split_log_xi(log_xi: np.ndarray):
    """``expm1`` of the moderate ``log xi`` and the CSR list of the large ones (see above)."""
    n = log_xi.shape[0]
    off = ~np.eye(n, dtype=bool)
    big = (log_xi > LOG_XI_DIRECT) & off
    expm1_xi = np.where(off & ~big, np.expm1(np.minimum(log_xi, LOG_XI_DIRECT)), 0.0)
    rows, cols = np.nonzero(big)
    ptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=n))]).astype(np.int64)
    return expm1_xi, ptr, cols.astype(np.int64), np.ascontiguousarray(log_xi[rows, cols])
