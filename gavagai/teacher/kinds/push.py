"""``push``: go behind the object and push it along a heading.

The only built-in kind whose hand touches the puck: the body simulates the contact
(``Physics.set_object_contact``) and the success metric reads where the object went.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated, Any, ClassVar

import numpy as np

from gavagai.errors import bad_argument
from gavagai.evaluation import shapes
from gavagai.teacher import workspace as W
from gavagai.teacher.kinds.base import Attempt, Choice, Positive, Response, Speed, register_kind
from gavagai.teacher.responses import (
    ROT_SD,
    SIZE_JITTER,
    STEP,
    Plan,
    arclength,
    draw_speed,
    resample,
    rot,
    segment,
)

if TYPE_CHECKING:
    from gavagai.teacher.generate import _Draw
    from gavagai.teacher.spec import Task

__all__ = ["PUSH", "PUSH_HEADINGS", "Push"]

PUSH_HEADINGS: tuple[str, ...] = ("away", "from-start")

#: Push thresholds.
PUSH: dict[str, float] = {
    "angle_error_max_deg": 30.0,
    "progress_min": 0.5,
    "progress_max": 2.0,
}

#: How far (units) the hand's centre stays from the puck's centre on its way round
#: to behind it: the hand (radius 0.12 units) touches the puck (0.24) at 0.36
#: (``models/planar_arm.xml``, tested in tests/test_body.py), and smoothing the
#: corners (``sigma`` 0.04) cuts them by less than the other 0.09.
CLEARANCE = 0.45


#: Where the way round ends, behind the planned contact (units): the hand comes in
#: from the side there and turns, and the turn's rounding must be over before it
#: touches the puck 0.16 units before the planned contact (a runway of 0.25 left
#: 0.09, and a replayed demonstration of development seed 13 cut the corner into
#: the puck, pushing it 37 degrees off).
DETOUR_RUNWAY = 0.5


_DISTANCE_HELP = (
    "How far the hand moves after contact, i.e. how far the object is pushed if it does not slip."
)
_HEADING_HELP = (
    'Push direction: `"away"` is +y (away from the robot, the same in every demonstration, '
    'so the push looks alike in the object frame); `"from-start"` is the direction from the '
    "hand start to the object."
)


def _knocks(start, runway, obj, u) -> bool:
    """Whether the straight way from ``start`` to ``runway`` would first meet the
    object from a side that sends it off the heading ``u`` by more than the push
    judge allows (``angle_error_max_deg``). Where the way enters the
    :data:`CLEARANCE` circle round the object, the object would be pushed along
    the normal there. A way coming in from behind meets it along ``u``; one from
    the side, or from ahead, knocks it sideways. A start inside the circle
    keeps the straight way (there is no way round).
    """
    d, f = runway - start, start - obj
    a, b, c = float(d @ d), 2.0 * float(f @ d), float(f @ f) - CLEARANCE**2
    disc = b * b - 4.0 * a * c
    if c <= 0.0 or a <= 0.0 or disc < 0.0:
        return False
    t = (-b - math.sqrt(disc)) / (2.0 * a)
    if not 0.0 <= t <= 1.0:
        return False
    normal = obj - (start + t * d)
    cos = float(normal @ u) / max(float(np.linalg.norm(normal)), 1e-12)
    return cos < math.cos(math.radians(PUSH["angle_error_max_deg"]))


def _around(start: np.ndarray, obj: np.ndarray, runway: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The way from ``start`` to ``runway`` (behind ``obj`` along the heading ``u``)
    that keeps :data:`CLEARANCE` from the object: beside it on the start's side,
    then behind it (a start in line ahead steps aside first). A start within the
    clearance keeps the straight way."""
    n = np.array([-u[1], u[0]])
    along, side = float((start - obj) @ u), float((start - obj) @ n)
    if max(abs(along), abs(side)) < CLEARANCE:
        return np.array([start, runway])  # no way round: the hand starts at the puck
    sign = 1.0 if side >= 0 else -1.0
    beside_runway = runway + sign * CLEARANCE * n
    if abs(side) >= CLEARANCE:  # the straight line to beside the runway stays clear
        return np.array([start, beside_runway, runway])
    beside_start = obj + along * u + sign * CLEARANCE * n  # in line ahead: step aside first
    return np.array([start, beside_start, beside_runway, runway])


