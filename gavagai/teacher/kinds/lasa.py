"""``lasa``: one of the human strokes of the LASA Handwriting Dataset, from the hand start.

The teacher's hand follows one of the shape's 7 recorded demonstrations, with its
own speed profile. There is no fixed ideal figure (the 7 strokes differ), so a
reproduction is judged against the task's own demonstrations, by dynamic time
warping in the task's framing.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING, Annotated, Any, ClassVar

import numpy as np
from scipy.ndimage import gaussian_filter1d

from gavagai.errors import bad_argument
from gavagai.evaluation import shapes
from gavagai.teacher import workspace as W
from gavagai.teacher.kinds.base import (
    Attempt,
    LasaShape,
    Number,
    Positive,
    Response,
    Speed,
    register_kind,
)
from gavagai.teacher.responses import Plan, arclength, dedupe, draw_speed, resample, rot

if TYPE_CHECKING:
    from gavagai.teacher.generate import _Draw
    from gavagai.teacher.spec import Task

__all__ = ["LASA", "Lasa"]

#: LASA thresholds (relative to the stroke's extent).
LASA: dict[str, float] = {
    "n_resample": 100,
    "dtw_floor_rel": 0.1,
    "dtw_spread_factor": 1.5,
    "endpoint_floor_rel": 0.2,
    "endpoint_spread_factor": 1.5,
}

_SHAPE_HELP = 'e.g. `"LShape"`, `"RShape"`, `"WShape"`, `"Sshape"`, `"PShape"`.'


@lru_cache(maxsize=64)
def stroke_offsets(shape: str) -> np.ndarray:
    """Every recorded stroke of ``shape`` from its first point, its largest side 1."""
    from gavagai.teacher.lasa import load_lasa

    out = []
    for _t, pos in load_lasa(shape):
        p = pos - pos[0]
        out.append(p[:: max(1, len(p) // 40)] / float(np.max(np.ptp(p, axis=0))))
    return np.concatenate(out)


@register_kind
@dataclass(frozen=True)
class Lasa(Response):
    """One of the human LASA strokes of ``shape``, drawn from the hand start."""

    kind: ClassVar[str] = "lasa"
    thresholds: ClassVar[dict[str, float]] = LASA
    size_field: ClassVar[str] = "size"

    shape: Annotated[str, LasaShape(required=True, help=_SHAPE_HELP)] = "LShape"
    size: Annotated[float, Positive(help="Larger side of the stroke's bounding box.")] = 1.0
    rotation: Annotated[
        float,
        Number(
            doc="degrees in [-360, 360]",
            lo=-360.0,
            hi=360.0,
            help="Counter-clockwise turn about the start.",
        ),
    ] = 0.0
    speed: Annotated[
        float, Speed(help="Nominal mean speed (0.5 gives about the recorded 3-6 s at size 1).")
    ] = 0.5

    def stroke(self, demo: np.ndarray, start: np.ndarray) -> np.ndarray:
        """A LASA stroke moved to start at ``start``, rotated, with max extent ``size``."""
        pos = (demo - demo[0]) @ rot(np.deg2rad(self.rotation)).T
        extent = float(np.max(np.ptp(pos, axis=0)))
        return start + pos * (self.size / extent)

    def plan(
        self,
        start: np.ndarray,
        object_pos: np.ndarray,
        rng: np.random.Generator,
        *,
        contact_offset: float,
    ) -> Plan:
        from gavagai.teacher.lasa import load_lasa

        demos = load_lasa(self.shape)
        t, pos = demos[int(rng.integers(len(demos)))]
        speed = np.linalg.norm(np.gradient(pos, t, axis=0), axis=1)
        speed = gaussian_filter1d(speed, 5.0, mode="nearest")
        speed = np.maximum(speed / speed.mean(), 0.15)
        return Plan(
            points=self.stroke(pos, start),
            base=speed,
            v_mean=draw_speed(rng, self.speed),
            power_law=False,
            sigma=float(np.clip(0.02 * self.size, 0.02, 0.04)),
            modulation=0.1,
        )

    def nominal(
        self, start: np.ndarray, object_pos: np.ndarray, *, contact_offset: float, step: float
    ) -> np.ndarray:
        """The mean of the shape's strokes (each resampled by arc length), placed and
        sized as the teacher places them."""
        from gavagai.teacher.lasa import load_lasa

        u = np.linspace(0.0, 1.0, 1000)
        strokes = []
        for _, pos in load_lasa(self.shape):
            pos = dedupe(pos)[0]
            s = arclength(pos)
            strokes.append(np.column_stack([np.interp(u * s[-1], s, pos[:, i]) for i in range(2)]))
        mean = np.mean(strokes, axis=0)
        return resample(self.stroke(mean, start), step)[0]

    def judge(self, attempt: Attempt) -> tuple[dict, dict, dict]:
        """DTW distance and end point against the task's demonstrations, with limits
        that grow with the demonstrations' own spread (``docs/metrics.md``)."""
        from gavagai.perception.dtw import dtw_distance

        demos, framed_hand = attempt.demos, attempt.framed_hand
        if demos is None or framed_hand is None or len(demos) < 1:
            raise bad_argument(
                "demos",
                "a LASA reproduction is judged against the task's demonstrations: "
                "give demos and framed_hand",
            )
        n = int(LASA["n_resample"])
        rep = shapes.resample(shapes.as_path(framed_hand, "framed_hand", dim=None), n=n)
        ds = [
            shapes.resample(shapes.as_path(d, f"demos[{i}]", dim=rep.shape[1]), n=n)
            for i, d in enumerate(demos)
        ]
        size = max(float(np.median([np.ptp(d, axis=0).max() for d in ds])), 1e-9)
        to_demos = np.array([dtw_distance(rep, d) for d in ds])
        pairs = [(i, j) for i in range(len(ds)) for j in range(i + 1, len(ds))]
        spread = float(np.median([dtw_distance(ds[i], ds[j]) for i, j in pairs])) if pairs else 0.0
        ends = np.array([d[-1] for d in ds])
        end_err = float(np.median(np.linalg.norm(ends - rep[-1], axis=1)))
        end_spread = (
            float(np.median([np.linalg.norm(ends[i] - ends[j]) for i, j in pairs]))
            if pairs
            else 0.0
        )
        dtw_max = max(LASA["dtw_floor_rel"] * size, LASA["dtw_spread_factor"] * spread)
        end_max = max(
            LASA["endpoint_floor_rel"] * size, LASA["endpoint_spread_factor"] * end_spread
        )
        metrics = {
            "dtw_median": float(np.median(to_demos)),
            "dtw_median_rel": float(np.median(to_demos) / size),
            "dtw_demo_spread": spread,
            "endpoint_error": end_err,
            "endpoint_error_rel": end_err / size,
            "endpoint_demo_spread": end_spread,
            "size": size,
        }
        checks = {"dtw": metrics["dtw_median"] <= dtw_max, "endpoint": end_err <= end_max}
        return metrics, checks, {**LASA, "dtw_max": float(dtw_max), "endpoint_max": float(end_max)}

    def workspace_points(self, task: Task) -> np.ndarray:
        """Every recorded stroke, turned and sized, from each start anchor."""
        starts = W.region_anchors(task.start)
        offsets = stroke_offsets(self.shape) @ rot(np.deg2rad(self.rotation)).T * self.size
        return (starts[:, None, :] + offsets[None]).reshape(-1, 2)

    def path_length(self, task: Task) -> tuple[float, float]:
        steps = np.linalg.norm(np.diff(stroke_offsets(self.shape), axis=0), axis=1)
        # The mean over the 7 strokes (the jumps between them dropped).
        arc = float(steps[steps < 0.2].sum()) / 7
        return arc * self.size, 0.05 * self.size

    @classmethod
    def draw(cls, draw: _Draw, lasa_shapes: tuple[str, ...]) -> dict:
        return {
            "kind": "lasa",
            "shape": draw.choice(lasa_shapes),
            "size": draw.uniform(0.5, 1.3),
            "rotation": float(draw.rng.integers(-12, 13) * 15),
            "speed": draw.uniform(0.3, 0.7),
        }

    @classmethod
    def true_framing(cls, table: Mapping[str, Any]) -> str:
        """A stroke is drawn from the hand start."""
        return "start"
