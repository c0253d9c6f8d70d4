"""Framings: the coordinate systems in which the learner may see its hand.

A framing maps the hand position (robot frame) to a state, given the episode's
context (the object's and the hand start's positions at the start of the
episode), and maps hand velocities to and from that frame. The paper's framings
are translations (robot, object, start) and the concatenation robot+object; a
framing may also rotate (see ``FRAMINGS`` for the one registry of names).

The object's position in a framing is its position when the context was set up
(the start of the episode), not its current one: a push moves the object, and a
frame riding on it would make every pushing state look alike.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Framing:
    """A named coordinate system: ``origin(obj, start)`` and ``axes(obj, start)``.

    ``axes`` returns a 2x2 matrix whose rows are the frame's unit axes in the robot
    frame (identity for pure translations). ``concat`` names framings whose states
    are stacked side by side (robot+object).
    """

    name: str
    origin: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
    axes: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
    concat: tuple[str, ...] = ()

    @property
    def dim(self) -> int:
        return 2 * max(1, len(self.concat))

    def _rot(self, obj, start) -> np.ndarray:
        return np.eye(2) if self.axes is None else self.axes(obj, start)

    def states(self, hand: np.ndarray, obj: np.ndarray, start: np.ndarray) -> np.ndarray:
        """Hand positions (T, 2) in this framing: (T, dim)."""
        hand = np.asarray(hand, float)
        if self.concat:
            return np.concatenate([FRAMINGS[n].states(hand, obj, start) for n in self.concat], 1)
        o = np.zeros(2) if self.origin is None else self.origin(obj, start)
        return (hand - o) @ self._rot(obj, start).T

    def velocities(self, vel: np.ndarray, obj: np.ndarray, start: np.ndarray) -> np.ndarray:
        """Hand velocities (T, 2) expressed along this framing's axes."""
        if self.concat:
            return FRAMINGS[self.concat[0]].velocities(vel, obj, start)
        return np.asarray(vel, float) @ self._rot(obj, start).T

    def velocity_to_robot(self, vel: np.ndarray, obj: np.ndarray, start: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`velocities`: a velocity in this framing, in the robot frame."""
        if self.concat:
            return FRAMINGS[self.concat[0]].velocity_to_robot(vel, obj, start)
        return np.asarray(vel, float) @ self._rot(obj, start)


FRAMINGS: dict[str, Framing] = {
    "robot": Framing("robot"),
    "object": Framing("object", origin=lambda obj, start: np.asarray(obj, float)),
    "start": Framing("start", origin=lambda obj, start: np.asarray(start, float)),
}
FRAMINGS["robot+object"] = Framing("robot+object", concat=("robot", "object"))


def _axes_towards_start(target: Callable[[np.ndarray, np.ndarray], np.ndarray]):
    """Rows: the unit vector from ``target`` to the start, and its left normal."""

    def axes(obj: np.ndarray, start: np.ndarray) -> np.ndarray:
        d = np.asarray(start, float) - target(obj, start)
        n = float(np.hypot(*d))
        if n < 1e-9:  # start on the target: no direction to align with
            return np.eye(2)
        e1 = d / n
        return np.array([e1, [-e1[1], e1[0]]])

    return axes


def _origin(obj: np.ndarray, start: np.ndarray) -> np.ndarray:
    return np.zeros(2)


def _object(obj: np.ndarray, start: np.ndarray) -> np.ndarray:
    return np.asarray(obj, float)


# Beyond the paper: a frame centred on a target with its first axis through the
# hand's start. Reaching the target from any side is then the same movement
# (along -x from (d, 0) to (0, 0)), which no translation framing can express: the
# cure the paper itself names for its never-grouped task 7 ("a coordinate system
# with one axis intersecting the starting position and the point (0, 0)").
# General in the target: "start-origin" (the robot's (0, 0)), "start-object".
FRAMINGS["start-origin"] = Framing(
    "start-origin", origin=_origin, axes=_axes_towards_start(_origin)
)
FRAMINGS["start-object"] = Framing(
    "start-object", origin=_object, axes=_axes_towards_start(_object)
)


def get_framing(name: str) -> Framing:
    try:
        return FRAMINGS[name]
    except KeyError:
        raise KeyError(f"unknown framing {name!r}; known: {sorted(FRAMINGS)}") from None
