"""Closed figures (circle, square, triangle): what they share, once.

A closed figure is an outline drawn ``laps`` times about an anchor point, entered
from the hand start by a slightly bowed approach. The kinds differ only in their
outline (``circle.py``, ``polygon.py``); the teacher's plan, the ideal figure, the
laps/direction/drift checks of the success metric, the workspace envelope, the
duration estimate and the generator's draw are here.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Annotated, Any, ClassVar

import numpy as np

from gavagai.evaluation import shapes
from gavagai.teacher import workspace as W
from gavagai.teacher.kinds.base import Choice, Positive, Response
from gavagai.teacher.responses import (
    ROT_SD,
    SIZE_JITTER,
    STEP,
    Plan,
    draw_speed,
    rot,
    segment,
)

if TYPE_CHECKING:
    from gavagai.teacher.generate import _Draw
    from gavagai.teacher.spec import Task

__all__ = ["CLOSED", "DIRECTIONS", "ClosedFigure", "Direction", "Laps"]

#: Drawing directions seen from above with y away from the robot.
DIRECTIONS: tuple[str, ...] = ("ccw", "cw")

Direction = Annotated[str, Choice(choices=DIRECTIONS, help="Drawing direction.")]
Laps = Annotated[float, Positive(doc="number in (0, 20]", help="Laps after joining the figure.")]

#: Entry band, late window and laps rules shared by the closed figures.
CLOSED: dict[str, float] = {
    "entry_band": 0.5,  # the figure starts where the hand first comes within 0.5 inradius
    "late_fraction": 0.25,  # the drift check looks at the last quarter of the figure part
    "late_size_min": 0.6,  # late mean distance to the centre, relative to the figure's
    "late_size_max": 1.5,
    "laps_min_cap": 1.0,  # at least min(1, 0.9 * asked) laps
    "laps_min_fraction": 0.9,
    "laps_max_factor": 1.5,  # at most 1.5 * asked + 1 laps
    "laps_max_extra": 1.0,
}


def entry_index(outline: np.ndarray, start: np.ndarray, jitter: float = 0.0) -> int:
    """Where a hand coming from ``start`` would join the figure.

    Close, and moving the way the figure is drawn there: the cost is the approach
    length, increased by up to a factor 2 for having to turn. Points where the hand
    would have to turn back by more than about 105 degrees (on the spot or within
    the next 0.1 units) are never chosen: smoothing cannot round a hairpin, it
    leaves a cusp. ``jitter`` (a fraction of the perimeter) moves the choice along
    the figure, among the admissible points, to vary the starting phase.
    """
    k = len(outline)
    tangent = np.roll(outline, -1, axis=0) - np.roll(outline, 1, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    perimeter = float(np.sum(np.linalg.norm(np.diff(outline, axis=0, append=outline[:1]), axis=1)))
    ahead = np.roll(outline, -max(round(0.1 / perimeter * k), 1), axis=0) - outline
    ahead /= np.maximum(np.linalg.norm(ahead, axis=1, keepdims=True), 1e-12)
    vec = outline - start
    dist = np.linalg.norm(vec, axis=1)
    unit = vec / np.maximum(dist, 1e-9)[:, None]
    cos = np.einsum("ij,ij->i", unit, tangent)
    cos_ahead = np.einsum("ij,ij->i", unit, ahead)
    ok = (np.minimum(cos, cos_ahead) > -0.25) | (dist < 1e-6)
    if not ok.any():
        ok[:] = True
    cost = np.where(ok, dist * (1.0 + 0.5 * (1.0 - cos)), np.inf)
    best = int(np.argmin(cost))
    if jitter:
        wanted = (best + round(jitter * k)) % k
        order = np.argsort(np.abs((np.arange(k) - wanted + k // 2) % k - k // 2), kind="stable")
        best = int(order[np.argmax(ok[order])])
    return best


def laps_of(outline: np.ndarray, entry: int, laps: float) -> np.ndarray:
    """``laps`` laps of the closed outline from index ``entry``, ending on the last point."""
    k = len(outline)
    n = round(laps * k)
    idx = (entry + np.arange(n + 1)) % k
    return outline[idx]


# ------------------------------------------------------------------ success, shared


def figure_part(dist_to_outline: np.ndarray, tol: float) -> int:
    """Index where the reproduction reaches the figure: the approach is what comes before.

    The first sample within ``tol`` of the nominal outline; if the hand never gets
    that close, the closest sample (the checks then fail on their own). At least
    three samples are kept so that every metric is defined.
    """
    near = np.flatnonzero(dist_to_outline <= tol)
    i = int(near[0]) if near.size else int(np.argmin(dist_to_outline))
    return max(min(i, len(dist_to_outline) - 3), 0)


def _laps_bounds(asked: float) -> tuple[float, float]:
    lo = min(CLOSED["laps_min_cap"], CLOSED["laps_min_fraction"] * asked)
    hi = CLOSED["laps_max_factor"] * asked + CLOSED["laps_max_extra"]
    return lo, hi


def _late_size(part: np.ndarray, centre: np.ndarray, size: float) -> float:
    n = max(round(CLOSED["late_fraction"] * len(part)), 1)
    return float(np.mean(np.linalg.norm(part[-n:] - centre, axis=1)) / size)


def closed_common(part, centre, nominal_size, response, checks, metrics, thresholds) -> None:
    """Winding, direction, laps and the drift check, shared by circles and polygons."""
    turns = shapes.winding(part, centre)
    want = 1.0 if response.direction == "ccw" else -1.0
    lo, hi = _laps_bounds(response.laps)
    metrics["laps"] = abs(turns)
    metrics["winding"] = turns
    thresholds["laps_min"], thresholds["laps_max"] = lo, hi
    metrics["late_size_rel"] = _late_size(part, centre, nominal_size)
    checks["direction"] = bool(np.sign(turns) == want)
    checks["laps"] = bool(lo <= abs(turns) <= hi)
    checks["no_drift"] = bool(
        CLOSED["late_size_min"] <= metrics["late_size_rel"] <= CLOSED["late_size_max"]
    )


# ------------------------------------------------------------------ the base class


class ClosedFigure(Response):
    """An outline about the point ``anchor_field`` names, of size ``size_field``,
    drawn ``laps`` times in ``direction`` (subclasses are dataclasses with those
    fields, ``laps``, ``direction`` and ``speed``)."""

    direction: str
    laps: float
    #: Whether the figure is round: rotation leaves it unchanged and its variation
    #: is out-of-roundness (the workspace envelope grows it by the wobble instead).
    is_round: ClassVar[bool] = False
    #: Perimeter over size (2 pi for a circle of radius 1, 4 for a square of side 1).
    perimeter_per_size: ClassVar[float]
    #: Size range the generator draws.
    draw_size: ClassVar[tuple[float, float]]

    @property
    def size(self) -> float:
        """The figure's size: the value of its ``size_field``."""
        return getattr(self, self.size_field)

    def outline(
        self,
        start: np.ndarray,
        object_pos: np.ndarray,
        *,
        scale: float = 1.0,
        rotation: float = 0.0,
        wobble: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0),
        step: float = 0.01,
    ) -> np.ndarray:
        """One lap of the figure, dense, in drawing order (last point != first).

        Size and rotation act about the anchor point, so the corner that a task
        puts at the object stays at the object.
        """
        anchor = getattr(self, self.anchor_field).resolve(start, object_pos)
        return anchor + self.shape(scale, wobble, step) @ rot(rotation).T

    def shape(self, scale: float, wobble, step: float) -> np.ndarray:
        """One lap relative to the anchor, before rotation."""
        raise NotImplementedError

    def probe(self) -> ClosedFigure:
        """The figure at the origin, as drawn ccw with default settings (workspace)."""
        raise NotImplementedError

    def plan(
        self,
        start: np.ndarray,
        object_pos: np.ndarray,
        rng: np.random.Generator,
        *,
        contact_offset: float,
    ) -> Plan:
        size = self.size
        scale = rng.uniform(1.0 - SIZE_JITTER, 1.0 + SIZE_JITTER)
        rotation = rng.normal(0.0, ROT_SD)
        wobble = (
            rng.normal(0, 0.015),
            rng.uniform(0, 2 * np.pi),
            rng.normal(0, 0.01),
            rng.uniform(0, 2 * np.pi),
        )
        outline = self.outline(start, object_pos, scale=scale, rotation=rotation, wobble=wobble)
        entry = entry_index(outline, start, jitter=rng.normal(0.0, 0.03))
        figure = laps_of(outline, entry, self.laps)
        gap = float(np.linalg.norm(figure[0] - start))
        approach = segment(start, figure[0], STEP, bow=rng.normal(0.0, 0.06) * gap)
        u = np.linspace(0.0, 1.0, len(approach))
        points = np.concatenate([approach[:-1], figure])
        base = np.concatenate([1.0 + 0.35 * np.sin(np.pi * u[:-1]), np.ones(len(figure))])
        return Plan(
            points=points,
            base=base,
            v_mean=draw_speed(rng, self.speed),
            sigma=float(np.clip(0.08 * size, 0.025, 0.06)),
            noise=0.008 + 0.012 * size,
            fade=max(gap, 0.2),
        )

    def nominal(
        self, start: np.ndarray, object_pos: np.ndarray, *, contact_offset: float, step: float
    ) -> np.ndarray:
        """One lap with sharp corners from where a hand from ``start`` enters it, closed."""
        outline = self.outline(start, object_pos, step=step)
        return laps_of(outline, entry_index(outline, start), 1.0)

    def envelope(self) -> tuple[np.ndarray, float]:
        """Points (relative to the anchor) bounding every drawn variant of the figure,
        and the drift margin that was added (units)."""
        size = self.size
        # A polygon's outline is sampled as if it had 4 sides (as calibrated).
        perimeter = (2 * np.pi if self.is_round else 4.0) * size
        ring = self.probe().outline(np.zeros(2), np.zeros(2), step=perimeter / 32)
        drift = W.DRIFT_FACTOR * (0.008 + 0.012 * size)
        out = []
        for scale, sign in ((1 + W.SIZE_BOUND, 1.0), (1 - W.SIZE_BOUND, -1.0)):
            wobble = 1 + sign * W.WOBBLE_BOUND if self.is_round else 1.0
            for a in (-W.ROT_BOUND, W.ROT_BOUND) if not self.is_round else (0.0,):
                p = ring @ rot(a).T * scale * wobble
                d = np.linalg.norm(p, axis=1, keepdims=True)
                grow = np.where(d > 1e-9, np.maximum(d + sign * drift, 0) / np.maximum(d, 1e-9), 1)
                out.append(p * grow)
        return np.concatenate(out), drift

    def workspace_points(self, task: Task) -> np.ndarray:
        starts, objects = W.paired_points(task)
        env, _ = self.envelope()
        anchors = W.resolve_points(getattr(self, self.anchor_field), starts, objects)
        figures = np.unique(anchors, axis=0)[:, None, :] + env[None]
        # The approach joins the figure near the point closest to the start.
        coarse = env[:: max(1, len(env) // 16)]
        near = anchors[:, None, :] + coarse[None]
        nearest = np.argmin(np.linalg.norm(near - starts[:, None, :], axis=2), axis=1)
        entry = near[np.arange(len(near)), nearest]
        return np.concatenate([figures.reshape(-1, 2), W.bowed(starts, entry, W.BOW_BOUND)])

    def path_length(self, task: Task) -> tuple[float, float]:
        starts, objects = W.paired_points(task)
        size = self.size
        perimeter = self.perimeter_per_size * size
        anchor = W.resolve_points(getattr(self, self.anchor_field), starts, objects)
        gap = float(np.linalg.norm(anchor - starts, axis=1).max()) + 1.08 * size
        return gap + self.laps * 1.08 * perimeter, size

    @classmethod
    def draw_placement(cls, draw: _Draw) -> dict:
        """The generator's keys that place and size the figure (in TOML order)."""
        raise NotImplementedError

    @classmethod
    def draw(cls, draw: _Draw, lasa_shapes: tuple[str, ...]) -> dict:
        out: dict = {"kind": cls.kind, **cls.draw_placement(draw)}
        out["direction"] = draw.choice(DIRECTIONS)
        out["laps"] = draw.choice((1.0, 1.5, 2.0))
        out["speed"] = draw.uniform(0.6, 1.2)
        return out

    @classmethod
    def true_framing(cls, table: Mapping[str, Any]) -> str:
        """The anchor's framing: ``object`` or ``start``, ``robot`` for the origin or a
        fixed point."""
        point = table[cls.anchor_field]
        if not isinstance(point, str) or point == "origin":
            return "robot"
        return point  # "object" or "start"
