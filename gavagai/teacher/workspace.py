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
# The kinds (gavagai/teacher/kinds/) grow their figures by them.
SIZE_BOUND = 0.08
ROT_BOUND = np.deg2rad(4 * 2.0)
WOBBLE_BOUND = 4 * (0.015 + 0.01)
DRIFT_FACTOR = 3 * np.sqrt(2.0 / 3.0) * np.sqrt(2.0)
BOW_BOUND = 4 * 0.06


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


def region_anchors(region) -> np.ndarray:
    """The few region points a figure is checked at: corners, edge middles, centre."""
    return region_points(region, 3) if region is not None else np.zeros((1, 2))


def bowed(a: np.ndarray, b: np.ndarray, bow: float) -> np.ndarray:
    """The middles of segments a -> b pushed sideways by +-bow of their length."""
    d = b - a
    normal = np.column_stack([-d[:, 1], d[:, 0]])
    mid = (a + b) / 2
    return np.concatenate([mid + bow * normal, mid - bow * normal])


def paired_points(task) -> tuple[np.ndarray, np.ndarray]:
    """Every pair of the task's start and object anchors, as two aligned (N, 2) arrays."""
    s, o = region_anchors(task.start), region_anchors(task.object)
    return np.repeat(s, len(o), 0), np.tile(o, (len(s), 1))


def resolve_points(point, starts: np.ndarray, objects: np.ndarray) -> np.ndarray:
    """A response :class:`~gavagai.teacher.kinds.Point` at each (start, object) pair."""
    if point.ref == "object":
        return objects
    if point.ref == "start":
        return starts
    return np.broadcast_to(point.resolve(np.zeros(2), np.zeros(2)), starts.shape)


def response_points(task) -> np.ndarray:
    """Points bounding everything the teacher's hand can do for ``task``'s response
    (the kind's :meth:`~gavagai.teacher.kinds.Response.workspace_points`)."""
    return task.response.workspace_points(task)


def _response_field(task) -> str:
    """Which response field to name when the response leaves the workspace: its
    anchor point where that is fixed and out of reach, else its size."""
    r = task.response
    if r.anchor_field is not None:
        point = getattr(r, r.anchor_field)
        if point.ref in ("fixed",) and not reachable(np.array([point.xy]))[0]:
            return r.anchor_field
    return r.size_field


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
