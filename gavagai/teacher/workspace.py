"""Which points a task can ask the arm for, and whether the arm reaches them.

The loader calls :func:`check_tasks_reachable` so that a spec whose figure, region
or target leaves the arm's workspace is refused before any work, naming the file
and the field, instead of crashing in the simulation. The points checked are the
task's regions (object and hand start, on a dense deterministic grid) and, for
every grid point, the response's nominal figure grown by the teacher's variation
bounds (``responses.py``): size +-8 %, rotation 4 standard deviations (8 degrees),
out-of-round wobble 4 standard deviations, the slow drift's largest excursion and
the approach's sideways bow (4 standard deviations). Reachability is the body's
own workspace (:func:`reachable`).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from gavagai.body import units
from gavagai.errors import InputError

__all__ = [
    "check_tasks_reachable",
    "reach_description",
    "reachable",
    "region_points",
    "response_points",
]


def reachable(points: np.ndarray) -> np.ndarray:
    """Whether the body can place and command the hand at each point (paper units, (N, 2)).

    The body's workspace (:func:`gavagai.body.units.reachable_box`): the paper's
    workspace plus margin, all of it reached by inverse kinematics with every joint
    at least 15 degrees from its limits (tests/test_body.py), and the box every
    command is projected onto. Outside it the body refuses a start and clips a
    figure, so the loader refuses it too.
    """
    x0, x1, y0, y1 = units.reachable_box()
    p = np.asarray(points, float).reshape(-1, 2)
    return (p[:, 0] >= x0) & (p[:, 0] <= x1) & (p[:, 1] >= y0) & (p[:, 1] <= y1)


def reach_description() -> str:
    """The reachable range in words, for error messages."""
    x0, x1, y0, y1 = units.reachable_box()
    return f"the arm reaches x in [{x0:g}, {x1:g}], y in [{y0:g}, {y1:g}] (paper units)"


# ------------------------------------------------------------------ the teacher's bounds
# From gavagai/teacher/responses.py: uniform size jitter (a hard bound), normal
# rotation and wobble (taken at 4 standard deviations: exceeded with probability
# 6e-5 per draw), the drift's largest excursion (3 sines, RMS a, so at most
# 3 a sqrt(2/3) per axis and sqrt(2) times that in 2-D) and the approach's bow.
_SIZE = 0.08
_ROT = np.deg2rad(4 * 2.0)
_WOBBLE = 4 * (0.015 + 0.01)
_DRIFT = 3 * np.sqrt(2.0 / 3.0) * np.sqrt(2.0)
_BOW = 4 * 0.06


def _rot(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s], [s, c]])


def region_points(region, n: int = 7) -> np.ndarray:
    """A deterministic grid over a Box or Ring (its corners and edges included)."""
    from gavagai.teacher.spec import Box

    if isinstance(region, Box):
        xs, ys = np.meshgrid(np.linspace(*region.x, n), np.linspace(*region.y, n))
        return np.column_stack([xs.ravel(), ys.ravel()])
    r, a = np.meshgrid(
        np.linspace(*region.radius, 3), np.deg2rad(np.linspace(*region.angle, 4 * n))
    )
    return np.asarray(region.center) + np.column_stack(
        [(r * np.cos(a)).ravel(), (r * np.sin(a)).ravel()]
    )


def _anchors(region) -> np.ndarray:
    """The few region points a figure is checked at: corners, edge middles, centre."""
    return region_points(region, 3) if region is not None else np.zeros((1, 2))


def _figure_envelope(response) -> tuple[np.ndarray, float]:
    """Points (relative to the anchor) bounding every drawn variant of a closed figure.

    Returns the points and the drift margin that was added (units).
    """
    from gavagai.teacher.responses import _outline
    from gavagai.teacher.spec import Circle, Point

    size = response.radius if isinstance(response, Circle) else response.side
    at0 = Point("origin")
    probe = (
        type(response)(center=at0, radius=size)
        if isinstance(response, Circle)
        else type(response)(side=size, corner=response.corner, at=at0)
    )
    perimeter = (2 * np.pi if isinstance(response, Circle) else 4.0) * size
    ring = _outline(probe, np.zeros(2), np.zeros(2), step=perimeter / 32)
    drift = _DRIFT * (0.008 + 0.012 * size)
    out = []
    for scale, sign in ((1 + _SIZE, 1.0), (1 - _SIZE, -1.0)):
        wobble = 1 + sign * _WOBBLE if isinstance(response, Circle) else 1.0
        for a in (-_ROT, _ROT) if not isinstance(response, Circle) else (0.0,):
            p = ring @ _rot(a).T * scale * wobble
            d = np.linalg.norm(p, axis=1, keepdims=True)
            grow = np.where(d > 1e-9, np.maximum(d + sign * drift, 0) / np.maximum(d, 1e-9), 1)
            out.append(p * grow)
    return np.concatenate(out), drift


def _bowed(a: np.ndarray, b: np.ndarray, bow: float) -> np.ndarray:
    """The middles of segments a -> b pushed sideways by +-bow of their length."""
    d = b - a
    normal = np.column_stack([-d[:, 1], d[:, 0]])
    mid = (a + b) / 2
    return np.concatenate([mid + bow * normal, mid - bow * normal])


def _pairs(task) -> tuple[np.ndarray, np.ndarray]:
    s, o = _anchors(task.start), _anchors(task.object)
    return np.repeat(s, len(o), 0), np.tile(o, (len(s), 1))


def _resolve(point, starts: np.ndarray, objects: np.ndarray) -> np.ndarray:
    if point.ref == "object":
        return objects
    if point.ref == "start":
        return starts
    return np.broadcast_to(point.resolve(np.zeros(2), np.zeros(2)), starts.shape)


def response_points(task) -> np.ndarray:
    """Points bounding everything the teacher's hand can do for ``task``'s response."""
    from gavagai.teacher.spec import Lasa, Push, Reach

    r = task.response
    starts, objects = _pairs(task)
    if isinstance(r, Reach):
        target = _resolve(r.target, starts, objects)
        return np.concatenate([target, _bowed(starts, target, 4 * 0.05)])
    if isinstance(r, Push):
        return _push_points(r, starts, objects)
    if isinstance(r, Lasa):
        return _lasa_points(r, _anchors(task.start))
    env, _ = _figure_envelope(r)
    anchors = _resolve(r.center if r.kind == "circle" else r.at, starts, objects)
    figures = np.unique(anchors, axis=0)[:, None, :] + env[None]
    # The approach joins the figure near the point closest to the start.
    coarse = env[:: max(1, len(env) // 16)]
    near = anchors[:, None, :] + coarse[None]
    nearest = np.argmin(np.linalg.norm(near - starts[:, None, :], axis=2), axis=1)
    entry = near[np.arange(len(near)), nearest]
    return np.concatenate([figures.reshape(-1, 2), _bowed(starts, entry, _BOW)])


def _push_points(r, starts: np.ndarray, objects: np.ndarray) -> np.ndarray:
    if r.heading == "away":
        u = np.broadcast_to([0.0, 1.0], objects.shape)
    else:
        d = objects - starts
        n = np.linalg.norm(d, axis=1, keepdims=True)
        u = np.where(n > 1e-9, d / np.maximum(n, 1e-9), [0.0, 1.0])
    out = []
    for a in (-_ROT, 0.0, _ROT):
        ua = u @ _rot(a).T
        contact = objects - 0.2 * ua
        runway = contact - 0.25 * ua
        out += [contact, runway, contact + r.distance * (1 + _SIZE) * ua]
        out.append(_bowed(starts, runway, 4 * 0.05))
    return np.concatenate(out)


@lru_cache(maxsize=64)
def _lasa_offsets(shape: str) -> np.ndarray:
    """Every recorded stroke of ``shape`` from its first point, its largest side 1."""
    from gavagai.teacher.lasa import load_lasa

    out = []
    for _t, pos in load_lasa(shape):
        p = pos - pos[0]
        out.append(p[:: max(1, len(p) // 40)] / float(np.max(np.ptp(p, axis=0))))
    return np.concatenate(out)


def _lasa_points(r, starts: np.ndarray) -> np.ndarray:
    offsets = _lasa_offsets(r.shape) @ _rot(np.deg2rad(r.rotation)).T * r.size
    return (starts[:, None, :] + offsets[None]).reshape(-1, 2)


_SIZE_FIELD = {"circle": "radius", "square": "side", "triangle": "side", "lasa": "size"}
_ANCHOR_FIELD = {"circle": "center", "square": "at", "triangle": "at", "reach": "target"}


def _response_field(task) -> str:
    """Which response field to name when the response leaves the workspace."""
    r = task.response
    anchor = _ANCHOR_FIELD.get(r.kind)
    if anchor is not None:
        point = getattr(r, anchor)
        if point.ref in ("fixed",) and not reachable(np.array([point.xy]))[0]:
            return anchor
        if r.kind == "reach":
            return anchor
    return _SIZE_FIELD.get(r.kind, "distance")


def check_tasks_reachable(tasks, fields, source) -> None:
    """Refuse a task that can ask the arm for a point out of its reach.

    Parameters
    ----------
    tasks : sequence of Task
    fields : sequence of (str, str, str)
        For each task, the field names of its response, object and start regions
        (``tasks[0].response``, ``defaults.object``, ...), named in the error.
    source : str or None
        The spec file, named in the error.

    Raises
    ------
    InputError
        For the first region or response with a point out of reach.
    """
    for task, (resp_field, obj_field, start_field) in zip(tasks, fields, strict=True):
        for field, region in ((start_field, task.start), (obj_field, task.object)):
            _refuse_unreachable(region_points(region), source, field, "a point of the region")
        field = f"{resp_field}.{_response_field(task)}"
        what = f"the {task.response.kind} (with the teacher's variation)"
        _refuse_unreachable(response_points(task), source, field, what)


def _refuse_unreachable(points: np.ndarray, source, field: str, what: str) -> None:
    ok = reachable(points)
    if ok.all():
        return
    p = points[np.argmin(ok)]
    raise InputError(
        source,
        field,
        f"{what} reaches ({p[0]:.4g}, {p[1]:.4g}), out of the arm's reach: {reach_description()}",
    )
