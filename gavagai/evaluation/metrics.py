"""Task-success metrics: did the learner group the tasks, and did each reproduction do the task?

The paper judged its reproductions by eye ("adequate", "drifts into the middle").
This module replaces the eye by measurements with written thresholds, one rule per
response kind, so that a run of the study ends in numbers that can be compared
between learners and seeds. The thresholds, and why a careful human rater would
draw the line there, are in ``docs/metrics.md``; the checks were calibrated on the
synthetic teacher's own demonstrations (which must pass) and on demonstrations of
other tasks (which must fail).

Three levels:

* :func:`grouping_scores` and :func:`framing_accuracy` score the learner's
  grouping of the unlabelled demonstrations and the framing it gave each group;
* :func:`reproduction_success` judges one reproduction against the task it should
  have performed, per response kind, and returns the metrics, the thresholds, the
  checks and ``success``;
* :func:`success_table` aggregates reproductions per task.

All coordinates are paper units in the robot frame unless said otherwise;
reproductions are sampled at ``rate_hz`` (20 Hz), start at rest at the hand start
and include the approach to the figure. Every returned value is a plain Python
``float``, ``int``, ``bool``, ``str``, ``None``, list or dict, so results go to JSON
as they are.
"""

from __future__ import annotations

import math
from collections import Counter, defaultdict
from collections.abc import Mapping, Sequence

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial import cKDTree
from sklearn.metrics import adjusted_rand_score

from gavagai.errors import InputError
from gavagai.perception.dtw import dtw_distance
from gavagai.teacher.responses import nominal_shape
from gavagai.teacher.spec import Circle, Lasa, Push, Reach, Response, Square, Triangle

__all__ = [
    "CIRCLE",
    "LASA",
    "POLYGON",
    "PUSH",
    "REACH",
    "framing_accuracy",
    "grouping_scores",
    "reproduction_success",
    "success_table",
]

_SOURCE = "reproduction_success"

# ------------------------------------------------------------------ thresholds
# One table per kind, copied into every result so that a report says what it used.
# Sizes are relative to the figure (radius, side, stroke extent) where that makes
# sense; see docs/metrics.md for the reasons behind each number.

#: Entry band, late window and laps rules shared by the closed figures.
_CLOSED = {
    "entry_band": 0.5,  # the figure starts where the hand first comes within 0.5 inradius
    "late_fraction": 0.25,  # the drift check looks at the last quarter of the figure part
    "late_size_min": 0.6,  # late mean distance to the centre, relative to the figure's
    "late_size_max": 1.5,
    "laps_min_cap": 1.0,  # at least min(1, 0.9 * asked) laps
    "laps_min_fraction": 0.9,
    "laps_max_factor": 1.5,  # at most 1.5 * asked + 1 laps
    "laps_max_extra": 1.0,
}

#: Circle thresholds (relative to the asked radius).
CIRCLE: dict[str, float] = {
    **_CLOSED,
    "centre_error_rel_max": 0.25,
    "radius_error_rel_max": 0.25,
    "shape_band": 0.15,  # fit and roundness from where the hand is within 0.15 r of its circle
    "roundness_max": 0.07,
}

#: Square and triangle thresholds (relative to the asked side).
POLYGON: dict[str, float] = {
    **_CLOSED,
    "distance_p90_rel_max": 0.2,
    "coverage_tol_rel": 0.15,
    "coverage_min": 0.9,
    "corner_score_min": 0.5,
}

#: LASA thresholds (relative to the stroke's extent).
LASA: dict[str, float] = {
    "n_resample": 100,
    "dtw_floor_rel": 0.1,
    "dtw_spread_factor": 1.5,
    "endpoint_floor_rel": 0.2,
    "endpoint_spread_factor": 1.5,
}

#: Push thresholds.
PUSH: dict[str, float] = {
    "angle_error_max_deg": 30.0,
    "progress_min": 0.5,
    "progress_max": 2.0,
}

#: Reach thresholds.
REACH: dict[str, float] = {
    "final_error_max": 0.15,
    "rest_window_s": 0.25,
    "rest_speed_max_rel": 0.15,
}

_BINS = 36  # polar-angle bins of the radial profiles (10 degrees each)


# ------------------------------------------------------------------ grouping


