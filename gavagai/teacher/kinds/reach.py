"""``reach``: move the hand to a target and stop there."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Annotated, Any, ClassVar

import numpy as np

from gavagai.teacher import workspace as W
from gavagai.teacher.kinds.base import Attempt, Point, PointField, Response, Speed, register_kind
from gavagai.teacher.responses import STEP, Plan, draw_speed, segment

if TYPE_CHECKING:
    from gavagai.teacher.generate import _Draw
    from gavagai.teacher.spec import Task

__all__ = ["REACH", "Reach"]

#: Reach thresholds.
REACH: dict[str, float] = {
    "final_error_max": 0.15,
    "rest_window_s": 0.25,
    "rest_speed_max_rel": 0.15,
}


@register_kind
@dataclass(frozen=True)
class Reach(Response):
    """Move the hand to ``target`` and stop."""

    kind: ClassVar[str] = "reach"
    thresholds: ClassVar[dict[str, float]] = REACH
    anchor_field: ClassVar[str] = "target"
    size_field: ClassVar[str] = "target"
    #: A bowed segment from the start to the target, the bow's sign symmetric.
    rotation_symmetric: ClassVar[bool] = True

    target: Annotated[Point, PointField(help="Where the hand goes.")] = field(
        default_factory=lambda: Point("origin")
    )
    speed: Annotated[float, Speed(help="Nominal mean speed (over the whole movement).")] = 0.7

    def plan(
        self,
        start: np.ndarray,
        object_pos: np.ndarray,
        rng: np.random.Generator,
        *,
        contact_offset: float,
    ) -> Plan:
        target = self.target.resolve(start, object_pos)
        gap = float(np.linalg.norm(target - start))
        points = segment(start, target, STEP, bow=rng.normal(0.0, 0.05) * gap)
        return Plan(
            points=points,
            base=np.ones(len(points)),
            v_mean=draw_speed(rng, self.speed),
            power_law=False,
            sigma=0.03,
            noise=0.004,
            fade=gap,
            modulation=0.03,
            full_bell=True,
        )

    def nominal(
        self, start: np.ndarray, object_pos: np.ndarray, *, contact_offset: float, step: float
    ) -> np.ndarray:
        """The straight line to the target."""
        return segment(start, self.target.resolve(start, object_pos), step)

    def judge(self, attempt: Attempt) -> tuple[dict, dict, dict]:
        """Where the hand ended and whether it is at rest there."""
        hand, rate_hz, start = attempt.hand, attempt.rate_hz, attempt.start
        target = self.target.resolve(start, attempt.object_initial)
        k = min(max(round(REACH["rest_window_s"] * rate_hz), 1), len(hand) - 1)
        speed = float(np.linalg.norm(hand[-1] - hand[-1 - k]) * rate_hz / k) if k > 0 else 0.0
        err = float(np.linalg.norm(hand[-1] - target))
        rest_max = REACH["rest_speed_max_rel"] * self.speed
        metrics = {
            "final_error": err,
            "final_error_rel": err / max(float(np.linalg.norm(target - start)), 1e-9),
            "final_speed": speed,
        }
        checks = {"target": err <= REACH["final_error_max"], "rest": speed <= rest_max}
        return metrics, checks, {**REACH, "rest_speed_max": float(rest_max)}

    def workspace_points(self, task: Task) -> np.ndarray:
        """The target and the approach's bow."""
        starts, objects = W.paired_points(task)
        target = W.resolve_points(self.target, starts, objects)
        return np.concatenate([target, W.bowed(starts, target, 4 * 0.05)])

    def path_length(self, task: Task) -> tuple[float, float]:
        starts, objects = W.paired_points(task)
        target = W.resolve_points(self.target, starts, objects)
        return float(np.linalg.norm(target - starts, axis=1).max()), 1.0

    def max_mean_speed(self, length: float) -> float:
        """A bell-shaped reach of mean speed v over L peaks near 5.8 v^2 / L in
        acceleration, held below 4 units/s^2 (``responses._time_plan``)."""
        return math.sqrt(4.0 * max(length, 1e-9) / 5.8)

    @classmethod
    def draw(cls, draw: _Draw, lasa_shapes: tuple[str, ...]) -> dict:
        return {
            "kind": "reach",
            "target": draw.anchor(("origin", "object", "fixed")),
            "speed": draw.uniform(0.5, 1.0),
        }

    @classmethod
    def true_framing(cls, table: Mapping[str, Any]) -> str:
        """From the start to the origin or the object; a fixed point: the robot frame."""
        target = table["target"]
        return {"origin": "start-origin", "object": "start-object"}.get(
            target if isinstance(target, str) else "fixed", "robot"
        )
