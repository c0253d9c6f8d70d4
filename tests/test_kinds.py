"""The registry of response kinds: one module per kind, every caller through it.

A kind registered from this file alone (a spiral, with its own success metric) is
parsed from a spec, demonstrated, replayed, learnt, reproduced and judged by its
own metric, end to end.
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, ClassVar

import numpy as np
import pytest

from gavagai.errors import InputError
from gavagai.evaluation import shapes
from gavagai.evaluation.metrics import reproduction_success
from gavagai.teacher import generate, kinds, spec
from gavagai.teacher import workspace as W
from gavagai.teacher.kinds import KINDS, Point, PointField, Positive, Response, Speed
from gavagai.teacher.responses import STEP, Plan, draw_speed, nominal_shape, response_path, segment

ROOT = Path(__file__).resolve().parents[1]
BUILT_IN = ("circle", "square", "triangle", "lasa", "push", "reach")


# ------------------------------------------------------------------ the registry


def test_built_in_kinds_in_order_each_complete():
    assert tuple(KINDS)[: len(BUILT_IN)] == BUILT_IN
    assert tuple(spec.RESPONSE_KINDS) == tuple(KINDS)
    for name in BUILT_IN:
        cls = KINDS[name]
        assert cls.kind == name and issubclass(cls, Response)
        assert cls.thresholds, name
        assert list(KINDS.fields(name)) == [f.name for f in dataclasses.fields(cls)]
        assert cls.drawable()
    assert [KINDS[k].touches_object for k in BUILT_IN] == [False] * 4 + [True, False]


def _bare(frozen: bool = True, **attrs):
    """A dataclass kind with one speed field, and ``attrs`` set on the class."""

    class Bare(Response):
        kind: ClassVar[str] = "bare"
        size_field: ClassVar[str] = "speed"
        speed: Annotated[float, Speed()] = 1.0

        def plan(self, start, object_pos, rng, *, contact_offset):
            raise AssertionError

        nominal = judge = workspace_points = path_length = plan

    for k, v in attrs.items():
        setattr(Bare, k, v)
    return dataclass(frozen=frozen)(Bare)


def test_registry_refuses_incomplete_or_duplicate_kinds():
    with pytest.raises(
        KeyError, match=re.escape("unknown response kind 'spiral'; known: ['circle'")
    ):
        KINDS["spiral"]
    with pytest.raises(ValueError, match="already registered"):
        KINDS.add(_bare(kind="circle"))
    with pytest.raises(ValueError, match="implement judge"):
        KINDS.add(_bare(judge=Response.judge))
    with pytest.raises(ValueError, match="size_field"):
        KINDS.add(_bare(size_field="radius"))

    with pytest.raises(ValueError, match="frozen"):
        KINDS.add(_bare(frozen=False))

    @dataclass(frozen=True)
    class Untyped(_bare()):
        kind: ClassVar[str] = "untyped"
        radius: float = 1.0

    with pytest.raises(ValueError, match="'radius' needs one FieldType"):
        KINDS.add(Untyped)
    assert "untyped" not in KINDS and "bare" not in KINDS


def test_docs_show_each_registered_kind_table_as_the_registry_makes_it():
    text = (ROOT / "docs" / "spec.md").read_text(encoding="utf-8")
    headings = re.findall(r"^### `(\w+)`", text[text.index("## Responses") :], re.M)
    assert headings[: len(BUILT_IN)] == list(BUILT_IN)
    for name in BUILT_IN:
        assert kinds.doc_table(name) in text, f"docs/spec.md: the {name} table is out of date"


def test_no_kind_dispatch_left_outside_the_kind_modules():
    """isinstance chains and ``kind ==`` checks on responses live in gavagai/teacher/kinds/."""
    pattern = re.compile(
        r"isinstance\([^)]*\b(Circle|Square|Triangle|Lasa|Push|Reach)\b|\bkind\s*[!=]=\s*\""
    )
    for path in (ROOT / "gavagai").rglob("*.py"):
        if "kinds" in path.relative_to(ROOT / "gavagai").parts:
            continue
        for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            assert not pattern.search(line), f"{path.relative_to(ROOT)}:{i}: {line.strip()}"


# ------------------------------------------------------------------ a new kind, from here

#: The spiral's success thresholds.
SPIRAL = {"laps_min_fraction": 0.7, "laps_max_extra": 0.75, "end_radius_tol_rel": 0.3}


@dataclass(frozen=True)
class Spiral(Response):
    """Spiral out ``laps`` times around ``center``, the radius growing linearly from a
    quarter of ``radius`` to ``radius`` (counter-clockwise)."""

    kind: ClassVar[str] = "spiral"
    thresholds: ClassVar[dict[str, float]] = SPIRAL
    anchor_field: ClassVar[str] = "center"
    size_field: ClassVar[str] = "radius"

    center: Annotated[Point, PointField(help="Centre.")] = field(
        default_factory=lambda: Point("object")
    )
    radius: Annotated[float, Positive(help="Outer radius.")] = 0.5
    laps: Annotated[float, Positive(help="Turns.")] = 1.5
    speed: Annotated[float, Speed()] = 0.8

    def curve(self, centre: np.ndarray, step: float) -> np.ndarray:
        turn = 2 * math.pi * self.laps
        n = max(int(turn * self.radius / step), 32)
        phi = np.linspace(0.0, turn, n)
        r = self.radius * (0.25 + 0.75 * phi / turn)
        return centre + r[:, None] * np.column_stack([np.cos(phi), np.sin(phi)])

    def plan(self, start, object_pos, rng, *, contact_offset):
        curve = self.curve(self.center.resolve(start, object_pos), STEP)
        approach = segment(start, curve[0], STEP)
        points = np.concatenate([approach[:-1], curve])
        return Plan(points, np.ones(len(points)), draw_speed(rng, self.speed), fade=0.2)

    def nominal(self, start, object_pos, *, contact_offset, step):
        return self.curve(self.center.resolve(start, object_pos), step)

    def judge(self, attempt):
        """Turns about the centre once the hand is near the spiral's start (samples at
        the very centre, whose angle means nothing, left out), and where it ends."""
        c = self.center.resolve(attempt.start, attempt.object_initial)
        d = np.linalg.norm(attempt.hand - c, axis=1)
        near = np.flatnonzero(d <= 0.5 * self.radius)
        first = int(near[0]) if near.size else int(np.argmin(d))
        part = attempt.hand[first:][d[first:] > 0.1 * self.radius]
        turns = shapes.winding(part, c)
        end = float(d[-1] / self.radius)
        lo = SPIRAL["laps_min_fraction"] * self.laps
        hi = self.laps + SPIRAL["laps_max_extra"]
        metrics = {"turns": turns, "end_radius_rel": end}
        checks = {
            "turns": lo <= turns <= hi,
            "end_radius": abs(end - 1.0) <= SPIRAL["end_radius_tol_rel"],
        }
        return metrics, checks, {**SPIRAL, "turns_min": lo, "turns_max": hi}

    def workspace_points(self, task):
        starts, objects = W.paired_points(task)
        centres = W.resolve_points(self.center, starts, objects)
        ring = (
            self.radius
            * 1.1
            * np.column_stack(
                [np.cos(np.linspace(0, 2 * np.pi, 16)), np.sin(np.linspace(0, 2 * np.pi, 16))]
            )
        )
        return (np.unique(centres, axis=0)[:, None, :] + ring[None]).reshape(-1, 2)

    def path_length(self, task):
        starts, objects = W.paired_points(task)
        gap = float(
            np.linalg.norm(W.resolve_points(self.center, starts, objects) - starts, axis=1).max()
        )
        return gap + self.laps * 2 * math.pi * 0.625 * self.radius * 1.1, 0.25 * self.radius


@pytest.fixture
def spiral():
    """The spiral registered for one test, and removed afterwards."""
    kinds.register_kind(Spiral)
    yield Spiral
    KINDS.remove("spiral")
    assert "spiral" not in spec.RESPONSE_KINDS


#: Two tasks told apart by a word: a spiral out from the hand start (a spiral entered
#: from outside would cross its own turns on the way in, which no policy of the
#: position alone can follow) and a square at the object.
SPIRAL_SPEC = """
name = "spiral"
seed = 0
framings = ["robot", "object", "start"]
demos_per_task = 4
tests_per_task = 2