def _as_labels(labels_pred, n: int) -> np.ndarray:
    pred = np.asarray(labels_pred)
    if pred.shape != (n,):
        raise InputError(None, "labels_pred", f"expected shape ({n},), got {pred.shape}")
    if pred.size and not np.issubdtype(pred.dtype, np.integer):
        if not np.all(np.equal(np.mod(pred, 1), 0)):
            raise InputError(None, "labels_pred", "group labels must be integers (-1: ungrouped)")
        pred = pred.astype(np.int64)
    if np.any(pred < -1):
        raise InputError(None, "labels_pred", "group labels must be >= -1 (-1: ungrouped)")
    return pred.astype(np.int64)


def _singletons(pred: np.ndarray) -> np.ndarray:
    """Give every ungrouped (-1) demonstration a cluster label of its own."""
    out = pred.copy()
    free = np.flatnonzero(out < 0)
    base = int(out.max(initial=-1)) + 1
    out[free] = base + np.arange(free.size)
    return out


def grouping_scores(labels_true: Sequence[str], labels_pred: np.ndarray) -> dict:
    """Score the learner's grouping of demonstrations against the true tasks.

    Parameters
    ----------
    labels_true : sequence of str
        The task of each demonstration (ground truth).
    labels_pred : array of int, shape (n,)
        The learner's group of each demonstration; ``-1`` means left out of every
        group (the paper's outliers below the membership cut-off).

    Returns
    -------
    dict
        ``ari``: adjusted Rand index (scikit-learn), where each ungrouped
        demonstration counts as a cluster of its own, so that leaving a task out
        costs as much as splitting it into singletons, and leaving everything out
        scores 0 rather than looking like one perfect cluster; ``n_groups``: groups
        with at least two members; ``tasks_recovered``: tasks whose demonstrations
        are exactly the members of one group (no more, no fewer); ``n_tasks``;
        ``per_task``: task -> recovered; ``group_of_task``: task -> the group
        holding most of its demonstrations (ungrouped ones count as singletons),
        ``None`` when no group holds more than any other (a tie, or all ungrouped).
    """
    labels_true = [str(x) for x in labels_true]
    pred = _as_labels(labels_pred, len(labels_true))
    full = _singletons(pred)
    ari = float(adjusted_rand_score(labels_true, full)) if len(labels_true) else 1.0
    sizes = Counter(int(g) for g in pred if g >= 0)
    tasks = list(dict.fromkeys(labels_true))
    per_task: dict[str, bool] = {}
    group_of_task: dict[str, int | None] = {}
    for task in tasks:
        members = [i for i, t in enumerate(labels_true) if t == task]
        counts = Counter(int(full[i]) for i in members)
        best = counts.most_common()
        top, n_top = best[0]
        tie = len(best) > 1 and best[1][1] == n_top
        grouped = top in sizes  # a real group, not an ungrouped demo's singleton
        group_of_task[task] = top if grouped and not tie else None
        per_task[task] = bool(grouped and n_top == len(members) and sizes[top] == len(members))
    return {
        "ari": ari,
        "n_groups": int(sum(1 for n in sizes.values() if n >= 2)),
        "tasks_recovered": int(sum(per_task.values())),
        "n_tasks": len(tasks),
        "per_task": per_task,
        "group_of_task": group_of_task,
    }


def majority_tasks(labels: np.ndarray, truth: Sequence[str]) -> dict[int, str | None]:
    """Group -> the true task most of its members show; ``None`` on a tie (scoring only).

    The one rule for "a group's task" (selection scores, figures, reports): it
    depends on the members alone, never on set or hash order.
    """
    out: dict[int, str | None] = {}
    labels = np.asarray(labels)
    for g in sorted({int(x) for x in labels if x >= 0}):
        best = Counter(str(truth[i]) for i in np.flatnonzero(labels == g)).most_common()
        tie = len(best) > 1 and best[1][1] == best[0][1]
        out[g] = None if tie else best[0][0]
    return out


