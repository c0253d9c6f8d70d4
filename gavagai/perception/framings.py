"""Framings: the coordinate systems in which the learner may see its hand.

A framing maps the hand position (robot frame) to a state, given the episode's
context (the object's and the hand start's positions at the start of the
episode), and maps hand velocities to and from that frame. The paper's framings
are translations (robot, object, start) and the concatenation robot+object; a
framing may also rotate.

:data:`FRAMINGS` is the one registry of framings: name, maths, complexity and a
one-line doc. The spec's list of names (``gavagai.teacher.spec.FRAMINGS``), the
learner's tie-break between framings and the docs all read it. A new framing is
one registration, in the style of dm_control's ``@SUITE.add``::

    @FRAMINGS.add("midway", complexity=1.0)
    def midway(obj, start):
        '''Centred midway between the object and the hand start.'''
        return (np.asarray(obj) + np.asarray(start)) / 2

The object's position in a framing is its position when the context was set up
(the start of the episode), not its current one: a push moves the object, and a
frame riding on it would make every pushing state look alike.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = [
    "FRAMINGS",
    "NAMES",
    "Framing",
    "FramingRegistry",
    "get_framing",
    "is_builtin",
    "register_framing",
]

Point = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Framing:
    """A named coordinate system: ``origin(obj, start)`` and ``axes(obj, start)``.

    ``axes`` returns a 2x2 matrix whose rows are the frame's unit axes in the robot
    frame (identity for pure translations). ``concat`` names framings whose states
    are stacked side by side (robot+object). ``complexity`` says how much of the
    context the framing depends on (0 for the robot frame, 1 for one context
    point, more for concatenations and rotations): the default learner's
    tie-break between framings the data cannot tell apart prefers the simpler one.
    """

    name: str
    origin: Point | None = None
    axes: Point | None = None
    concat: tuple[str, ...] = ()
    complexity: float = 0.0
    doc: str = ""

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
        o = np.zeros(2) if self.origin is None else np.asarray(self.origin(obj, start), float)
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


class FramingRegistry(Mapping[str, Framing]):
    """Name -> :class:`Framing`, in registration order; unknown names raise ``KeyError``."""

    def __init__(self) -> None:
        self._items: dict[str, Framing] = {}

    def __getitem__(self, name: str) -> Framing:
        try:
            return self._items[name]
        except KeyError:
            raise KeyError(f"unknown framing {name!r}; known: {list(self._items)}") from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def register(self, framing: Framing) -> Framing:
        """Add ``framing``; a name may be registered once (``ValueError`` otherwise)."""
        name = framing.name
        if not isinstance(name, str) or not name.strip() or name != name.strip():
            raise ValueError(f"a framing name is a non-empty string without spaces, got {name!r}")
        if name in self._items:
            raise ValueError(f"framing {name!r} is already registered")
        if not (isinstance(framing.complexity, int | float) and math.isfinite(framing.complexity)):
            raise ValueError(f"framing {name!r}: complexity must be a finite number")
        if framing.complexity < 0:
            raise ValueError(f"framing {name!r}: complexity must be >= 0")
        if not framing.doc.strip():
            raise ValueError(f"framing {name!r}: give a one-line doc")
        for part in framing.concat:
            if part not in self._items or self._items[part].concat:
                raise ValueError(f"framing {name!r}: {part!r} is not a registered plain framing")
        if framing.concat and (framing.origin is not None or framing.axes is not None):
            raise ValueError(f"framing {name!r}: a concatenation has no origin or axes of its own")
        self._items[name] = framing
        return framing

    def add(
        self, name: str, *, complexity: float, axes: Point | None = None, doc: str | None = None
    ) -> Callable[[Point], Point]:
        """Decorator: register the decorated ``origin(obj, start)`` as framing ``name``.

        ``doc`` defaults to the first line of the function's docstring.
        """

        def decorate(origin: Point) -> Point:
            text = doc if doc is not None else (origin.__doc__ or "").strip().split("\n")[0]
            self.register(Framing(name, origin, axes, complexity=complexity, doc=text))
            return origin

        return decorate

    def remove(self, name: str) -> Framing:
        """Unregister ``name`` (for tests that register a framing of their own)."""
        if any(name in f.concat for f in self._items.values()):
            raise ValueError(f"framing {name!r} is part of a concatenation")
        return self._items.pop(name)


class _Names(Sequence[str]):
    """A live, read-only view of the registered names (what specs may name)."""

    def __init__(self, registry: FramingRegistry) -> None:
        self._registry = registry

    def __getitem__(self, i):
        return tuple(self._registry)[i]

    def __len__(self) -> int:
        return len(self._registry)

    def __contains__(self, name: object) -> bool:
        return name in self._registry._items

    def __repr__(self) -> str:
        return repr(tuple(self._registry))


#: The one registry of framings.
FRAMINGS = FramingRegistry()
#: Their names, live: a framing registered later is in it.
NAMES: Sequence[str] = _Names(FRAMINGS)


def register_framing(
    name: str,
    *,
    complexity: float,
    doc: str,
    origin: Point | None = None,
    axes: Point | None = None,
    concat: Sequence[str] = (),
) -> Framing:
    """Register a framing (the functional form of :meth:`FramingRegistry.add`)."""
    return FRAMINGS.register(
        Framing(name, origin, axes, tuple(concat), complexity=complexity, doc=doc)
    )


def get_framing(name: str) -> Framing:
    """The registered framing ``name`` (``KeyError`` naming the known ones otherwise)."""
    return FRAMINGS[name]


def _axes_towards_start(target: Point) -> Point:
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


def _start(obj: np.ndarray, start: np.ndarray) -> np.ndarray:
    return np.asarray(start, float)


register_framing("robot", complexity=0.0, doc="absolute, the robot frame (paper f_1 / f_r)")
register_framing(
    "object", origin=_object, complexity=1.0, doc="centred on the object (paper f_2 / f_o)"
)
register_framing(
    "start", origin=_start, complexity=1.0, doc="centred on the hand's start (paper f_s)"
)
register_framing(
    "robot+object",
    concat=("robot", "object"),
    complexity=2.0,
    doc="robot and object framings concatenated (paper f_3, experiment 1)",
)
# Beyond the paper: a frame centred on a target with its first axis through the
# hand's start. Reaching the target from any side is then the same movement
# (along -x from (d, 0) to (0, 0)), which no translation framing can express: the
# cure the paper itself names for its never-grouped task 7 ("a coordinate system
# with one axis intersecting the starting position and the point (0, 0)").
# A rotation makes a framing more complex than a translation by one step.
register_framing(
    "start-origin",
    origin=_origin,
    axes=_axes_towards_start(_origin),
    complexity=2.0,
    doc="centred on the robot's (0, 0), first axis pointing to the hand's start",
)
register_framing(
    "start-object",
    origin=_object,
    axes=_axes_towards_start(_object),
    complexity=3.0,
    doc="centred on the object, first axis pointing to the hand's start",
)

#: The framings this module registers on import: every process has them.
_BUILTIN = dict(FRAMINGS.items())


def is_builtin(name: str) -> bool:
    """Whether ``name`` is a framing this module registers (the same in every
    process, so a worker process may look it up by name), not one registered
    at run time."""
    return name in FRAMINGS and _BUILTIN.get(name) is FRAMINGS[name]
