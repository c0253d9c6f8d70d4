"""Which points a task can ask the arm for, and whether the arm reaches them.

The loader calls :func:`check_tasks_reachable` so that a spec whose figure, region
or target leaves the arm's workspace is refused before any work, naming the file
and the field, instead of crashing in the simulation. The points checked are the
task's regions (object and hand start, on a dense deterministic grid) and, for
every grid point, the response's nominal figure grown by the teacher's variation
bounds (``responses.py``): size +-8 %, rotation 4 standard deviations (8 degrees),
out-of-round wobble 4 standard deviations, the slow drift's largest excursion and
the approach's sideways bow (4 standard deviations). Reachability is the body's
own closed form (:func:`gavagai.body.kinematics.inverse`, joints at least 15
degrees from their limits), evaluated over arrays of points.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

from gavagai.body import kinematics, units
from gavagai.errors import InputError

__all__ = [
    "check_tasks_reachable",
    "control_rates",
    "reach_description",
    "reachable",
    "region_points",
    "response_points",
]

_MODEL = Path(__file__).resolve().parents[2] / "models" / "planar_arm.xml"


@lru_cache(maxsize=1)
def _model():
    """The body's model (plain ``mujoco``: a spec check should not start dm_control, ~1 s)."""
    import mujoco

    return mujoco.MjModel.from_xml_path(str(_MODEL))


@lru_cache(maxsize=1)
def control_rates() -> tuple[float, ...]:
    """Control rates (Hz) the body can run: whole divisors of its physics rate.

    ``gavagai.body.env.make_environment`` steps the physics a whole number of times
    per control period, so 1000 Hz (above the 500 Hz physics) or 30 Hz cannot run.
    """
    physics_hz = round(1.0 / _model().opt.timestep)
    return tuple(float(r) for r in range(1, physics_hz + 1) if physics_hz % r == 0)


@lru_cache(maxsize=1)
def _geometry() -> kinematics.ArmGeometry:
    """The arm's geometry, read from the body's model as ``Physics.load`` reads it."""
    m = _model()
    return kinematics.ArmGeometry(
        base=m.body("base").pos[:2].copy(),
        lengths=np.array([m.body("link2").pos[0], m.body("link3").pos[0], m.body("hand").pos[0]]),
        lower=m.jnt_range[:3, 0].copy(),
        upper=m.jnt_range[:3, 1].copy(),
    )


def reachable(points: np.ndarray, *, min_margin: float = np.deg2rad(15.0)) -> np.ndarray:
    """Whether the arm reaches each point (paper units, shape (N, 2)) clear of its limits.

    The closed form of :func:`gavagai.body.kinematics.inverse` over arrays: sweep the
    last link's orientation, solve the 2-link problem for both elbow signs and accept
    if any solution keeps every joint ``min_margin`` from its limits. A coarse sweep
    (24 orientations) accepts most points; the rest get 360. Both are subsets of the
    body's own 1440, so a point accepted here is one :meth:`Physics.place` reaches
    (on 600 random points the answers equal ``kinematics.inverse``'s).
    """
    pts = units.to_metres(np.asarray(points, float).reshape(-1, 2))
    geom = _geometry()
    # Beyond the stretched arm nothing is reachable: no sweep needed.
    out = np.isfinite(pts).all(1)
    out[out] = np.linalg.norm(pts[out] - geom.base, axis=1) <= geom.lengths.sum()
    todo = np.flatnonzero(out)
    out[todo] = _reachable_sweep(pts[todo], 24, min_margin)
    todo = todo[~out[todo]]
    out[todo] = _reachable_sweep(pts[todo], 360, min_margin)
    return out


def _reachable_sweep(pts: np.ndarray, n_phi: int, min_margin: float) -> np.ndarray:
    """:func:`reachable` for metre points with ``n_phi`` orientations, in chunks."""
    geom = _geometry()
    out = np.zeros(len(pts), bool)
    if not len(pts):
        return out
    l1, l2, l3 = geom.lengths
    phi = np.linspace(-np.pi, np.pi, n_phi, endpoint=False)
    tip = l3 * np.stack([np.cos(phi), np.sin(phi)], 1)
    lo, hi = geom.lower + min_margin, geom.upper - min_margin
    for chunk in np.array_split(np.arange(len(pts)), max(1, len(pts) * n_phi // 100_000)):
        w = pts[chunk, None, :] - geom.base - tip[None]  # (n, K, 2)
        c2 = ((w**2).sum(-1) - l1**2 - l2**2) / (2 * l1 * l2)
        ok = np.abs(c2) <= 1.0
        c2 = np.clip(c2, -1.0, 1.0)
        hit = np.zeros(c2.shape, bool)
        for sign in (1.0, -1.0):
            q2 = sign * np.arccos(c2)
            q1 = np.arctan2(w[..., 1], w[..., 0]) - np.arctan2(
                l2 * np.sin(q2), l1 + l2 * np.cos(q2)
            )
            q3 = kinematics._wrap(phi[None] - q1 - q2)
            q1 = kinematics._wrap(q1)
            good23 = (q2 >= lo[1]) & (q2 <= hi[1]) & (q3 >= lo[2]) & (q3 <= hi[2])
            for shift in (0.0, 2 * np.pi, -2 * np.pi):
                q1s = q1 + shift
                hit |= good23 & (q1s >= lo[0]) & (q1s <= hi[0])
        out[chunk] = (hit & ok).any(1)
    return out


def reach_description() -> str:
    """The reachable range in words, for error messages."""
    geom = _geometry()
    base = units.to_paper(geom.base)
    x0, x1, y0, y1 = units.reachable_box()
    return (
        f"the arm reaches x in [{x0:g}, {x1:g}], y in [{y0:g}, {y1:g}] everywhere, and "
        f"nothing farther than {units.to_paper(geom.lengths.sum()):g} units from its base "
        f"at ({base[0]:g}, {base[1]:g})"
    )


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