def framing_accuracy(
    group_of_task: Mapping[str, int | None],
    group_framings: Sequence[str] | Mapping[int, str],
    true_framings: Mapping[str, str],
) -> dict:
    """Fraction of tasks whose group carries the task's true framing.

    Parameters
    ----------
    group_of_task : mapping task -> group index or None
        As returned by :func:`grouping_scores` (recovered or majority group).
    group_framings : sequence or mapping group index -> framing name
        The framing the learner chose for each group.
    true_framings : mapping task -> framing name
        Ground truth from the spec.

    Returns
    -------
    dict
        ``accuracy`` over all tasks (a task without a group counts as wrong),
        ``accuracy_assigned`` over the tasks that have a group (None if none has),
        ``n_tasks``, ``n_assigned``, ``per_task``: task -> correct, and
        ``predicted``: task -> the group's framing (None without a group).

    Notes
    -----
    Only an exact name match counts: "robot+object" for a "robot" task is wrong,
    although it contains the right coordinates, because the learner must then
    model a policy in twice as many dimensions, half of them irrelevant.
    """
    per_task: dict[str, bool] = {}
    predicted: dict[str, str | None] = {}
    for task, truth in true_framings.items():
        g = group_of_task.get(task)
        name = None
        if g is not None:
            try:
                name = str(group_framings[g])
            except (IndexError, KeyError):
                raise InputError(None, "group_framings", f"no framing for group {g}") from None
        predicted[task] = name
        per_task[task] = bool(name is not None and name == truth)
    n = len(per_task)
    assigned = [t for t, name in predicted.items() if name is not None]
    return {
        "accuracy": float(np.mean(list(per_task.values()))) if n else 1.0,
        "accuracy_assigned": float(np.mean([per_task[t] for t in assigned])) if assigned else None,
        "n_tasks": n,
        "n_assigned": len(assigned),
        "per_task": per_task,
        "predicted": predicted,
    }


# ------------------------------------------------------------------ geometry helpers


def _arclength(p: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])


def _resample(p: np.ndarray, n: int | None = None, step: float | None = None) -> np.ndarray:
    """Points equally spaced along the path: ``n`` of them, or about ``step`` apart."""
    s = _arclength(p)
    if s[-1] <= 1e-12:
        return np.repeat(p[:1], n or 1, axis=0)
    if n is None:
        n = max(int(np.ceil(s[-1] / step)) + 1, 8)
    keep = np.concatenate([[True], np.diff(s) > 0])
    grid = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(grid, s[keep], p[keep, k]) for k in range(p.shape[1])])


def _distance_to_polyline(points: np.ndarray, poly: np.ndarray, step: float) -> np.ndarray:
    """Distance of each point to a polyline, through a k-d tree on the polyline densified.

    Densifying to ``step`` makes the error at most ``step / 2`` (callers use 0.5 % of
    the figure's side) at a fraction of the cost of exact point-to-segment distances.
    """
    dense = _resample(poly, step=step)
    return cKDTree(dense).query(points)[0]


def _winding(p: np.ndarray, centre: np.ndarray) -> float:
    """Signed turns of the path around ``centre`` (counter-clockwise positive)."""
    if len(p) < 2:
        return 0.0
    ang = np.unwrap(np.arctan2(p[:, 1] - centre[1], p[:, 0] - centre[0]))
    return float((ang[-1] - ang[0]) / (2 * np.pi))


