"""The registry of response kinds and what every kind is made of.

A response kind (circle, square, a LASA stroke, a push, ...) used to be spread over
the spec parser, the path planner, the metrics, the workspace and resource checks,
the teacher and the generator, each with its own ``isinstance`` chain. Here it is
one class in one module: a frozen dataclass whose fields are the spec's keys, typed
with :class:`FieldType` annotations that the parser reads (``Annotated[float,
Positive()]``), and whose methods are everything the pipeline asks of a kind. The
class is registered with :func:`register_kind` (or ``@KINDS.add``), in the style of
dm_control's ``@SUITE.add``; every caller dispatches through the class, so adding a
kind touches no other file (``docs/extending.md``).

This module imports nothing heavy: the spec parser reads it before any planning.
"""

from __future__ import annotations

import math
import typing
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import MISSING, dataclass, fields, is_dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

if TYPE_CHECKING:
    from gavagai.teacher.generate import _Draw
    from gavagai.teacher.responses import Plan
    from gavagai.teacher.spec import Task

__all__ = [
    "KINDS",
    "MAX_SPEED",
    "POINT_NAMES",
    "Attempt",
    "Choice",
    "FieldType",
    "KindRegistry",
    "LasaShape",
    "Number",
    "Point",
    "PointField",
    "Positive",
    "Response",
    "Speed",
    "register_kind",
]

#: Named points a response can refer to (or give ``[x, y]`` in the robot frame).
POINT_NAMES: tuple[str, ...] = ("origin", "object", "start")

#: The highest nominal hand speed a response may ask for (paper units per second):
#: the teacher's hand stays below about 2 units/s everywhere.
MAX_SPEED = 1.5


@dataclass(frozen=True)
class Point:
    """A point of a response: a named point of the context or a fixed robot-frame point.

    ``ref`` is "origin" (the robot frame's (0, 0)), "object", "start" (the hand's
    start) or "fixed" (then ``xy`` holds the robot-frame coordinates).
    """

    ref: str
    xy: tuple[float, float] = (0.0, 0.0)

    def resolve(self, start: np.ndarray, object_pos: np.ndarray) -> np.ndarray:
        """The point's robot-frame position in one episode."""
        if self.ref == "object":
            return np.asarray(object_pos, dtype=float).copy()
        if self.ref == "start":
            return np.asarray(start, dtype=float).copy()
        if self.ref == "origin":
            return np.zeros(2)
        return np.array(self.xy, dtype=float)


# ------------------------------------------------------------------ field types


@dataclass(frozen=True)
class FieldType:
    """How one response key is read from a spec and shown in ``docs/spec.md``.

    Put it in the field's annotation: ``radius: Annotated[float, Positive()] = 0.5``.
    ``parse(p, value, where)`` gets the spec parser (its ``number``, ``string``,
    ``point`` checks raise the spec's errors, naming ``where``); ``required`` keys
    must be given in a spec even where the Python class has a default. ``doc`` is
    the type and ``help`` the meaning, as the kind's table in ``docs/spec.md``
    shows them (:func:`gavagai.teacher.kinds.doc_table`).
    """

    doc: str = ""
    required: bool = False
    help: str = ""

    def parse(self, p: Any, value: Any, where: str) -> Any:
        raise NotImplementedError


@dataclass(frozen=True)
class Positive(FieldType):
    """A finite number > 0 (lengths, laps)."""

    doc: str = "number > 0"

    def parse(self, p: Any, value: Any, where: str) -> float:
        return p.positive(value, where)


