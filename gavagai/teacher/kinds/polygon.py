"""``square`` and ``triangle``: regular polygons placed by a corner (or centre) at a point."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Annotated, ClassVar

import numpy as np

from gavagai.evaluation import shapes
from gavagai.teacher.kinds.base import (
    Attempt,
    Choice,
    Point,
    PointField,
    Positive,
    Speed,
    register_kind,
)
from gavagai.teacher.kinds.figures import CLOSED, ClosedFigure, Direction, Laps, closed_common
from gavagai.teacher.kinds.figures import figure_part as _figure_part
from gavagai.teacher.responses import nominal_shape, segment

if TYPE_CHECKING:
    from gavagai.teacher.generate import _Draw

__all__ = ["POLYGON", "SQUARE_CORNERS", "TRIANGLE_CORNERS", "Polygon", "Square", "Triangle"]

SQUARE_CORNERS: tuple[str, ...] = ("center", "bottom-left", "bottom-right", "top-left", "top-right")
TRIANGLE_CORNERS: tuple[str, ...] = ("center", "bottom-left", "bottom-right", "top")
_SQRT3 = np.sqrt(3.0)

#: Square and triangle thresholds (relative to the asked side).
POLYGON: dict[str, float] = {
    **CLOSED,
    "distance_p90_rel_max": 0.2,
    "coverage_tol_rel": 0.15,
    "coverage_min": 0.9,
    "corner_score_min": 0.5,
}

_AT = Annotated[Point, PointField(help="Where that point goes.")]


class Polygon(ClosedFigure):
    """A regular polygon of ``side`` whose ``corner`` is placed at ``at``; subclasses
    give the corners (ccw, from the bottom-left) and where each named point is."""

    side: float
    corner: str
    at: Point
    thresholds: ClassVar[dict[str, float]] = POLYGON
    anchor_field: ClassVar[str] = "at"
    size_field: ClassVar[str] = "side"

    def corners(self, a: float) -> tuple[np.ndarray, dict[str, tuple[float, float]]]:
        """The corners of the polygon of side ``a`` and the offset of each named point."""
        raise NotImplementedError

    @property
    def inradius(self) -> float:
        """The radius of the inscribed circle (the entry band's unit)."""
        raise NotImplementedError

    def shape(self, scale: float, wobble, step: float) -> np.ndarray:
        a = self.side * scale
        corners, offsets = self.corners(a)
        corners = corners - np.array(offsets[self.corner], dtype=float)
        if self.direction == "cw":
            corners = corners[::-1]
        edges = [
            segment(corners[i], corners[(i + 1) % len(corners)], step)[:-1]
            for i in range(len(corners))
        ]
        return np.concatenate(edges)

    def probe(self) -> Polygon:
        return type(self)(side=self.side, corner=self.corner, at=Point("origin"))

    def judge(self, attempt: Attempt) -> tuple[dict, dict, dict]:
        """Distance to the ideal outline, its coverage, corners and orientation, and the
        closed figures' direction, laps and drift checks (``docs/metrics.md``)."""
        start, obj, hand = attempt.start, attempt.object_initial, attempt.hand
        side = float(self.side)
        nominal = nominal_shape(self, start, obj, step=0.005 * side)
        outline = shapes.resample(nominal, step=0.005 * side)  # the closed outline, evenly
        centroid = outline[:-1].mean(axis=0)  # regular polygon: perimeter = area centroid
        h = 0.005 * side
        dist = shapes.distance_to_polyline(hand, nominal, h)
        i0 = _figure_part(dist, POLYGON["entry_band"] * self.inradius)
        part = hand[i0:]
        even = shapes.resample(part, step=0.01 * side)
        d_part = shapes.distance_to_polyline(even, nominal, h)
        covered = (
            shapes.distance_to_polyline(outline[:-1], part, h) <= POLYGON["coverage_tol_rel"] * side
        )
        corner = _corner_score(even, outline[:-1], centroid)
        perimeter = float(shapes.arclength(nominal)[-1])
        mean_size = float(np.mean(np.linalg.norm(outline[:-1] - centroid, axis=1)))
        area = shapes.signed_area(even)
        metrics = {
            "distance_mean_rel": float(np.mean(d_part) / side),
            "distance_p90_rel": float(np.quantile(d_part, 0.9) / side),
            "coverage": float(np.mean(covered)),
            "corner_score": corner,
            "centre_error_rel": float(np.linalg.norm(even.mean(axis=0) - centroid) / side),
            "signed_area": area,
            "path_laps": float(shapes.arclength(part)[-1] / perimeter),
            "approach_samples": int(i0),
        }
        want = 1.0 if self.direction == "ccw" else -1.0
        checks = {
            "distance": metrics["distance_p90_rel"] <= POLYGON["distance_p90_rel_max"],
            "coverage": metrics["coverage"] >= POLYGON["coverage_min"],
            "corners": corner >= POLYGON["corner_score_min"],
            "orientation": bool(np.sign(area) == want),
        }
        thresholds = dict(POLYGON)
        closed_common(part, centroid, mean_size, self, checks, metrics, thresholds)
        return metrics, checks, thresholds

    @classmethod
    def draw_placement(cls, draw: _Draw) -> dict:
        return {
            "side": draw.uniform(*cls.draw_size),
            "corner": draw.choice(cls.corner_names),
            "at": draw.anchor(),
        }


def _corner_score(even: np.ndarray, outline: np.ndarray, centroid: np.ndarray) -> float:
    """The reproduction's radial profile about its own centre, projected on the nominal
    figure's: 1 for the asked polygon, 0 for a circle, < 0 turned by a half-corner."""
    prof_r, seen_r = shapes.radial_profile(even, even.mean(axis=0))
    prof_n, _ = shapes.radial_profile(outline, centroid)
    both = seen_r & np.isfinite(prof_n)
    return float(np.sum(prof_r[both] * prof_n[both]) / max(np.sum(prof_n[both] ** 2), 1e-12))


@register_kind
@dataclass(frozen=True)
class Square(Polygon):
    """A square of ``side`` whose ``corner`` ("center" or a corner) is at ``at``."""

    kind: ClassVar[str] = "square"
    perimeter_per_size: ClassVar[float] = 4.0
    draw_size: ClassVar[tuple[float, float]] = (0.3, 1.0)
    corner_names: ClassVar[tuple[str, ...]] = SQUARE_CORNERS

    side: Annotated[float, Positive(help="Side length.")] = 0.5
    corner: Annotated[
        str, Choice(choices=SQUARE_CORNERS, help="Which point of the square is placed at `at`.")
    ] = "center"
    at: _AT = field(default_factory=lambda: Point("object"))
    direction: Direction = "ccw"
    laps: Laps = 2.0
    speed: Annotated[float, Speed()] = 1.0

    def corners(self, a: float) -> tuple[np.ndarray, dict[str, tuple[float, float]]]:
        corners = np.array([[0, 0], [a, 0], [a, a], [0, a]], dtype=float)  # ccw from bottom-left
        offsets = {
            "center": (a / 2, a / 2),
            "bottom-left": (0, 0),
            "bottom-right": (a, 0),
            "top-right": (a, a),
            "top-left": (0, a),
        }
        return corners, offsets

    @property
    def inradius(self) -> float:
        return float(self.side) / 2


@register_kind
@dataclass(frozen=True)
class Triangle(Polygon):
    """An equilateral triangle, apex away from the robot, whose ``corner`` is at ``at``."""

    kind: ClassVar[str] = "triangle"
    perimeter_per_size: ClassVar[float] = 3.0
    draw_size: ClassVar[tuple[float, float]] = (0.4, 1.2)
    corner_names: ClassVar[tuple[str, ...]] = TRIANGLE_CORNERS

    side: Annotated[float, Positive(help="Side length.")] = 0.8
    corner: Annotated[
        str,
        Choice(
            choices=TRIANGLE_CORNERS,
            help='Which point is placed at `at` (`"center"`: the centroid, `"top"`: the apex).',
        ),
    ] = "center"
    at: _AT = field(default_factory=lambda: Point("object"))
    direction: Direction = "ccw"
    laps: Laps = 2.0
    speed: Annotated[float, Speed()] = 1.0

    def corners(self, a: float) -> tuple[np.ndarray, dict[str, tuple[float, float]]]:
        corners = np.array([[0, 0], [a, 0], [a / 2, a * _SQRT3 / 2]])  # ccw, apex away
        offsets = {
            "center": (a / 2, a * _SQRT3 / 6),
            "bottom-left": (0, 0),
            "bottom-right": (a, 0),
            "top": (a / 2, a * _SQRT3 / 2),
        }
        return corners, offsets

    @property
    def inradius(self) -> float:
        return float(self.side) / (2 * math.sqrt(3.0))
