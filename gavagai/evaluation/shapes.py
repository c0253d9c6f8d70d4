"""The geometry of measured paths: arc length, resampling, distances, fits, turns.

Shared by every kind's success metric (``gavagai/teacher/kinds/``) and kept light
(``scipy.optimize`` and ``scipy.spatial`` are imported where they are used), so
that the spec loader, which imports the kinds, loads neither them nor
scikit-learn. Paths are (T, d) arrays in paper units.
"""

from __future__ import annotations

import math

import numpy as np

from gavagai.errors import bad_argument
from gavagai.teacher.responses import arclength  # the one arc-length helper

__all__ = [
    "BINS",
    "SOURCE",
    "arclength",
    "as_path",
    "distance_to_polyline",
    "fit_circle",
    "radial_profile",
    "resample",
    "signed_area",
    "winding",
]

#: The function named in errors about its arrays.
SOURCE = "reproduction_success"
BINS = 36  # polar-angle bins of the radial profiles (10 degrees each)


def resample(p: np.ndarray, n: int | None = None, step: float | None = None) -> np.ndarray:
    """Points equally spaced along the path: ``n`` of them, or about ``step`` apart."""
    s = arclength(p)
    if s[-1] <= 1e-12:
        return np.repeat(p[:1], n or 1, axis=0)
    if n is None:
        n = max(int(np.ceil(s[-1] / step)) + 1, 8)
    keep = np.concatenate([[True], np.diff(s) > 0])
    grid = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(grid, s[keep], p[keep, k]) for k in range(p.shape[1])])


def distance_to_polyline(points: np.ndarray, poly: np.ndarray, step: float) -> np.ndarray:
    """Distance of each point to a polyline, through a k-d tree on the polyline densified.

    Densifying to ``step`` makes the error at most ``step / 2`` (callers use 0.5 % of
    the figure's side) at a fraction of the cost of exact point-to-segment distances.
    """
    from scipy.spatial import cKDTree

    dense = resample(poly, step=step)
    return cKDTree(dense).query(points)[0]


def winding(p: np.ndarray, centre: np.ndarray) -> float:
    """Signed turns of the path around ``centre`` (counter-clockwise positive)."""
    if len(p) < 2:
        return 0.0
    ang = np.unwrap(np.arctan2(p[:, 1] - centre[1], p[:, 0] - centre[0]))
    return float((ang[-1] - ang[0]) / (2 * np.pi))


def signed_area(p: np.ndarray) -> float:
    """Shoelace area of the path closed by a straight line (ccw positive; laps add up)."""
    x, y = p[:, 0], p[:, 1]
    return float(0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def fit_circle(p: np.ndarray) -> tuple[np.ndarray, float]:
    """Circle through the points: algebraic (Kasa) fit refined by geometric least squares.

    The Kasa fit is linear and needs no start, but it is biased towards small
    circles on partial or noisy arcs; minimising the orthogonal distances from it
    removes that bias.
    """
    from scipy.optimize import least_squares

    if len(p) < 4 or np.ptp(p, axis=0).max() < 1e-9:  # a point, not an arc
        return p.mean(axis=0), 0.0
    A = np.column_stack([p, np.ones(len(p))])
    rhs = -(p**2).sum(axis=1)
    (d, e, f), *_ = np.linalg.lstsq(A, rhs, rcond=None)
    c0 = np.array([-d / 2, -e / 2])
    r0 = math.sqrt(max(c0 @ c0 - f, 1e-12))

    def resid(x):
        return np.linalg.norm(p - x[:2], axis=1) - x[2]

    fit = least_squares(resid, np.array([*c0, r0]), method="lm")
    c, r = fit.x[:2], abs(float(fit.x[2]))
    if not np.all(np.isfinite(fit.x)):
        c, r = c0, r0
    return c, r


def radial_profile(p: np.ndarray, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Median distance to ``centre`` in each polar-angle bin, relative to their mean, minus 1.

    Returns the relative profile (NaN in bins the path never visits) and the mask of
    visited bins. Medians make several laps (and a slow drift between them) count as
    one outline.
    """
    v = p - centre
    ang = np.arctan2(v[:, 1], v[:, 0])
    k = np.minimum(((ang + np.pi) / (2 * np.pi) * BINS).astype(int), BINS - 1)
    r = np.linalg.norm(v, axis=1)
    prof = np.full(BINS, np.nan)
    for b in range(BINS):
        sel = r[k == b]
        if sel.size:
            prof[b] = np.median(sel)
    seen = np.isfinite(prof)
    mean = float(np.mean(prof[seen])) if seen.any() else 0.0
    if mean > 1e-12:
        prof = prof / mean - 1.0
    else:  # all at the centre: a point has no shape (the size checks fail it)
        prof = np.where(seen, 0.0, np.nan)
    return prof, seen


def as_path(x, field: str, dim: int | None = 2) -> np.ndarray:
    """``x`` as a finite (T, dim) float array (any width with ``dim`` None), or an
    :func:`~gavagai.errors.bad_argument` naming ``field`` (a bug, not user input)."""
    a = np.asarray(x, dtype=float)
    if a.ndim != 2 or len(a) < 1 or (dim is not None and a.shape[1] != dim):
        want = f"(T, {dim})" if dim is not None else "(T, d)"
        raise bad_argument(field, f"expected an array of shape {want}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise bad_argument(field, "contains NaN or infinite values")
    return a
