"""``circle``: go ``laps`` times around a point at a radius."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Annotated, ClassVar

import numpy as np

from gavagai.evaluation import shapes
from gavagai.teacher.kinds.base import Attempt, Point, PointField, Positive, Speed, register_kind
from gavagai.teacher.kinds.figures import CLOSED, ClosedFigure, Direction, Laps, closed_common
from gavagai.teacher.kinds.figures import figure_part as _figure_part

if TYPE_CHECKING:
    from gavagai.teacher.generate import _Draw

__all__ = ["CIRCLE", "Circle"]

#: Circle thresholds (relative to the asked radius).
CIRCLE: dict[str, float] = {
    **CLOSED,
    "centre_error_rel_max": 0.25,
    "radius_error_rel_max": 0.25,
    "shape_band": 0.15,  # fit and roundness from where the hand is within 0.15 r of its circle
    "roundness_max": 0.07,
}


@register_kind
@dataclass(frozen=True)
class Circle(ClosedFigure):
    """Go ``laps`` times around ``center`` at ``radius``."""

    kind: ClassVar[str] = "circle"
    thresholds: ClassVar[dict[str, float]] = CIRCLE
    anchor_field: ClassVar[str] = "center"
    size_field: ClassVar[str] = "radius"
    is_round: ClassVar[bool] = True
    #: Uniform wobble phases, and an entry and approach that depend only on where
    #: the start lies relative to the circle (``figures.entry_index``).
    rotation_symmetric: ClassVar[bool] = True
    perimeter_per_size: ClassVar[float] = 2 * np.pi

    center: Annotated[Point, PointField(help="Centre.")] = field(
        default_factory=lambda: Point("object")
    )
    radius: Annotated[float, Positive(help="Radius.")] = 0.5
    direction: Direction = "ccw"
    laps: Laps = 2.0
    speed: Annotated[float, Speed()] = 1.0

    def shape(self, scale: float, wobble, step: float) -> np.ndarray:
        r = self.radius * scale
        n = max(int(np.ceil(2 * np.pi * r / step)), 64)
        phi = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
        e2, p2, e3, p3 = wobble
        rad = r * (1.0 + e2 * np.cos(2 * phi + p2) + e3 * np.cos(3 * phi + p3))
        pts = np.column_stack([np.cos(phi), np.sin(phi)]) * rad[:, None]
        return pts[::-1] if self.direction == "cw" else pts

    def probe(self) -> Circle:
        return Circle(center=Point("origin"), radius=self.radius)

    def judge(self, attempt: Attempt) -> tuple[dict, dict, dict]:
        """Centre, radius and roundness of the circle fitted to the drawn part, and the
        closed figures' direction, laps and drift checks (``docs/metrics.md``)."""
        hand = attempt.hand
        c = self.center.resolve(attempt.start, attempt.object_initial)
        r = float(self.radius)
        dist = np.abs(np.linalg.norm(hand - c, axis=1) - r)
        part = hand[_figure_part(dist, CIRCLE["entry_band"] * r) :]
        # The entry band keeps the last bit of the approach (from 1.5 r in); a first fit
        # finds the circle actually drawn, and the shape is measured from where the hand
        # first comes within the tight band of that circle, then fitted again.
        c1, r1 = shapes.fit_circle(shapes.resample(part, step=0.01 * r))
        tight = np.abs(np.linalg.norm(part - c1, axis=1) - r1)
        drawn = part[_figure_part(tight, CIRCLE["shape_band"] * max(r1, 1e-9)) :]
        even = shapes.resample(drawn, step=0.01 * r)
        c_fit, r_fit = shapes.fit_circle(even)
        prof, seen = shapes.radial_profile(even, c_fit)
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
        closed_common(part, c, r, self, checks, metrics, thresholds)
        return metrics, checks, thresholds

    @classmethod
    def draw_placement(cls, draw: _Draw) -> dict:
        return {"center": draw.anchor(), "radius": draw.uniform(0.25, 0.8)}