def _signed_area(p: np.ndarray) -> float:
    """Shoelace area of the path closed by a straight line (ccw positive; laps add up)."""
    x, y = p[:, 0], p[:, 1]
    return float(0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _fit_circle(p: np.ndarray) -> tuple[np.ndarray, float]:
    """Circle through the points: algebraic (Kasa) fit refined by geometric least squares.

    The Kasa fit is linear and needs no start, but it is biased towards small
    circles on partial or noisy arcs; minimising the orthogonal distances from it
    removes that bias.
    """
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


def _radial_profile(p: np.ndarray, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Median distance to ``centre`` in each polar-angle bin, relative to their mean, minus 1.

    Returns the relative profile (NaN in bins the path never visits) and the mask of
    visited bins. Medians make several laps (and a slow drift between them) count as
    one outline.
    """
    v = p - centre
    ang = np.arctan2(v[:, 1], v[:, 0])
    k = np.minimum(((ang + np.pi) / (2 * np.pi) * _BINS).astype(int), _BINS - 1)
    r = np.linalg.norm(v, axis=1)
    prof = np.full(_BINS, np.nan)
    for b in range(_BINS):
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


def _figure_part(dist_to_outline: np.ndarray, tol: float) -> int:
    """Index where the reproduction reaches the figure: the approach is what comes before.

    The first sample within ``tol`` of the nominal outline; if the hand never gets
    that close, the closest sample (the checks then fail on their own). At least
    three samples are kept so that every metric is defined.
    """
    near = np.flatnonzero(dist_to_outline <= tol)
    i = int(near[0]) if near.size else int(np.argmin(dist_to_outline))
    return max(min(i, len(dist_to_outline) - 3), 0)


def _laps_bounds(asked: float) -> tuple[float, float]:
    lo = min(_CLOSED["laps_min_cap"], _CLOSED["laps_min_fraction"] * asked)
    hi = _CLOSED["laps_max_factor"] * asked + _CLOSED["laps_max_extra"]
    return lo, hi


def _late_size(part: np.ndarray, centre: np.ndarray, size: float) -> float:
    n = max(round(_CLOSED["late_fraction"] * len(part)), 1)
    return float(np.mean(np.linalg.norm(part[-n:] - centre, axis=1)) / size)


def _closed_common(part, centre, nominal_size, response, checks, metrics, thresholds) -> None:
    """Winding, direction, laps and the drift check, shared by circles and polygons."""
    turns = _winding(part, centre)
    want = 1.0 if response.direction == "ccw" else -1.0
    lo, hi = _laps_bounds(response.laps)
    metrics["laps"] = abs(turns)
    metrics["winding"] = turns
    thresholds["laps_min"], thresholds["laps_max"] = lo, hi
    metrics["late_size_rel"] = _late_size(part, centre, nominal_size)
    checks["direction"] = bool(np.sign(turns) == want)
    checks["laps"] = bool(lo <= abs(turns) <= hi)
    checks["no_drift"] = bool(
        _CLOSED["late_size_min"] <= metrics["late_size_rel"] <= _CLOSED["late_size_max"]
    )


# ------------------------------------------------------------------ per kind


def _circle(response: Circle, start, obj, hand) -> tuple[dict, dict, dict]:
    c = response.center.resolve(start, obj)
    r = float(response.radius)
    dist = np.abs(np.linalg.norm(hand - c, axis=1) - r)
    part = hand[_figure_part(dist, CIRCLE["entry_band"] * r) :]
    # The entry band keeps the last bit of the approach (from 1.5 r in); a first fit
    # finds the circle actually drawn, and the shape is measured from where the hand
    # first comes within the tight band of that circle, then fitted again.
    c1, r1 = _fit_circle(_resample(part, step=0.01 * r))
    tight = np.abs(np.linalg.norm(part - c1, axis=1) - r1)
    shape = part[_figure_part(tight, CIRCLE["shape_band"] * max(r1, 1e-9)) :]
    even = _resample(shape, step=0.01 * r)
    c_fit, r_fit = _fit_circle(even)
    prof, seen = _radial_profile(even, c_fit)
    metrics = {
        "centre_error": float(np.linalg.norm(c_fit - c)),
        "centre_error_rel": float(np.linalg.norm(c_fit - c) / r),
        "radius_fit": r_fit,
        "radius_error_rel": abs(r_fit - r) / r,
        "roundness": float(np.sqrt(np.mean(prof[seen] ** 2))),
        "approach_samples": len(hand) - len(part),
    }
    checks = {
        "centre": metrics["centre_error_rel"] <= CIRCLE["centre_error_rel_max"],
        "radius": metrics["radius_error_rel"] <= CIRCLE["radius_error_rel_max"],
        "round": metrics["roundness"] <= CIRCLE["roundness_max"],
    }
    thresholds = dict(CIRCLE)
    _closed_common(part, c, r, response, checks, metrics, thresholds)
    return metrics, checks, thresholds


def _polygon(response: Square | Triangle, start, obj, hand) -> tuple[dict, dict, dict]:
    side = float(response.side)
    nominal = nominal_shape(response, start, obj, step=0.005 * side)
    outline = _resample(nominal, step=0.005 * side)  # the closed outline, evenly spaced
    centroid = outline[:-1].mean(axis=0)  # regular polygon: perimeter centroid = area centroid
    inradius = side / 2 if isinstance(response, Square) else side / (2 * math.sqrt(3.0))
    h = 0.005 * side
    dist = _distance_to_polyline(hand, nominal, h)
    i0 = _figure_part(dist, POLYGON["entry_band"] * inradius)
    part = hand[i0:]
    even = _resample(part, step=0.01 * side)
    d_part = _distance_to_polyline(even, nominal, h)
    covered = _distance_to_polyline(outline[:-1], part, h) <= POLYGON["coverage_tol_rel"] * side
    # Corners: the reproduction's radial profile about its own centre, projected on the
    # nominal figure's (1 for the asked polygon, 0 for a circle, < 0 turned by a half-corner).
    c_rep = even.mean(axis=0)
    prof_r, seen_r = _radial_profile(even, c_rep)
    prof_n, _ = _radial_profile(outline[:-1], centroid)
    both = seen_r & np.isfinite(prof_n)
    corner = float(np.sum(prof_r[both] * prof_n[both]) / max(np.sum(prof_n[both] ** 2), 1e-12))
    perimeter = float(_arclength(nominal)[-1])
    mean_size = float(np.mean(np.linalg.norm(outline[:-1] - centroid, axis=1)))
    area = _signed_area(even)
    metrics = {
        "distance_mean_rel": float(np.mean(d_part) / side),
        "distance_p90_rel": float(np.quantile(d_part, 0.9) / side),
        "coverage": float(np.mean(covered)),
        "corner_score": corner,
        "centre_error_rel": float(np.linalg.norm(c_rep - centroid) / side),
        "signed_area": area,
        "path_laps": float(_arclength(part)[-1] / perimeter),
        "approach_samples": int(i0),
    }
    want = 1.0 if response.direction == "ccw" else -1.0
    checks = {
        "distance": metrics["distance_p90_rel"] <= POLYGON["distance_p90_rel_max"],
        "coverage": metrics["coverage"] >= POLYGON["coverage_min"],
        "corners": corner >= POLYGON["corner_score_min"],
        "orientation": bool(np.sign(area) == want),
    }
    thresholds = dict(POLYGON)
    _closed_common(part, centroid, mean_size, response, checks, metrics, thresholds)
    return metrics, checks, thresholds


def _lasa(response: Lasa, demos, framed_hand) -> tuple[dict, dict, dict]:
    if demos is None or framed_hand is None or len(demos) < 1:
        raise InputError(
            _SOURCE,
            "demos",
            "a LASA reproduction is judged against the task's demonstrations: "
            "give demos and framed_hand",
        )
    n = int(LASA["n_resample"])
    rep = _resample(_as_path(framed_hand, "framed_hand", dim=None), n=n)
    ds = [_resample(_as_path(d, f"demos[{i}]", dim=rep.shape[1]), n=n) for i, d in enumerate(demos)]
    size = float(np.median([np.ptp(d, axis=0).max() for d in ds]))
    size = max(size, 1e-9)
    to_demos = np.array([dtw_distance(rep, d) for d in ds])
    pairs = [(i, j) for i in range(len(ds)) for j in range(i + 1, len(ds))]
    spread = float(np.median([dtw_distance(ds[i], ds[j]) for i, j in pairs])) if pairs else 0.0
    ends = np.array([d[-1] for d in ds])
    end_err = float(np.median(np.linalg.norm(ends - rep[-1], axis=1)))
    end_spread = (
        float(np.median([np.linalg.norm(ends[i] - ends[j]) for i, j in pairs])) if pairs else 0.0
    )
    dtw_max = max(LASA["dtw_floor_rel"] * size, LASA["dtw_spread_factor"] * spread)
    end_max = max(LASA["endpoint_floor_rel"] * size, LASA["endpoint_spread_factor"] * end_spread)
    metrics = {
        "dtw_median": float(np.median(to_demos)),
        "dtw_median_rel": float(np.median(to_demos) / size),
        "dtw_demo_spread": spread,
        "endpoint_error": end_err,
        "endpoint_error_rel": end_err / size,
        "endpoint_demo_spread": end_spread,
        "size": size,
    }
    checks = {
        "dtw": metrics["dtw_median"] <= dtw_max,
        "endpoint": end_err <= end_max,
    }
    return metrics, checks, {**LASA, "dtw_max": float(dtw_max), "endpoint_max": float(end_max)}


def _push_heading(response: Push, start, obj) -> np.ndarray:
    if response.heading == "away":
        return np.array([0.0, 1.0])
    d = obj - start
    n = float(np.linalg.norm(d))
    return d / n if n > 1e-9 else np.array([0.0, 1.0])


def _push(response: Push, start, obj, object_path) -> tuple[dict, dict, dict]:
    if object_path is None:
        raise InputError(_SOURCE, "object_path", "a push is judged by where the object went")
    path = _as_path(object_path, "object_path")
    u = _push_heading(response, start, obj)
    disp = path[-1] - obj
    moved = float(np.linalg.norm(disp))
    if moved > 1e-9:
        cos = float(np.clip(disp @ u / moved, -1.0, 1.0))
        angle = math.degrees(math.acos(cos))
    else:
        angle = 180.0
    progress = float(disp @ u / response.distance)
    metrics = {
        "displacement": moved,
        "displacement_along": float(disp @ u),
        "progress": progress,
        "angle_error_deg": angle,
    }
    checks = {
        "direction": angle <= PUSH["angle_error_max_deg"],
        "distance": PUSH["progress_min"] <= progress <= PUSH["progress_max"],
    }
    return metrics, checks, dict(PUSH)


def _reach(response: Reach, start, obj, hand, rate_hz) -> tuple[dict, dict, dict]:
    target = response.target.resolve(start, obj)
    k = min(max(round(REACH["rest_window_s"] * rate_hz), 1), len(hand) - 1)
    speed = float(np.linalg.norm(hand[-1] - hand[-1 - k]) * rate_hz / k) if k > 0 else 0.0
    err = float(np.linalg.norm(hand[-1] - target))
    rest_max = REACH["rest_speed_max_rel"] * response.speed
    metrics = {
        "final_error": err,
        "final_error_rel": err / max(float(np.linalg.norm(target - start)), 1e-9),
        "final_speed": speed,
    }
    checks = {"target": err <= REACH["final_error_max"], "rest": speed <= rest_max}
    return metrics, checks, {**REACH, "rest_speed_max": float(rest_max)}


def _as_path(x, field: str, dim: int | None = 2) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim != 2 or len(a) < 1 or (dim is not None and a.shape[1] != dim):
        want = f"(T, {dim})" if dim is not None else "(T, d)"
        raise InputError(_SOURCE, field, f"expected an array of shape {want}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(_SOURCE, field, "contains NaN or infinite values")
    return a


def _plain(x):
    """Numpy scalars to Python ones, recursively, for JSON."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_plain(v) for v in x]
    if isinstance(x, np.bool_ | bool):
        return bool(x)
    if isinstance(x, np.integer | int):
        return int(x)
    if isinstance(x, np.floating | float):
        return float(x)
    return x


def reproduction_success(  # noqa: PLR0913 (keyword-only)
    response: Response,
    start: np.ndarray,
    object_initial: np.ndarray,
    hand: np.ndarray,
    object_path: np.ndarray | None = None,
    *,
    demos: Sequence[np.ndarray] | None = None,
    framed_hand: np.ndarray | None = None,
    rate_hz: float = 20.0,
    task: str | None = None,
) -> dict:
    """Judge one reproduction against the task it should have performed.

    Parameters
    ----------
    response : Circle, Square, Triangle, Lasa, Push or Reach
        The true task's response (from the spec).
    start : array of shape (2,)
        The hand's start in this test context.
    object_initial : array of shape (2,)
        The object's position at the start of the reproduction.
    hand : array of shape (T, 2)
        The reproduced hand path, sampled at ``rate_hz``, from the start at rest,
        approach included.
    object_path : array of shape (T, 2), optional
        Where the object was at each sample; required for a push.
    demos : list of arrays (T_i, d), optional
        The true task's demonstrations in the task's true framing; required for
        LASA responses (the only kind without a fixed ideal figure: the 7 human
        strokes differ, so the reproduction is compared with the demonstrations).
    framed_hand : array of shape (T, d), optional
        The reproduction in the same framing as ``demos``; required for LASA.
    rate_hz : float
        Sampling rate of ``hand`` (for the reach's final speed).
    task : str, optional
        The task's name, copied into the result for :func:`success_table`.

    Returns
    -------
    dict
        ``task``, ``kind``, ``success`` (all checks passed), ``checks`` (name ->
        bool), ``failed`` (names of the failed checks), ``metrics`` (name -> float)
        and ``thresholds`` (name -> float, the values used). The rules per kind
        are in ``docs/metrics.md``.

    Raises
    ------
    InputError
        For malformed arrays, or a push without ``object_path`` / a LASA response
        without ``demos`` and ``framed_hand``.
    """
    start = _as_path(np.reshape(start, (1, -1)), "start")[0]
    obj = _as_path(np.reshape(object_initial, (1, -1)), "object_initial")[0]
    hand = _as_path(hand, "hand")
    if not rate_hz > 0:
        raise InputError(_SOURCE, "rate_hz", f"must be positive, got {rate_hz}")
    if isinstance(response, Circle):
        metrics, checks, thresholds = _circle(response, start, obj, hand)
    elif isinstance(response, Square | Triangle):
        metrics, checks, thresholds = _polygon(response, start, obj, hand)
    elif isinstance(response, Lasa):
        metrics, checks, thresholds = _lasa(response, demos, framed_hand)
    elif isinstance(response, Push):
        metrics, checks, thresholds = _push(response, start, obj, object_path)
    elif isinstance(response, Reach):
        metrics, checks, thresholds = _reach(response, start, obj, hand, rate_hz)
    else:
        raise TypeError(f"not a response: {response!r}")
    checks = {k: bool(v) for k, v in checks.items()}
    return _plain(
        {
            "task": task,
            "kind": response.kind,
            "success": all(checks.values()),
            "checks": checks,
            "failed": [k for k, v in checks.items() if not v],
            "metrics": metrics,
            "thresholds": thresholds,
        }
    )


def body_failure(task: str, kind: str, reason: str) -> dict:
    """The result of a reproduction the body stopped (a non-finite command, MuJoCo):
    unsuccessful, with the reason, in the shape of :func:`reproduction_success`."""
    return {
        "task": task,
        "kind": kind,
        "success": False,
        "checks": {"body": False},
        "failed": ["body"],
        "metrics": {},
        "thresholds": {},
        "body_failure": reason,
    }


def success_table(results: Sequence[dict]) -> dict:
    """Success per task over many reproductions, and over all of them.

    Parameters
    ----------
    results : list of dict
        Outputs of :func:`reproduction_success` with their ``task`` set.

    Returns
    -------
    dict
        ``per_task``: task -> ``n``, ``n_success``, ``rate``, ``kind``,
        ``failed`` (check name -> how many reproductions failed it) and
        ``metrics`` (mean of each metric over the task's reproductions, NaN-free
        metrics only); ``overall``: ``n``, ``n_success``, ``rate``.
    """
    by_task: dict[str, list[dict]] = defaultdict(list)
    for i, r in enumerate(results):
        name = r.get("task")
        if name is None:
            raise InputError(None, f"results[{i}].task", "missing: pass task= to the scorer")
        by_task[str(name)].append(r)
    per_task = {}
    for name, rs in by_task.items():
        keys = list(dict.fromkeys(k for r in rs for k in r["metrics"]))
        means = {}
        for k in keys:
            vals = [r["metrics"][k] for r in rs if k in r["metrics"]]
            vals = [float(v) for v in vals if v is not None and math.isfinite(float(v))]
            if vals:
                means[k] = float(np.mean(vals))
        fails = Counter(f for r in rs for f in r["failed"])
        n_ok = sum(bool(r["success"]) for r in rs)
        per_task[name] = {
            "kind": rs[0].get("kind"),
            "n": len(rs),
            "n_success": n_ok,
            "rate": n_ok / len(rs),
            "failed": dict(fails),
            "metrics": means,
        }
    n = sum(t["n"] for t in per_task.values())
    n_ok = sum(t["n_success"] for t in per_task.values())
    return {
        "per_task": per_task,
        "overall": {"n": n, "n_success": n_ok, "rate": n_ok / n if n else None},
    }
