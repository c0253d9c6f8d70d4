"""Policy similarity between demonstrations (Cederborg & Oudeyer 2013, appendix VI-A).

Two demonstrations are instances of the same policy when, wherever their states come
close in some framing, the hand moves in the same direction. The paper measures this
as a directed distance: for every point of demonstration ``t`` take the point of
demonstration ``k`` nearest in state space and square the angle between their
velocities; ``D_{t;k}`` is the mean of these squared angles (in rad^2, so the measure
ranges over ``[0, pi^2]`` and two unrelated policies score about ``pi^2 / 3``, the
mean squared difference of two independent uniform directions). The paper then
symmetrises with ``min(D_{t;k}, D_{k;t})``; ``max`` is offered too because it is
what makes short demonstrations (a push, a reach) stop looking like any
demonstration that contains a segment in the same direction (see
``docs/grouping.md`` and ``/work/shared/notes/reference.md``).

Points whose speed is below ``min_speed`` have no direction. They are removed from
both sides before matching: they neither contribute a term to the mean over the
points of ``t`` nor can they be the nearest point of ``k``. Resting phases (every
demonstration starts and ends at rest near the same place) would otherwise be
matched to each other with arbitrary angles and add noise that has nothing to do
with the policy. A demonstration with no moving point at all carries no
directional information; its distance to anything is the chance level
``pi^2 / 3``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial import cKDTree

from gavagai.errors import bad_argument

__all__ = [
    "CHANCE_LEVEL",
    "Similarity",
    "directed_distance",
    "similarity_tensor",
    "similarity_tensor_reference",
]

#: Mean squared angle between two independent uniformly random directions, in rad^2.
CHANCE_LEVEL = float(np.pi**2 / 3.0)

#: Default speed (paper units per second) below which a velocity has no direction.
#: Demonstrated speeds are 0.5-2 units/s, so this removes only rest and the slowest
#: part of starting and stopping. At 20 Hz, position noise of 0.002 units already gives
#: finite-difference velocities of about 0.04 units/s in random directions, and one
#: such noisy end point of a demonstration can become the nearest point for the whole
#: overshoot of another. Tasks recovered by Algorithm 1 on synthetic experiment 2
#: (docs/grouping.md): 1.3 of 7 at 0.02, 2.2 at 0.05, 3.2 at 0.1, 2.9 at 0.2.
DEFAULT_MIN_SPEED = 0.1

#: How a distance tensor may be stored.
DTYPES = ("float64", "float32")


def _as_demo(states: np.ndarray, velocities: np.ndarray, field: str) -> tuple[np.ndarray, ...]:
    """Check one demonstration's arrays and return them as float arrays."""
    s = np.asarray(states, dtype=float)
    v = np.asarray(velocities, dtype=float)
    if s.ndim != 2 or s.shape[0] == 0:
        raise bad_argument(field, f"states must be a non-empty (T, d) array, got {s.shape}")
    if v.ndim != 2 or v.shape != (s.shape[0], 2):
        raise bad_argument(
            field, f"velocities must be ({s.shape[0]}, 2) to match states, got {v.shape}"
        )
    if not (np.all(np.isfinite(s)) and np.all(np.isfinite(v))):
        raise bad_argument(field, "states and velocities must be finite")
    return s, v


def _check_options(min_speed: float, max_gap: float | None) -> None:
    if not (np.isfinite(min_speed) and min_speed > 0):
        raise bad_argument("min_speed", f"must be a positive number, got {min_speed}")
    if max_gap is not None and not (np.isfinite(max_gap) and max_gap > 0):
        raise bad_argument("max_gap", f"must be None or a positive number, got {max_gap}")


def _moving(s: np.ndarray, v: np.ndarray, min_speed: float) -> tuple[np.ndarray, np.ndarray]:
    speed = np.hypot(v[:, 0], v[:, 1])
    keep = speed >= min_speed
    return s[keep], v[keep] / speed[keep, None]