[defaults]
object = { x = [-0.5, 0.5], y = [0.75, 1.25] }
start = { x = [-0.25, 0.25], y = [-1.25, -1.0] }
gesture = "none"

[[tasks]]
name = "spiral"
speech = "banana"
response = { kind = "spiral", center = "start", radius = 0.45, laps = 1.5, speed = 1.0 }
framing = "start"

[[tasks]]
name = "square"
speech = "river"
response = { kind = "square", side = 0.45, at = "object", laps = 1.0, speed = 1.2 }
framing = "object"
"""


def test_a_registered_kind_is_parsed_by_its_field_types(spiral):
    data = tomllib.loads(SPIRAL_SPEC)
    s = spec.parse_spec(data, "SPIRAL_SPEC")
    assert s.tasks[0].response == Spiral(Point("start"), 0.45, 1.5, 1.0)
    assert "spiral" not in generate.kinds()  # no draw: the generator leaves it out
    for bad, problem in (
        ({"radius": -1}, "tasks[0].response.radius: must be > 0.0"),
        ({"center": "nowhere"}, "tasks[0].response.center: unknown value 'nowhere'"),
        ({"speed": 3}, "tasks[0].response.speed: must be <= 1.5"),
        ({"side": 1}, "expected one of center, kind, laps, radius, speed"),
        ({"center": [9.0, 9.0]}, "tasks[0].response.center: the spiral (with the teacher"),
    ):
        data["tasks"][0]["response"] = {"kind": "spiral", **bad}
        with pytest.raises(InputError, match=re.escape(problem)):
            spec.parse_spec(data, "SPIRAL_SPEC")


def test_the_spirals_metric_passes_its_demonstrations_and_fails_a_square(spiral):
    s = spec.parse_spec(tomllib.loads(SPIRAL_SPEC), "SPIRAL_SPEC")
    start, obj = np.array([0.0, -1.1]), np.array([0.2, 1.0])
    for seed in range(3):
        _, hand = response_path(s.tasks[0].response, start, obj, seed, rate_hz=20.0)
        result = reproduction_success(s.tasks[0].response, start, obj, hand, task="spiral")
        assert result["success"] and result["kind"] == "spiral", result
        _, other = response_path(s.tasks[1].response, start, obj, seed, rate_hz=20.0)
        assert not reproduction_success(s.tasks[0].response, start, obj, other)["success"]
    assert nominal_shape(s.tasks[0].response, start, obj).shape[1] == 2


@pytest.mark.slow
def test_a_registered_kind_runs_end_to_end(spiral, tmp_path):
    """Teacher, body, perception, the default learner and its reproductions, judged by
    the spiral's own metric, from a kind that no module of gavagai knows."""
    from gavagai.experiment import run_experiment

    s = spec.parse_spec(tomllib.loads(SPIRAL_SPEC), "SPIRAL_SPEC")
    run = run_experiment(
        s, tmp_path / "spiral", learners=["default"], video=False, show_progress=False
    )
    report = run["learners"]["default"]
    assert report["grouping"]["tasks_recovered"] == 2
    per_task = report["reproduction"]["per_task"]
    assert per_task["spiral"]["kind"] == "spiral"
    assert set(per_task["spiral"]["metrics"]) == {"turns", "end_radius_rel"}
    assert per_task["spiral"]["rate"] == 1.0, per_task["spiral"]
    assert per_task["square"]["rate"] == 1.0, per_task["square"]