@dataclass(frozen=True)
class Number(FieldType):
    """A finite number in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``)."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False

    def parse(self, p: Any, value: Any, where: str) -> float:
        return p.number(value, where, lo=self.lo, hi=self.hi, lo_open=self.lo_open)


@dataclass(frozen=True)
class Speed(Number):
    """A nominal mean hand speed in ``(0, MAX_SPEED]`` units/s."""

    doc: str = f"number in (0, {MAX_SPEED:g}]"
    help: str = "Nominal mean speed."
    lo: float | None = 0.0
    hi: float | None = MAX_SPEED
    lo_open: bool = True


@dataclass(frozen=True)
class Choice(FieldType):
    """One of a few strings."""

    choices: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not self.doc:
            object.__setattr__(self, "doc", " / ".join(f'`"{c}"`' for c in self.choices))

    def parse(self, p: Any, value: Any, where: str) -> str:
        return p.string(value, where, self.choices)


@dataclass(frozen=True)
class PointField(FieldType):
    """A :class:`Point`: ``"origin"``, ``"object"``, ``"start"`` or ``[x, y]``."""

    doc: str = "point"

    def parse(self, p: Any, value: Any, where: str) -> Point:
        return p.point(value, where)


@dataclass(frozen=True)
class LasaShape(FieldType):
    """The name of a LASA Handwriting Dataset shape (checked against the installed data)."""

    doc: str = "LASA shape name"

    def parse(self, p: Any, value: Any, where: str) -> str:
        p.string(value, where)
        from gavagai.teacher.lasa import check_shape

        return check_shape(value, p.source, where)


# ------------------------------------------------------------------ the kind


@dataclass(frozen=True)
class Attempt:
    """One reproduction to judge, as :func:`~gavagai.evaluation.metrics.reproduction_success`
    checked it: ``start`` and ``object_initial`` (2,), ``hand`` (T, 2) at ``rate_hz``;
    ``object_path``, ``demos`` and ``framed_hand`` as the caller gave them (None if not)."""

    start: np.ndarray
    object_initial: np.ndarray
    hand: np.ndarray
    object_path: np.ndarray | None
    demos: Sequence[np.ndarray] | None
    framed_hand: np.ndarray | None
    rate_hz: float


class Response:
    """Base of every response kind: what the pipeline asks of one.

    A kind is a frozen dataclass subclass with a ``kind`` name, a ``speed`` field
    (the nominal mean hand speed) and typed fields, registered with
    :func:`register_kind`. It implements:

    * :meth:`plan` and :meth:`nominal`: the teacher's path and the ideal figure;
    * :meth:`judge` and :attr:`thresholds`: its success metric (``docs/metrics.md``);
    * :meth:`workspace_points`, :attr:`anchor_field`, :attr:`size_field`: what the
      loader checks against the arm's reach and which key it names when it refuses;
    * :meth:`path_length` (and :meth:`max_mean_speed`): the duration estimate;
    * :attr:`touches_object`: whether the hand may touch the puck;
    * optionally :meth:`draw` and :meth:`true_framing`, for ``gavagai generate``.
    """

    kind: ClassVar[str]
    speed: float
    #: Whether the hand touches (and may move) the object in this response.
    touches_object: ClassVar[bool] = False
    #: The success thresholds, copied into every result (``docs/metrics.md``).
    thresholds: ClassVar[Mapping[str, float]] = {}
    #: A point field named in a refusal when it is fixed and out of reach.
    anchor_field: ClassVar[str | None] = None
    #: The field named when the response leaves the workspace otherwise.
    size_field: ClassVar[str] = ""
    #: Whether the teacher's demonstrations are, in distribution, unchanged by a
    #: rotation about the ``anchor_field`` point that turns the hand start with
    #: them: then a framing centred on that point and the same framing rotated
    #: towards the start are equally right (``metrics.equivalent_framings``).
    rotation_symmetric: ClassVar[bool] = False

    def plan(
        self,
        start: np.ndarray,
        object_pos: np.ndarray,
        rng: np.random.Generator,
        *,
        contact_offset: float,
    ) -> Plan:
        """The geometric path and its timing (:class:`gavagai.teacher.responses.Plan`)."""
        raise NotImplementedError

    def nominal(
        self, start: np.ndarray, object_pos: np.ndarray, *, contact_offset: float, step: float
    ) -> np.ndarray:
        """The ideal figure without human variation (see ``responses.nominal_shape``)."""
        raise NotImplementedError

    def judge(self, attempt: Attempt) -> tuple[dict, dict, dict]:
        """``(metrics, checks, thresholds)`` of one reproduction of this response."""
        raise NotImplementedError

    def workspace_points(self, task: Task) -> np.ndarray:
        """Points (N, 2) bounding everything the teacher's hand can do for ``task``."""
        raise NotImplementedError

    def path_length(self, task: Task) -> tuple[float, float]:
        """An upper estimate of the path length (units) and the tightest turn radius."""
        raise NotImplementedError

    def max_mean_speed(self, length: float) -> float:
        """The highest mean speed the teacher's timing allows on a path of ``length``
        beyond the turns and the nominal speed (no limit by default)."""
        return math.inf

    @classmethod
    def draw(cls, draw: _Draw, lasa_shapes: tuple[str, ...]) -> dict:
        """A random response table (TOML keys) for ``gavagai generate``, from ``draw``
        (:class:`gavagai.teacher.generate._Draw`: ``choice``, ``uniform``, ``anchor``)."""
        raise NotImplementedError

    @classmethod
    def true_framing(cls, table: Mapping[str, Any]) -> str:
        """The framing a drawn response table is defined in (ground truth)."""
        raise NotImplementedError

    @classmethod
    def drawable(cls) -> bool:
        """Whether ``gavagai generate`` can draw this kind."""
        return cls.draw.__func__ is not Response.draw.__func__


