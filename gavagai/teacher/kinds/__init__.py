"""Response kinds: one module per kind, one registry (:data:`KINDS`).

Each kind is a frozen dataclass registered with :func:`register_kind`; its typed
fields are the spec's keys and its methods are everything the pipeline needs (the
teacher's path, the ideal figure, the success metric and its thresholds, the
workspace and duration checks, whether the hand touches the object, the
generator's draw). The built-in kinds, in the order specs and docs list them:

========  ==============================  ==========================
kind      class                           module
========  ==============================  ==========================
circle    :class:`Circle`                 ``kinds/circle.py``
square    :class:`Square`                 ``kinds/polygon.py``
triangle  :class:`Triangle`               ``kinds/polygon.py``
lasa      :class:`Lasa`                   ``kinds/lasa.py``
push      :class:`Push`                   ``kinds/push.py``
reach     :class:`Reach`                  ``kinds/reach.py``
========  ==============================  ==========================

Closed figures share ``kinds/figures.py``; path helpers are in
``gavagai/teacher/responses.py``, measurement helpers in
``gavagai/evaluation/shapes.py``. How to add a kind: ``docs/extending.md``.
"""

from __future__ import annotations

from dataclasses import MISSING, fields

from gavagai.teacher.kinds.base import (
    KINDS,
    MAX_SPEED,
    POINT_NAMES,
    Attempt,
    Choice,
    FieldType,
    KindRegistry,
    LasaShape,
    Number,
    Point,
    PointField,
    Positive,
    Response,
    Speed,
    register_kind,
)

# The built-in kinds register themselves on import, in this order.
from gavagai.teacher.kinds.circle import Circle  # isort: skip
from gavagai.teacher.kinds.polygon import Square, Triangle  # isort: skip
from gavagai.teacher.kinds.lasa import Lasa  # isort: skip
from gavagai.teacher.kinds.push import Push  # isort: skip
from gavagai.teacher.kinds.reach import Reach  # isort: skip

__all__ = [
    "KINDS",
    "MAX_SPEED",
    "POINT_NAMES",
    "Attempt",
    "Choice",
    "Circle",
    "FieldType",
    "KindRegistry",
    "Lasa",
    "LasaShape",
    "Number",
    "Point",
    "PointField",
    "Positive",
    "Push",
    "Reach",
    "Response",
    "Speed",
    "Square",
    "Triangle",
    "doc_table",
    "register_kind",
]


def _show_default(value) -> str:
    if isinstance(value, Point):
        return (
            f'`"{value.ref}"`' if value.ref != "fixed" else f"`[{value.xy[0]:g}, {value.xy[1]:g}]`"
        )
    if isinstance(value, str):
        return f'`"{value}"`'
    return f"`{value!r}`"


def doc_table(name: str) -> str:
    """The markdown table of kind ``name``'s keys (type, default, meaning), as
    ``docs/spec.md`` shows it (a test keeps the docs equal to it)."""
    cls = KINDS[name]
    rows = ["| key | type | default | meaning |", "|---|---|---|---|"]
    for f in fields(cls):
        t = KINDS.fields(name)[f.name]
        if t.required:
            default = "**required**"
        else:
            value = f.default if f.default is not MISSING else f.default_factory()
            default = _show_default(value)
        rows.append(f"| `{f.name}` | {t.doc} | {default} | {t.help} |")
    return "\n".join(rows)