def _angles(u: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Unsigned angle in [0, pi] between unit vectors, row by row.

    ``arctan2(|cross|, dot)`` stays accurate near 0 and pi where ``arccos`` loses
    half of the digits.
    """
    cross = u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0]
    dot = u[:, 0] * w[:, 0] + u[:, 1] * w[:, 1]
    return np.arctan2(np.abs(cross), dot)


def _squared_angles(
    p_query: np.ndarray,
    u_query: np.ndarray,
    tree: cKDTree,
    u_tree: np.ndarray,
    max_gap: float | None,
    workers: int = 1,
) -> np.ndarray:
    """delta_p^2 for each query point against its nearest tree point."""
    dist, idx = tree.query(p_query, workers=workers)
    delta2 = _angles(u_query, u_tree[idx]) ** 2
    if max_gap is not None:
        delta2 = np.where(dist > max_gap, CHANCE_LEVEL, delta2)
    return delta2


def directed_distance(
    states_t: np.ndarray,
    vel_t: np.ndarray,
    states_k: np.ndarray,
    vel_k: np.ndarray,
    *,
    min_speed: float = DEFAULT_MIN_SPEED,
    max_gap: float | None = None,
) -> float:
    """Directed policy distance ``D_{t;k}`` of the paper's appendix VI-A.

    Parameters
    ----------
    states_t, states_k : ndarray of shape (T_t, d) and (T_k, d)
        States of the two demonstrations in one framing (the hand position, or a
        concatenation such as robot+object frames).
    vel_t, vel_k : ndarray of shape (T_t, 2) and (T_k, 2)
        Hand velocities seen in the same framing.
    min_speed : float
        Speed under which a velocity is treated as having no direction (see the
        module docstring for why such points are dropped on both sides).
    max_gap : float or None
        Not in the paper (``None``, the default, is the paper's measure). When
        set, a point of ``t`` whose nearest point of ``k`` is farther than
        ``max_gap`` (state units) counts as unexplained and scores the chance
        level ``pi^2 / 3`` instead of the angle to a far-away point.

    Returns
    -------
    float
        Mean over the moving points ``p`` of ``t`` of ``delta_p^2``, where
        ``delta_p`` in ``[0, pi]`` is the angle between the velocity at ``p`` and
        the velocity at the moving point of ``k`` nearest to ``p``. The chance level
        ``pi^2 / 3`` when either demonstration has no moving point.
    """
    s_t, v_t = _as_demo(states_t, vel_t, "states_t")
    s_k, v_k = _as_demo(states_k, vel_k, "states_k")
    if s_t.shape[1] != s_k.shape[1]:
        raise bad_argument(
            "states_k", f"dimension {s_k.shape[1]} differs from states_t {s_t.shape[1]}"
        )
    _check_options(min_speed, max_gap)
    p_t, u_t = _moving(s_t, v_t, min_speed)
    p_k, u_k = _moving(s_k, v_k, min_speed)
    if len(p_t) == 0 or len(p_k) == 0:
        return CHANCE_LEVEL
    return float(np.mean(_squared_angles(p_t, u_t, cKDTree(p_k), u_k, max_gap)))


def _check_tensor_args(states, velocities, symmetrize, min_speed, max_gap) -> int:
    """Validate the arguments of the tensor functions; return the number of demonstrations."""
    if symmetrize not in ("min", "max"):
        raise bad_argument("symmetrize", f"must be 'min' or 'max', got {symmetrize!r}")
    _check_options(min_speed, max_gap)
    if len(states) == 0 or len(states) != len(velocities):
        raise bad_argument("states", "need one list of demonstrations per framing")
    n_demos = len(states[0])
    if n_demos == 0:
        raise bad_argument("states", "no demonstrations")
    return n_demos


def _framing_points(states, velocities, f: int, n_demos: int, min_speed: float):
    """Moving points and unit velocities of every demonstration in framing ``f``."""
    if len(states[f]) != n_demos or len(velocities[f]) != n_demos:
        raise bad_argument(f"states[{f}]", f"expected {n_demos} demonstrations")
    points, units = [], []
    for n in range(n_demos):
        s, v = _as_demo(states[f][n], velocities[f][n], f"states[{f}][{n}]")
        if n > 0 and s.shape[1] != points[0].shape[1]:
            raise bad_argument(f"states[{f}][{n}]", "state dimension differs in framing")
        p, u = _moving(s, v, min_speed)
        points.append(p)
        units.append(u)
    return points, units


def similarity_tensor(
    states: Sequence[Sequence[np.ndarray]],
    velocities: Sequence[Sequence[np.ndarray]],
    symmetrize: str = "min",
    *,
    min_speed: float = DEFAULT_MIN_SPEED,
    max_gap: float | None = None,
    workers: int = -1,
    dtype: str = "float64",
) -> np.ndarray:
    """Distance tensor ``Delta[f, t, k]`` between all pairs of demonstrations.

    Parameters
    ----------
    states : sequence of F sequences of N arrays (T_n, d_f)
        ``states[f][n]``: hand state of demonstration ``n`` seen in framing ``f``.
    velocities : sequence of F sequences of N arrays (T_n, 2)
        ``velocities[f][n]``: hand velocity in framing ``f`` (framings may rotate).
    symmetrize : {"min", "max"}
        ``"min"`` is the paper's ``min(D_{t;k}, D_{k;t})``: two demonstrations are
        close when either one is explained by the other, which lets a short
        demonstration match any longer one containing a similar segment.
        ``"max"`` requires both directions to agree (better on experiment-2-like
        data, see ``docs/grouping.md``).
    min_speed, max_gap : float
        See :func:`directed_distance`.
    workers : int
        Threads (-1 = all cores numba may use). The result does not depend on it:
        every pair is computed by one thread.
    dtype : {"float64", "float32"}
        How the tensor is stored. Each framing is computed in float64 either way;
        ``"float32"`` rounds the stored values (relative error below 6e-8) and halves
        the tensor (``4 F N^2`` bytes: 470 MB for F = 5 at N = 5000).

    Returns
    -------
    ndarray of shape (F, N, N)
        Symmetric in the last two axes, zero on the diagonal, values in
        ``[0, pi^2]``.

    Notes
    -----
    Exact nearest points, found by a numba kernel (:mod:`._nearest`) instead of
    one scipy k-d tree per demonstration: both demonstrations are cut into chunks
    of consecutive points with bounding boxes, and a point of ``t`` is compared
    only with the chunks of ``k`` that box bounds cannot rule out, starting from
    the nearest point of the previous point of ``t`` (trajectories are smooth, so
    it is usually still the nearest or close to it). Angles come from the
    difference of precomputed velocity headings. The result equals
    :func:`similarity_tensor_reference` to within 1e-12 rad^2 (tested); it is
    built in place, so the only ``(F, N, N)`` array is the one returned
    (float64: ``8 F N^2`` bytes, 600 MB for F = 3 at N = 5000).
    """
    from gavagai.learning._nearest import directed_sums, symmetrize_inplace

    n_demos = _check_tensor_args(states, velocities, symmetrize, min_speed, max_gap)
    if dtype not in DTYPES:
        raise bad_argument("dtype", f"must be one of {DTYPES}, got {dtype!r}")
    delta = np.empty((len(states), n_demos, n_demos), dtype)
    # float32: each framing in float64 here, then rounded once into the tensor.
    buf = np.empty((n_demos, n_demos)) if dtype != "float64" else None
    for f in range(len(states)):
        points, units = _framing_points(states, velocities, f, n_demos, min_speed)
        counts = np.array([len(p) for p in points], dtype=np.int64)
        starts = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        dim = points[0].shape[1]
        all_p = np.ascontiguousarray(np.concatenate(points)).reshape(-1, dim)
        all_u = np.concatenate(units).reshape(-1, 2)
        heading = np.arctan2(all_u[:, 1], all_u[:, 0])
        gap = -1.0 if max_gap is None else float(max_gap)
        use_min = symmetrize == "min"
        out = delta[f] if buf is None else buf
        directed_sums(all_p, heading, starts, gap, CHANCE_LEVEL, out, workers, use_min)
        symmetrize_inplace(out, symmetrize == "max")
        if buf is not None:
            delta[f] = buf
    return delta


def similarity_tensor_reference(
    states: Sequence[Sequence[np.ndarray]],
    velocities: Sequence[Sequence[np.ndarray]],
    symmetrize: str = "min",
    *,
    min_speed: float = DEFAULT_MIN_SPEED,
    max_gap: float | None = None,
    workers: int = -1,
) -> np.ndarray:
    """Reference implementation of :func:`similarity_tensor` with scipy's k-d trees.

    The implementation used until the numba kernel replaced it; kept as the exact
    reference that tests and ``benchmarks/bench_scale.py`` compare against. Same
    parameters and result as :func:`similarity_tensor`, ``O(F N^2 T log T)``
    with one k-d tree query of all points per demonstration.

    Notes
    -----
    For each framing and each demonstration ``k`` one k-d tree is built and the
    moving points of all demonstrations are queried against it in a single call,
    so the cost is ``F N`` tree queries of ``sum_n T_n`` points each
    (``F N^2 T log T`` operations) with no Python loop over pairs.
    """
    n_demos = _check_tensor_args(states, velocities, symmetrize, min_speed, max_gap)
    n_framings = len(states)
    directed = np.empty((n_framings, n_demos, n_demos))
    for f in range(n_framings):
        points, units = _framing_points(states, velocities, f, n_demos, min_speed)
        counts = np.array([len(p) for p in points])
        owner = np.repeat(np.arange(n_demos), counts)
        all_p = np.concatenate(points)
        all_u = np.concatenate(units)
        column = np.full(n_demos, CHANCE_LEVEL)
        for k in range(n_demos):
            column[:] = CHANCE_LEVEL
            if counts[k] > 0 and len(all_p) > 0:
                tree = cKDTree(points[k])
                delta2 = _squared_angles(all_p, all_u, tree, units[k], max_gap, workers)
                sums = np.bincount(owner, weights=delta2, minlength=n_demos)
                moving = counts > 0
                column[moving] = sums[moving] / counts[moving]
            directed[f, :, k] = column
    swapped = np.swapaxes(directed, 1, 2)
    if symmetrize == "min":
        delta = np.minimum(directed, swapped)
    else:
        delta = np.maximum(directed, swapped)
    idx = np.arange(n_demos)
    delta[:, idx, idx] = 0.0
    return delta


class Similarity:
    """The learner part that compares demonstrations: :func:`similarity_tensor`
    with its symmetrisation and gap fixed.

    Parameters
    ----------
    symmetrize : {"min", "max"}
        The paper's ``min`` or the default learner's ``max``.
    max_gap : float or None
        A point whose nearest point in the other demonstration is farther than
        this (paper units) counts as unexplained (chance level) instead of
        comparing directions with a far-away point: without a distance limit a
        straight push looks like any straight segment anywhere (reference notes;
        here: experiment 2's reaches and pushes merge in the start-origin framing).
    dtype : {"float64", "float32"}
        How the tensor is stored (:func:`similarity_tensor`): the default learner
        keeps float32, half the memory of the largest array a run holds.
    """

    def __init__(
        self, symmetrize: str = "max", max_gap: float | None = 0.5, dtype: str = "float64"
    ) -> None:
        if symmetrize not in ("min", "max"):
            raise ValueError(f"symmetrize must be 'min' or 'max', got {symmetrize!r}")
        if max_gap is not None and not (np.isfinite(max_gap) and max_gap > 0):
            raise ValueError(f"max_gap must be > 0 or None, got {max_gap!r}")
        if dtype not in DTYPES:
            raise ValueError(f"dtype must be one of {DTYPES}, got {dtype!r}")
        self.symmetrize = symmetrize
        self.max_gap = max_gap
        self.dtype = dtype

    def __call__(self, states, velocities) -> np.ndarray:
        """``Delta[f, t, k]`` of :func:`similarity_tensor`."""
        return similarity_tensor(
            states, velocities, self.symmetrize, max_gap=self.max_gap, dtype=self.dtype
        )

    def __repr__(self) -> str:
        return f"Similarity({self.symmetrize!r}, max_gap={self.max_gap!r}, dtype={self.dtype!r})"