@register_kind
@dataclass(frozen=True)
class Push(Response):
    """Go behind the object and push it ``distance`` along ``heading``."""

    kind: ClassVar[str] = "push"
    touches_object: ClassVar[bool] = True
    thresholds: ClassVar[dict[str, float]] = PUSH
    size_field: ClassVar[str] = "distance"

    distance: Annotated[float, Positive(help=_DISTANCE_HELP)] = 0.5
    heading: Annotated[str, Choice(choices=PUSH_HEADINGS, help=_HEADING_HELP)] = "away"
    speed: Annotated[float, Speed()] = 0.6

    def heading_vector(self, start: np.ndarray, obj: np.ndarray) -> np.ndarray:
        """The unit push direction in this context."""
        if self.heading == "away":
            return np.array([0.0, 1.0])
        d = obj - start
        n = float(np.linalg.norm(d))
        return d / n if n > 1e-9 else np.array([0.0, 1.0])

    def geometry(self, start, object_pos, contact_offset: float, heading_noise=0.0, scale=1.0):
        """Heading, the way to behind the object (from the start to the runway, where
        the hand lines up), contact and end points."""
        u = rot(heading_noise) @ self.heading_vector(start, object_pos)
        contact = object_pos - contact_offset * u
        # The hand lines up behind the object before touching it, over up to 0.25 units
        # (less when it starts closer, rather than backing up in a hairpin).
        runway = contact - float(np.clip(0.5 * (contact - start) @ u, 0.0, 0.25)) * u
        end = contact + self.distance * scale * u
        way = np.array([start, runway])
        if _knocks(start, runway, object_pos, u):
            way = _around(start, object_pos, contact - DETOUR_RUNWAY * u, u)
        return u, way, contact, end

    def plan(
        self,
        start: np.ndarray,
        object_pos: np.ndarray,
        rng: np.random.Generator,
        *,
        contact_offset: float,
    ) -> Plan:
        _u, way, contact, end = self.geometry(
            start,
            object_pos,
            contact_offset,
            heading_noise=rng.normal(0.0, ROT_SD),
            scale=rng.uniform(1.0 - SIZE_JITTER, 1.0 + SIZE_JITTER),
        )
        gap = float(np.linalg.norm(way[1] - start))
        legs = [segment(start, way[1], STEP, bow=rng.normal(0.0, 0.05) * gap)]
        legs += [segment(a, b, STEP) for a, b in zip(way[1:], [*way[2:], contact], strict=True)]
        c = segment(contact, end, STEP)
        points = np.concatenate([leg[:-1] for leg in legs] + [c])
        s = arclength(points)
        s_contact = s[sum(len(leg) - 1 for leg in legs)]
        base = np.where(s < s_contact, 1.0, 0.7)  # pushing is slower than reaching
        base = base * (1.0 - 0.5 * np.exp(-(((s - s_contact) / 0.15) ** 2)))  # slow at contact
        return Plan(
            points=points,
            base=base,
            v_mean=draw_speed(rng, self.speed),
            sigma=0.04,
            noise=0.005,
            fade=max(gap, 0.2),
        )

    def nominal(
        self, start: np.ndarray, object_pos: np.ndarray, *, contact_offset: float, step: float
    ) -> np.ndarray:
        """The way to behind the object (round it where needed), and the push itself."""
        _, way, contact, end = self.geometry(start, object_pos, contact_offset)
        return resample(np.vstack([way, contact, end]), step)[0]

    def judge(self, attempt: Attempt) -> tuple[dict, dict, dict]:
        """Where the object went: its direction and distance against the asked push."""
        if attempt.object_path is None:
            raise bad_argument("object_path", "a push is judged by where the object went")
        path = shapes.as_path(attempt.object_path, "object_path")
        obj = attempt.object_initial
        u = self.heading_vector(attempt.start, obj)
        disp = path[-1] - obj
        moved = float(np.linalg.norm(disp))
        if moved > 1e-9:
            cos = float(np.clip(disp @ u / moved, -1.0, 1.0))
            angle = math.degrees(math.acos(cos))
        else:
            angle = 180.0
        progress = float(disp @ u / self.distance)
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

    def workspace_points(self, task: Task) -> np.ndarray:
        """Contact, runway and end for headings turned by the rotation bound, and the
        approach's bow."""
        starts, objects = W.paired_points(task)
        if self.heading == "away":
            u = np.broadcast_to([0.0, 1.0], objects.shape)
        else:
            d = objects - starts
            n = np.linalg.norm(d, axis=1, keepdims=True)
            u = np.where(n > 1e-9, d / np.maximum(n, 1e-9), [0.0, 1.0])
        out = []
        for a in (-W.ROT_BOUND, 0.0, W.ROT_BOUND):
            ua = u @ rot(a).T
            na = ua @ rot(np.pi / 2).T
            contact = objects - 0.2 * ua
            runway = contact - 0.25 * ua
            out += [contact, runway, contact + self.distance * (1 + W.SIZE_BOUND) * ua]
            out.append(W.bowed(starts, runway, 4 * 0.05))
            if self.heading == "away":  # the way round the object (_around), either side
                ahead = objects + np.sum((starts - objects) * ua, axis=1, keepdims=True) * ua
                back = contact - DETOUR_RUNWAY * ua
                out += [p + sign * CLEARANCE * na for p in (back, ahead) for sign in (-1, 1)]
                out.append(back)
        return np.concatenate(out)

    def path_length(self, task: Task) -> tuple[float, float]:
        starts, objects = W.paired_points(task)
        gap = float(np.linalg.norm(objects - starts, axis=1).max())
        # _around's legs at most, where some pair of the regions' anchors goes round
        way_round = any(
            len(self.geometry(a, b, 0.2)[1]) > 2 for a, b in zip(starts, objects, strict=True)
        )
        detour = 3 * CLEARANCE + 2 * DETOUR_RUNWAY if way_round else 0.0
        return gap + detour + 0.45 + 1.08 * self.distance, 0.25

    @classmethod
    def draw(cls, draw: _Draw, lasa_shapes: tuple[str, ...]) -> dict:
        return {
            "kind": "push",
            "distance": draw.uniform(0.3, 0.9),
            "heading": draw.choice(PUSH_HEADINGS),
            "speed": draw.uniform(0.4, 0.8),
        }

    @classmethod
    def true_framing(cls, table: Mapping[str, Any]) -> str:
        """Away from the robot: the object's frame; from the start: start-object."""
        return "object" if table["heading"] == "away" else "start-object"