_HOOKS = ("plan", "nominal", "judge", "workspace_points", "path_length")


class KindRegistry(Mapping[str, type]):
    """Kind name -> its :class:`Response` class, in registration order."""

    def __init__(self) -> None:
        self._items: dict[str, type] = {}
        self._fields: dict[str, dict[str, FieldType]] = {}

    def __getitem__(self, name: str) -> type:
        try:
            return self._items[name]
        except KeyError:
            raise KeyError(f"unknown response kind {name!r}; known: {list(self._items)}") from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def add(self, cls: type) -> type:
        """Register a kind (a class decorator); a name registers once (``ValueError``)."""
        name = getattr(cls, "kind", None)
        if not isinstance(name, str) or not name.strip() or name != name.strip():
            raise ValueError(f"{cls.__name__}: kind must be a name without spaces, got {name!r}")
        if name in self._items:
            raise ValueError(f"response kind {name!r} is already registered")
        if not (isinstance(cls, type) and issubclass(cls, Response) and is_dataclass(cls)):
            raise ValueError(f"kind {name!r}: expected a dataclass subclass of Response")
        if not cls.__dataclass_params__.frozen:
            raise ValueError(f"kind {name!r}: the dataclass must be frozen")
        missing = [h for h in _HOOKS if getattr(cls, h) is getattr(Response, h)]
        if missing:
            raise ValueError(f"kind {name!r}: implement {', '.join(missing)}")
        types = _field_types(cls)
        if "speed" not in types:
            raise ValueError(f"kind {name!r}: needs a speed field (the nominal mean speed)")
        if not cls.size_field or cls.size_field not in types:
            raise ValueError(f"kind {name!r}: size_field must name one of its fields")
        self._items[name] = cls
        self._fields[name] = types
        return cls

    def fields(self, name: str) -> dict[str, FieldType]:
        """The kind's spec keys (in field order) and how each is read."""
        return dict(self._fields[name])

    def remove(self, name: str) -> type:
        """Unregister ``name`` (for tests that register a kind of their own)."""
        del self._fields[name]
        return self._items.pop(name)


def _field_types(cls: type) -> dict[str, FieldType]:
    """Each dataclass field's :class:`FieldType`, read from its ``Annotated`` type."""
    hints = typing.get_type_hints(cls, include_extras=True)
    out = {}
    for f in fields(cls):
        found = [m for m in getattr(hints[f.name], "__metadata__", ()) if isinstance(m, FieldType)]
        if len(found) != 1:
            raise ValueError(
                f"kind {cls.kind!r}: field {f.name!r} needs one FieldType in its annotation "
                "(e.g. Annotated[float, Positive()])"
            )
        if f.default is MISSING and f.default_factory is MISSING and not found[0].required:
            raise ValueError(f"kind {cls.kind!r}: field {f.name!r} needs a default or required")
        out[f.name] = found[0]
    return out


#: The one registry of response kinds.
KINDS = KindRegistry()


def register_kind(cls: type) -> type:
    """Register a response kind: ``@register_kind`` above its dataclass (see :class:`Response`)."""
    return KINDS.add(cls)
