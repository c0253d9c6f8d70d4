"""Dynamic time warping between two sequences of feature vectors.

The paper compares speech waves (and, in experiment 2, gestures) by their DTW
distance to a few prototype sequences. The distance here is the classic
symmetric DTW: Euclidean local cost, steps (1, 1), (0, 1) and (1, 0) with unit
weight, the path from the first to the last frame of both sequences, and the
accumulated cost divided by the number of cells on the optimal path, so that
long and short utterances give distances on the same scale (the cost per
aligned frame pair).

Ties between steps are broken in the order diagonal, (0, 1), (1, 0), as
``librosa.sequence.dtw`` does, so the optimal path and hence its length are the
same as librosa's; the numba loop keeps only two rows of the accumulated cost and
is several times faster than librosa (no cost matrix, no backtracking).
"""

from __future__ import annotations

import threading
from collections.abc import Sequence

import numpy as np
from numba import njit, prange

__all__ = ["dtw_distance", "pairwise_dtw"]

_PARALLEL = threading.Lock()


@njit(cache=True, fastmath=False)
def _dtw(a: np.ndarray, b: np.ndarray) -> float:
    n, m = a.shape[0], b.shape[0]
    d = a.shape[1]
    inf = np.inf
    prev_cost = np.full(m, inf)
    prev_len = np.zeros(m, np.int64)
    cur_cost = np.full(m, inf)
    cur_len = np.zeros(m, np.int64)
    for i in range(n):
        for j in range(m):
            s = 0.0
            for k in range(d):
                diff = a[i, k] - b[j, k]
                s += diff * diff
            c = np.sqrt(s)
            if i == 0 and j == 0:
                cur_cost[0] = c
                cur_len[0] = 1
                continue
            # candidates in librosa's order; strict < keeps the first of equals
            best = inf
            blen = 0
            if i > 0 and j > 0:
                v = c + prev_cost[j - 1]
                if v < best:
                    best = v
                    blen = prev_len[j - 1]
            if j > 0:
                v = c + cur_cost[j - 1]
                if v < best:
                    best = v
                    blen = cur_len[j - 1]
            if i > 0:
                v = c + prev_cost[j]
                if v < best:
                    best = v
                    blen = prev_len[j]
            cur_cost[j] = best
            cur_len[j] = blen + 1
        for j in range(m):
            prev_cost[j] = cur_cost[j]
            prev_len[j] = cur_len[j]
    return prev_cost[m - 1] / prev_len[m - 1]


@njit(cache=True, parallel=True)
def _pairs(
    a_data: np.ndarray,
    a_off: np.ndarray,
    b_data: np.ndarray,
    b_off: np.ndarray,
    pairs: np.ndarray,
) -> np.ndarray:
    """DTW of each (i, j) in ``pairs``, across threads: every pair is computed alone,
    so the values do not depend on the number of threads or their schedule."""
    out = np.empty(pairs.shape[0])
    for p in prange(pairs.shape[0]):
        i, j = pairs[p, 0], pairs[p, 1]
        out[p] = _dtw(a_data[a_off[i] : a_off[i + 1]], b_data[b_off[j] : b_off[j + 1]])
    return out


def _pairwise(a_data, a_off, b_data, b_off, symmetric: bool) -> np.ndarray:
    """All pairs (the upper triangle when ``symmetric``), on ``worker_count()`` threads.

    Pairs are listed flat (not row by row) so that threads get equal shares of the
    triangle. Exactly the values of the serial loop (``tests/test_dtw.py``); at
    N = 1000 utterances (500k pairs) the serial loop took 56 s here."""
    import numba

    from gavagai.parallel import worker_count

    na, nb = a_off.size - 1, b_off.size - 1
    i, j = np.triu_indices(na, 1) if symmetric else np.indices((na, nb)).reshape(2, -1)
    pairs = np.ascontiguousarray(np.stack([i, j], axis=1), dtype=np.int64)
    out = np.zeros((na, nb))
    if len(pairs) == 0:
        return out
    # One parallel kernel at a time: numba's workqueue threading layer (its
    # fallback where neither OpenMP nor TBB is found; this machine uses OpenMP)
    # aborts the process when two threads launch one at once (the studio's jobs).
    with _PARALLEL:
        threads = numba.get_num_threads()
        numba.set_num_threads(max(1, min(worker_count(), numba.config.NUMBA_NUM_THREADS)))
        try:
            values = _pairs(a_data, a_off, b_data, b_off, pairs)
        finally:
            numba.set_num_threads(threads)
    out[pairs[:, 0], pairs[:, 1]] = values
    if symmetric:
        out[pairs[:, 1], pairs[:, 0]] = values
    return out


def _as_sequence(x, name: str = "sequence") -> np.ndarray:
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[0] == 0 or arr.shape[1] == 0:
        raise ValueError(f"{name} must be a non-empty (T, d) array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return np.ascontiguousarray(arr)


def dtw_distance(a: np.ndarray, b: np.ndarray) -> float:
    """DTW distance between two sequences, normalised by the optimal path's length.

    Parameters
    ----------
    a, b : numpy.ndarray
        Sequences of shape (Ta, d) and (Tb, d) (a 1-D array is a sequence of
        scalars). Frames are compared by Euclidean distance.

    Returns
    -------
    float
        Accumulated cost of the optimal alignment divided by the number of
        aligned frame pairs on it (``len(path)`` in librosa's terms), in the units
        of the features.
    """
    a = _as_sequence(a, "a")
    b = _as_sequence(b, "b")
    if a.shape[1] != b.shape[1]:
        raise ValueError(f"feature dimensions differ: {a.shape[1]} vs {b.shape[1]}")
    return float(_dtw(a, b))


def _pack(seqs: Sequence[np.ndarray], name: str) -> tuple[np.ndarray, np.ndarray, int]:
    arrays = [_as_sequence(s, f"{name}[{i}]") for i, s in enumerate(seqs)]
    if not arrays:
        return np.zeros((0, 1)), np.zeros(1, np.int64), -1
    dims = {s.shape[1] for s in arrays}
    if len(dims) != 1:
        raise ValueError(f"{name}: sequences have different feature dimensions {sorted(dims)}")
    offsets = np.zeros(len(arrays) + 1, np.int64)
    offsets[1:] = np.cumsum([s.shape[0] for s in arrays])
    return np.concatenate(arrays), offsets, dims.pop()


def pairwise_dtw(A: Sequence[np.ndarray], B: Sequence[np.ndarray] | None = None) -> np.ndarray:
    """Matrix of :func:`dtw_distance` between every sequence of ``A`` and of ``B``.

    Parameters
    ----------
    A : list of numpy.ndarray
        Sequences (T_i, d), lengths may differ.
    B : list of numpy.ndarray, optional
        Second list; if omitted, the symmetric matrix of ``A`` against itself
        (each pair computed once, zero diagonal).

    Returns
    -------
    numpy.ndarray
        Shape (len(A), len(B)).
    """
    a_data, a_off, da = _pack(A, "A")
    if B is None:
        return _pairwise(a_data, a_off, a_data, a_off, True)
    b_data, b_off, db = _pack(B, "B")
    if da >= 0 and db >= 0 and da != db:
        raise ValueError(f"feature dimensions differ: {da} vs {db}")
    return _pairwise(a_data, a_off, b_data, b_off, False)
