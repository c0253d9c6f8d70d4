"""Task-success metrics: grouping scores by hand, and each kind's checks on good and bad paths."""

from __future__ import annotations

import dataclasses
import itertools
import json
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.metrics import adjusted_rand_score

from gavagai.errors import InputError
from gavagai.evaluation import shapes
from gavagai.evaluation.metrics import (
    equivalent_framings,
    framing_accuracy,
    grouping_scores,
    policy_classes,
    reproduction_success,
    success_table,
)
from gavagai.teacher.responses import nominal_shape, response_path
from gavagai.teacher.spec import (
    Circle,
    Lasa,
    Point,
    Push,
    Reach,
    Square,
    Triangle,
    load_spec,
    parse_spec,
)

EXP1 = load_spec(Path(__file__).resolve().parents[1] / "experiments" / "exp1.toml")
RATE = 20.0
START = np.array([0.1, -1.4])
OBJ = np.array([0.3, 1.5])
RIGHT = np.array([0.3, 0.0])  # a shift of the figure to the right


# ------------------------------------------------------------------ synthetic reproductions


def timed(path: np.ndarray, speed: float = 1.0, rest_s: float = 0.5, noise: float = 0.004, seed=0):
    """Sample a geometric path at 20 Hz at constant speed, end with a rest, add small noise."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    grid = np.arange(0.0, s[-1], speed / RATE)
    p = np.column_stack([np.interp(grid, s, path[:, k]) for k in range(2)])
    p = np.concatenate([p, np.repeat(path[-1:], round(rest_s * RATE), axis=0)])
    p = p + np.random.default_rng(seed).normal(0.0, noise, p.shape)
    p[0] = path[0]
    return p


def with_approach(start: np.ndarray, figure: np.ndarray) -> np.ndarray:
    """A straight approach from the start to the figure's first point, then the figure."""
    return np.concatenate([np.linspace(start, figure[0], 50)[:-1], figure])


def laps_of(lap: np.ndarray, laps: float) -> np.ndarray:
    """``laps`` laps of a closed lap (last point == first point)."""
    k = len(lap) - 1
    n = round(laps * k)
    return lap[np.arange(n + 1) % k]


def good_closed(response, start=START, obj=OBJ, laps=None, **kw) -> np.ndarray:
    lap = nominal_shape(response, start, obj)
    return timed(with_approach(start, laps_of(lap, laps or response.laps)), **kw)


def collapse(path_lap: np.ndarray, centre: np.ndarray, laps_good: float, laps_bad: float):
    """Good laps, then a spiral into the middle and small circles there (the paper's drift)."""
    good = laps_of(path_lap, laps_good)
    k = len(path_lap) - 1
    n = round(laps_bad * k)
    idx = (round(laps_good * k) + np.arange(1, n + 1)) % k
    shrink = np.clip(1.0 - np.arange(1, n + 1) / (0.4 * k), 0.1, 1.0)[:, None]
    return np.concatenate([good, centre + (path_lap[idx] - centre) * shrink])


def run(response, hand, start=START, obj=OBJ, **kw):
    return reproduction_success(response, start, obj, hand, **kw)


# ------------------------------------------------------------------ grouping


def test_grouping_perfect_and_relabelled():
    true = ["a"] * 4 + ["b"] * 4 + ["c"] * 4
    pred = np.array([2] * 4 + [0] * 4 + [5] * 4)
    r = grouping_scores(true, pred)
    assert r["ari"] == pytest.approx(1.0)
    assert r["n_groups"] == 3 and r["n_tasks"] == 3 and r["tasks_recovered"] == 3
    assert r["per_task"] == {"a": True, "b": True, "c": True}
    assert r["group_of_task"] == {"a": 2, "b": 0, "c": 5}
    json.dumps(r, allow_nan=False)


def test_ungrouped_demos_are_singletons_in_the_ari():
    # Hand-computed: clusters {0,1} {2} {3}; tasks {0,1} {2,3}.
    # sum C(n_ij,2) = 1; rows 2; cols 1; C(4,2) = 6; expected 2*1/6 = 1/3; max 3/2.
    # ARI = (1 - 1/3) / (3/2 - 1/3) = 4/7 (one cluster for all -1 would give 1.0).
    r = grouping_scores(["a", "a", "b", "b"], np.array([0, 0, -1, -1]))
    assert r["ari"] == pytest.approx(4 / 7)
    assert adjusted_rand_score(["a", "a", "b", "b"], [0, 0, 1, 1]) == pytest.approx(1.0)
    assert r["n_groups"] == 1
    assert r["per_task"] == {"a": True, "b": False}
    assert r["group_of_task"] == {"a": 0, "b": None}
    # Nothing grouped at all: no better than chance, not a perfect single cluster.
    assert grouping_scores(["a", "a", "b", "b"], -np.ones(4, int))["ari"] == pytest.approx(0.0)


def test_a_group_with_an_extra_member_recovers_no_task():
    true = ["a"] * 3 + ["b"] * 3
    r = grouping_scores(true, np.array([0, 0, 0, 0, 1, 1]))
    assert r["tasks_recovered"] == 0
    assert r["per_task"] == {"a": False, "b": False}
    assert r["group_of_task"] == {"a": 0, "b": 1}  # 3 of 3; 2 of 3 beats 1 of 3
    # Hand-computed ARI from the contingency [[3, 0], [1, 2]]: index C(3,2) + C(2,2) = 4,
    # rows C(3,2) + C(3,2) = 6, columns C(4,2) + C(2,2) = 7, pairs C(6,2) = 15.
    expected = 6 * 7 / 15
    assert r["ari"] == pytest.approx((4 - expected) / ((6 + 7) / 2 - expected))


def test_majority_ties_give_no_group():
    assert grouping_scores(["a"] * 4, np.array([0, 0, 1, 1]))["group_of_task"]["a"] is None
    # One demo grouped, three left out: a tie among singletons.
    assert grouping_scores(["a"] * 4, np.array([0, -1, -1, -1]))["group_of_task"]["a"] is None
    assert grouping_scores(["a"] * 4, np.array([0, 0, -1, -1]))["group_of_task"]["a"] == 0
    r = grouping_scores(["a"] * 4 + ["b"] * 2, np.array([0, 0, 0, 1, 1, 1]))
    assert r["group_of_task"] == {"a": 0, "b": 1}
    assert r["tasks_recovered"] == 0


def test_singleton_groups_are_not_counted():
    r = grouping_scores(["a", "b", "b", "c"], np.array([0, 1, 1, 2]))
    assert r["n_groups"] == 1
    assert r["tasks_recovered"] == 3  # a and c are single demos, each alone in a group


def test_grouping_rejects_bad_labels_as_internal_errors():
    """Labels come from our learners: a bad one is a bug (traceback, exit 1), so a
    plain ValueError, never the user-input InputError (exit 2)."""
    for pred in (np.array([0, 1, 2]), np.array([0, -2])):
        with pytest.raises(ValueError) as err:
            grouping_scores(["a", "b"], pred)
        assert not isinstance(err.value, InputError)


@settings(max_examples=30, deadline=None)
@given(
    st.lists(st.sampled_from("abc"), min_size=2, max_size=12).flatmap(
        lambda t: st.tuples(
            st.just(t), st.lists(st.integers(-1, 3), min_size=len(t), max_size=len(t))
        )
    ),
    st.permutations([0, 1, 2, 3]),
)
def test_grouping_invariant_to_group_ids(case, perm):
    true, pred = case
    pred = np.array(pred)
    renamed = np.where(pred >= 0, np.array(perm)[np.maximum(pred, 0)] + 10, -1)
    a, b = grouping_scores(true, pred), grouping_scores(true, renamed)
    assert a["ari"] == pytest.approx(b["ari"])
    assert a["per_task"] == b["per_task"] and a["n_groups"] == b["n_groups"]
    for task, g in a["group_of_task"].items():
        h = b["group_of_task"][task]
        assert (g is None and h is None) or perm[g] + 10 == h


SHARED_SPEC = """
name = "shared"
framings = ["robot", "object", "start"]
demos_per_task = 4
[defaults]
object = { x = [-1.0, 1.0], y = [1.0, 2.0] }
start = { x = [-0.25, 0.25], y = [-1.5, -1.25] }
[[tasks]]
name = "home-word"
speech = "home"
response = { kind = "reach", target = "origin", speed = 0.5 }
framing = "robot"
[[tasks]]
name = "wide"
speech = "wide"
response = { kind = "circle", radius = 0.77, center = "start", speed = 0.8 }
framing = "start"
[[tasks]]
name = "home-wave"
gesture = "Sshape"
response = { kind = "reach", target = "origin", speed = 0.9 }
framing = "robot"
[[tasks]]
name = "narrow"
speech = "narrow"
response = { kind = "circle", radius = 0.62, center = "start", speed = 0.8 }
framing = "start"
[[tasks]]
name = "home-start"
speech = "back"
response = { kind = "reach", target = "origin", speed = 0.7 }
framing = "start"
"""


def test_policy_classes_join_only_equal_responses_in_equal_framings():
    tasks = parse_spec(tomllib.loads(SHARED_SPEC), "SHARED_SPEC").tasks
    classes = policy_classes(tasks)
    # Speed aside, the two robot-framed reaches to the origin ask for one policy.
    assert classes["home-word"] == classes["home-wave"] == "home-word = home-wave"
    # Not a resemblance: other radius, or the same response in another framing.
    for own in ("wide", "narrow", "home-start"):
        assert classes[own] == own
    assert policy_classes(list(reversed(tasks)))["home-word"] == "home-wave = home-word"
    # A class label never takes the name of a task.
    names = ["a", "w", "b", "n", "a = b"]
    odd = [dataclasses.replace(t, name=n) for t, n in zip(tasks, names, strict=True)]
    assert policy_classes(odd)["a"] == "(a = b)" and policy_classes(odd)["a = b"] == "a = b"


def test_tasks_sharing_a_policy_may_share_a_group_or_not():
    true = ["a"] * 4 + ["b"] * 4 + ["c"] * 4
    classes = {"a": "a = b", "b": "a = b", "c": "c"}
    one = np.array([0] * 8 + [1] * 4)  # a and b in one group: scored as one task
    r = grouping_scores(true, one, classes)
    assert r["ari"] == pytest.approx(1.0)
    assert r["ari_as_written"] == pytest.approx(adjusted_rand_score(true, one))
    assert r["tasks_recovered"] == 3 and r["n_tasks"] == 3
    assert r["per_task"] == {"a": True, "b": True, "c": True}
    assert r["group_of_task"] == {"a": 0, "b": 0, "c": 1}
    assert r["shared_policies"] == [["a", "b"]]
    assert r["scored_as"] == {"a": "a = b", "b": "a = b", "c": "c"}
    # One group each: right as written.
    apart = np.array([0] * 4 + [2] * 4 + [1] * 4)
    r = grouping_scores(true, apart, classes)
    assert r["per_task"] == {"a": True, "b": True, "c": True}
    assert r["ari"] == pytest.approx(1.0) and r["scored_as"]["a"] == "a"
    # Half of a with b: the majority groups differ, so scored as written (wrong).
    mixed = np.array([0, 0, 2, 2] + [2] * 4 + [1] * 4)
    r = grouping_scores(true, mixed, classes)
    assert r["per_task"] == {"a": False, "b": False, "c": True}
    assert r["ari"] == pytest.approx(r["ari_as_written"])
    assert r["ari"] < 1.0
    # Without classes (or with every task its own), the tasks as written.
    plain = grouping_scores(true, one)
    assert plain == grouping_scores(true, one, {t: t for t in "abc"})
    assert plain["tasks_recovered"] == 1 and plain["shared_policies"] == []
    with pytest.raises(ValueError, match="classes"):
        grouping_scores(true, one, {"a": "a", "b": "b"})


def test_a_run_selects_a_group_of_the_tests_policy_rightly():
    from types import SimpleNamespace as NS

    from gavagai.experiment import evaluate_learner

    spec = parse_spec(tomllib.loads(SHARED_SPEC), "SHARED_SPEC")
    names = [t.name for t in spec.tasks]  # home-word, wide, home-wave, narrow, home-start
    demos = [NS(task=t) for t in names for _ in range(4)]
    tests = [NS(task=t) for t in names]
    framings = ["robot", "start", "start", "start", "robot"]
    for labels, selected in [
        # Both reaches to the origin in group 0; the home-start test picks it (wrong).
        ([0] * 4 + [1] * 4 + [0] * 4 + [2] * 4 + [3] * 4, [0, 1, 0, 2, 0]),
        # One group each (0 and 4): picking either for either test is right.
        ([0] * 4 + [1] * 4 + [4] * 4 + [2] * 4 + [3] * 4, [4, 1, 0, 2, 0]),
    ]:
        learner = NS(labels_=np.array(labels), group_framings_=framings)
        ev = evaluate_learner(spec, demos, tests, NS(learner=learner, selected=selected))
        assert ev.grouping["tasks_recovered"] == 5 and ev.grouping["ari"] == pytest.approx(1.0)
        assert ev.selection_per_task == {n: float(n != "home-start") for n in names}
        assert ev.framing_accuracy == pytest.approx(1.0)
    assert ev.group_tasks["0"] == "home-word" and ev.group_tasks["4"] == "home-wave"


def test_framing_accuracy_exact_names_only():
    r = framing_accuracy(
        {"a": 0, "b": 1, "c": None},
        ["object", "robot+object"],
        {"a": "object", "b": "robot", "c": "robot"},
    )
    assert r["per_task"] == {"a": True, "b": False, "c": False}
    assert r["accuracy"] == pytest.approx(1 / 3)
    assert r["accuracy_assigned"] == pytest.approx(1 / 2)
    assert r["n_assigned"] == 2
    assert r["predicted"] == {"a": "object", "b": "robot+object", "c": None}
    d = framing_accuracy({"a": 7}, {7: "robot"}, {"a": "robot"})
    assert d["accuracy"] == 1.0


def _task(name, framing, response):
    from types import SimpleNamespace

    return SimpleNamespace(name=name, framing=framing, response=response)


def test_equivalent_framings_only_where_the_teacher_is_rotation_symmetric():
    tasks = [
        _task("ring", "object", Circle(center=Point("object"))),
        _task("reach", "start-object", Reach(target=Point("object"))),
        _task("home", "start-origin", Reach(target=Point("origin"))),
        _task("home0", "robot", Reach(target=Point("fixed", (0.0, 0.0)))),
        _task("ring-off", "robot", Circle(center=Point("fixed", (0.3, 0.2)))),
        _task("box", "object", Square(at=Point("object"))),
        _task("near", "robot", Reach(target=Point("fixed", (0.01, 0.0)))),
        _task("own", "start", Circle(center=Point("start"))),
    ]
    right = equivalent_framings(tasks)
    assert right == {
        "ring": {"object", "start-object"},
        "reach": {"object", "start-object"},
        "home": {"robot", "start-origin"},
        "home0": {"robot", "start-origin"},
        "ring-off": {"robot"},
        "box": {"object"},
        "near": {"robot"},
        "own": {"start"},
    }
    r = framing_accuracy(
        {t.name: i for i, t in enumerate(tasks)},
        [
            "start-object",
            "object",
            "robot",
            "start-origin",
            "start-origin",
            "start-object",
            "start-origin",
            "start",
        ],
        {t.name: t.framing for t in tasks},
        right,
    )
    assert [r["per_task"][t.name] for t in tasks] == [
        True,
        True,
        True,
        True,
        False,
        False,
        False,
        True,
    ]


def _rotated_plan_error(response, angle: float, seed: int) -> float:
    """How far apart (largest distance from a point of one to the other, both ways)
    the plan from a start turned by ``angle`` about the object and the plan from the
    start, turned the same way, lie (same random draws). As point sets: the two
    plans sample their paths differently."""
    from scipy.spatial import cKDTree

    obj, start = np.array([0.4, 1.2]), np.array([-0.9, -0.6])
    c, s = np.cos(angle), np.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    a = response.plan(start, obj, np.random.default_rng(seed), contact_offset=0.1).points
    b = response.plan(
        obj + rot @ (start - obj), obj, np.random.default_rng(seed), contact_offset=0.1
    )
    turned = obj + (a - obj) @ rot.T
    return max(cKDTree(b.points).query(turned)[0].max(), cKDTree(turned).query(b.points)[0].max())


def test_a_circle_and_a_reach_at_the_object_turn_with_the_start():
    """What ``equivalent_framings`` relies on, on a fixed grid (seeds 0-9, 12 turns):
    the teacher's plan from a start turned about the object is its plan turned,
    within the circle's wobble (its phases are uniform, but the same draws put them
    at the same world angles: largest 0.049 units at r = 0.5) and exactly for a
    reach; a square's (0.25 or more) and an off-centre circle's (0.28) are not."""
    r = 0.5
    for seed in range(10):
        for angle in np.linspace(0.3, 6.0, 12):
            assert (
                _rotated_plan_error(Circle(center=Point("object"), radius=r), angle, seed)
                < 0.15 * r
            )
            assert _rotated_plan_error(Reach(target=Point("object")), angle, seed) < 1e-9
            off = Circle(center=Point("fixed", (0.3, 0.2)), radius=r)
            assert _rotated_plan_error(off, angle, seed) > 0.2
            if 0.5 < angle % (np.pi / 2) < np.pi / 2 - 0.5:
                box = Square(at=Point("object"), side=1.0)
                assert _rotated_plan_error(box, angle, seed) > 0.2


# ------------------------------------------------------------------ geometry helpers


def test_circle_fit_recovers_a_short_noisy_arc():
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, np.pi / 2, 200)
    p = np.array([1.0, -2.0]) + 0.7 * np.column_stack([np.cos(t), np.sin(t)])
    p += rng.normal(0, 0.01, p.shape)
    c, r = shapes.fit_circle(p)
    assert np.linalg.norm(c - [1.0, -2.0]) < 0.02 and abs(r - 0.7) < 0.02


def test_distance_to_polyline_against_exact_segments():
    rng = np.random.default_rng(0)
    poly = rng.uniform(-1, 1, (6, 2))
    pts = rng.uniform(-1.5, 1.5, (50, 2))

    def exact(q):
        best = np.inf
        for a, b in itertools.pairwise(poly):
            u = np.clip((q - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
            best = min(best, np.linalg.norm(q - a - u * (b - a)))
        return best

    got = shapes.distance_to_polyline(pts, poly, step=0.002)
    assert np.max(np.abs(got - [exact(q) for q in pts])) <= 0.001 + 1e-12


def test_winding_and_signed_area_closed_forms():
    t = np.linspace(0, -3 * np.pi, 301)  # 1.5 laps clockwise
    p = np.column_stack([np.cos(t), np.sin(t)])
    assert shapes.winding(p, np.zeros(2)) == pytest.approx(-1.5)
    sq = np.array([[0, 0], [2, 0], [2, 2], [0, 2.0]])
    assert shapes.signed_area(sq) == pytest.approx(4.0)
    assert shapes.signed_area(sq[::-1]) == pytest.approx(-4.0)


# ------------------------------------------------------------------ circles

CIRCLE = Circle(center=Point("object"), radius=0.5, direction="ccw", laps=2)


def test_good_circle_succeeds_and_is_json():
    r = run(CIRCLE, good_closed(CIRCLE), task="a")
    assert r["success"], r["failed"]
    m = r["metrics"]
    assert m["centre_error_rel"] < 0.05 and m["radius_error_rel"] < 0.03
    assert m["laps"] == pytest.approx(2.0, abs=0.15) and m["winding"] > 0
    assert r["task"] == "a" and r["kind"] == "circle"
    json.dumps(r, allow_nan=False)


def test_circle_wrong_direction_fails():
    cw = Circle(center=Point("object"), radius=0.5, direction="cw", laps=2)
    r = run(CIRCLE, good_closed(cw))
    assert not r["success"] and "direction" in r["failed"]


def test_circle_wrong_centre_fails():
    off = Circle(center=Point("fixed", (OBJ[0] + 0.3, OBJ[1])), radius=0.5, laps=2)
    r = run(CIRCLE, good_closed(off))
    assert not r["success"] and "centre" in r["failed"]
    assert r["metrics"]["centre_error"] == pytest.approx(0.3, abs=0.03)


def test_circle_collapsing_into_the_middle_after_one_lap_fails():
    lap = nominal_shape(CIRCLE, START, OBJ)
    hand = timed(with_approach(START, collapse(lap, OBJ, 1.0, 1.0)))
    r = run(CIRCLE, hand)
    assert not r["success"] and "no_drift" in r["failed"]
    assert r["metrics"]["late_size_rel"] < 0.6


def test_square_given_for_a_circle_fails_roundness():
    sq = Square(side=1.0, corner="center", at=Point("object"), direction="ccw", laps=2)
    r = run(CIRCLE, good_closed(sq))
    assert not r["success"] and "round" in r["failed"]


def test_circle_laps_bounds():
    assert not run(CIRCLE, good_closed(CIRCLE, laps=0.6))["checks"]["laps"]
    assert not run(CIRCLE, good_closed(CIRCLE, laps=5.0, speed=2.0))["checks"]["laps"]
    assert run(CIRCLE, good_closed(CIRCLE, laps=1.2))["checks"]["laps"]


def test_circle_that_never_arrives_fails():
    hand = timed(np.linspace(START, OBJ - [0, 1.5], 60))
    r = run(CIRCLE, hand)
    assert not r["success"]
    json.dumps(r, allow_nan=False)


@pytest.mark.parametrize(
    "resp",
    [CIRCLE, Square(), Triangle(), Push(), Reach(target=Point("object")), Lasa(shape="WShape")],
    ids=lambda r: r.kind,
)
def test_a_hand_that_never_moves_fails_every_kind(resp):
    still = np.tile(START, (100, 1))
    extra = {}
    if isinstance(resp, Push):
        extra["object_path"] = np.tile(OBJ, (100, 1))
    if isinstance(resp, Lasa):
        extra = {"demos": lasa_demos("WShape", 3, 0), "framed_hand": still - START}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = run(resp, still, **extra)
    assert not r["success"]
    json.dumps(r, allow_nan=False)


def test_circle_around_the_start_from_its_centre():
    resp = Circle(center=Point("start"), radius=0.4, direction="cw", laps=1.5)
    r = run(resp, good_closed(resp))
    assert r["success"], r["failed"]


# ------------------------------------------------------------------ squares and triangles

SQUARE = Square(side=0.5, corner="bottom-right", at=Point("object"), direction="ccw", laps=2)
TRIANGLE = Triangle(side=1.0, corner="center", at=Point("fixed", (-1.0, 0.0)), direction="cw")


@pytest.mark.parametrize("resp", [SQUARE, TRIANGLE], ids=["square", "triangle"])
def test_good_polygon_succeeds(resp):
    obj = np.array([-0.5, -0.8])
    r = run(resp, good_closed(resp, obj=obj), obj=obj)
    assert r["success"], r["failed"]
    m = r["metrics"]
    assert m["distance_p90_rel"] < 0.05 and m["coverage"] == 1.0 and m["corner_score"] > 0.9
    assert m["laps"] == pytest.approx(2.0, abs=0.15)


def test_circle_given_for_a_square_fails_on_corners():
    # The best circle for a unit square (radius 0.574) stays within 0.13 of the whole
    # outline: only the corner check tells it from a square.
    sq = Square(side=1.0, corner="center", at=Point("object"), direction="cw", laps=2)
    circ = Circle(center=Point("object"), radius=0.574, direction="cw", laps=2)
    r = run(sq, good_closed(circ))
    assert not r["success"] and r["failed"] == ["corners"]
    assert abs(r["metrics"]["corner_score"]) < 0.2


def test_square_wrong_direction_fails():
    cw = Square(side=0.5, corner="bottom-right", at=Point("object"), direction="cw", laps=2)
    obj = np.array([-0.5, -0.8])
    r = run(SQUARE, good_closed(cw, obj=obj), obj=obj)
    assert not r["success"]
    assert {"orientation", "direction"} <= set(r["failed"])


def test_square_at_the_wrong_place_fails():
    obj = np.array([-0.5, -0.8])
    r = run(SQUARE, good_closed(SQUARE, obj=obj + RIGHT), obj=obj)
    assert not r["success"] and "distance" in r["failed"]


def test_triangle_drifting_into_the_middle_fails():
    """The paper's failure: a few correct laps, then into the middle."""
    lap = nominal_shape(TRIANGLE, START, OBJ)
    centroid = np.array([-1.0, 0.0])
    r = run(TRIANGLE, timed(with_approach(START, collapse(lap, centroid, 2.0, 1.2))))
    assert not r["success"] and "no_drift" in r["failed"]
    # The same laps without the collapse pass.
    assert run(TRIANGLE, timed(with_approach(START, laps_of(lap, 2.0))))["success"]


@settings(max_examples=8, deadline=None)
@given(st.floats(-2, 2), st.floats(-2, 2))
def test_polygon_metrics_invariant_to_translation(dx, dy):
    obj = np.array([-0.5, -0.8])
    hand = good_closed(SQUARE, obj=obj)
    a = run(SQUARE, hand, obj=obj)
    d = np.array([dx, dy])
    b = run(SQUARE, hand + d, start=START + d, obj=obj + d)
    assert a["checks"] == b["checks"]
    for k in ("distance_p90_rel", "coverage", "corner_score", "laps", "late_size_rel"):
        assert a["metrics"][k] == pytest.approx(b["metrics"][k], abs=0.02)


# ------------------------------------------------------------------ the teacher as a rater's gold


def test_teacher_demos_pass_their_task_and_fail_the_others():
    """Each exp1 demonstration is adequate for its own task and for no other."""
    tasks = EXP1.tasks
    for i, ta in enumerate(tasks):
        rng = np.random.default_rng(40 + i)
        obj, start = ta.object.sample(rng), ta.start.sample(rng)
        _, hand = response_path(ta.response, start, obj, rng, rate_hz=RATE)
        for tb in tasks:
            ok = run(tb.response, hand, start=start, obj=obj)["success"]
            assert ok == (ta.name == tb.name), (ta.name, tb.name)


# ------------------------------------------------------------------ LASA


def lasa_demos(shape: str, n: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        start = np.array([rng.uniform(-0.25, 0.25), rng.uniform(-1.5, -1.25)])
        _, p = response_path(Lasa(shape=shape), start, OBJ, rng, rate_hz=RATE)
        out.append(p - start)  # the start framing
    return out


def test_lasa_leave_one_out_and_wrong_letter():
    ws, ls = lasa_demos("WShape", 5, 1), lasa_demos("LShape", 4, 2)
    w = Lasa(shape="WShape")
    r = run(w, ws[4] + START, demos=ws[:4], framed_hand=ws[4])
    assert r["success"], r["failed"]
    assert r["metrics"]["dtw_median"] <= r["thresholds"]["dtw_max"]
    bad = run(w, ls[0] + START, demos=ws[:4], framed_hand=ls[0])
    assert not bad["success"] and "dtw" in bad["failed"]
    json.dumps(r, allow_nan=False)


def test_lasa_half_a_stroke_fails_the_endpoint():
    ws = lasa_demos("WShape", 5, 1)
    half = ws[4][: len(ws[4]) // 2]
    r = run(Lasa(shape="WShape"), half + START, demos=ws[:4], framed_hand=half)
    assert not r["success"] and "endpoint" in r["failed"]


def test_lasa_needs_demos():
    with pytest.raises(ValueError, match="demos"):
        run(Lasa(shape="WShape"), np.zeros((5, 2)))


# ------------------------------------------------------------------ push and reach


def pushed(response: Push, start, obj, factor=1.0, turn_deg=0.0):
    """A teacher push and the object carried along ``factor`` times as far, turned."""
    _, hand = response_path(response, start, obj, 0, rate_hz=RATE)
    u = response.heading_vector(start, obj)
    contact = obj - 0.2 * u
    advance = np.maximum.accumulate(np.maximum((hand - contact) @ u, 0.0)) * factor
    a = np.deg2rad(turn_deg)
    v = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]) @ u
    return hand, obj + advance[:, None] * v


@pytest.mark.parametrize("heading", ["away", "from-start"])
def test_push_good(heading):
    resp = Push(distance=0.5, heading=heading)
    hand, objp = pushed(resp, START, OBJ)
    r = run(resp, hand, object_path=objp)
    assert r["success"], r["failed"]
    assert r["metrics"]["progress"] == pytest.approx(1.0, abs=0.1)


def test_push_bad():
    resp = Push(distance=0.5, heading="from-start")
    hand, _ = pushed(resp, START, OBJ)
    still = np.tile(OBJ, (len(hand), 1))
    r = run(resp, hand, object_path=still)
    assert not r["success"] and set(r["failed"]) == {"direction", "distance"}
    _, sideways = pushed(resp, START, OBJ, turn_deg=45)
    assert run(resp, hand, object_path=sideways)["failed"] == ["direction"]
    _, far = pushed(resp, START, OBJ, factor=2.5)
    assert run(resp, hand, object_path=far)["failed"] == ["distance"]
    _, short = pushed(resp, START, OBJ, factor=0.4)
    assert run(resp, hand, object_path=short)["failed"] == ["distance"]
    with pytest.raises(ValueError, match="object_path"):
        run(resp, hand)


def test_reach():
    resp = Reach(target=Point("origin"))
    start = np.array([0.8, 1.8])
    _, hand = response_path(resp, start, OBJ, 0, rate_hz=RATE)
    assert run(resp, hand, start=start)["success"]
    k = len(hand) * 3 // 4  # stops three quarters of the way
    short = np.concatenate([hand[:k], np.repeat(hand[k - 1 : k], 10, axis=0)])
    r = run(resp, short, start=start)
    assert not r["success"] and r["failed"] == ["target"]
    moving = np.concatenate([hand, hand[-1] + np.outer(np.arange(1, 6), [0.02, 0.0])])
    assert run(resp, moving, start=start)["failed"] == ["rest"]


# ------------------------------------------------------------------ aggregation


def test_success_table_counts_and_means():
    obj = np.array([-0.5, -0.8])
    good = run(SQUARE, good_closed(SQUARE, obj=obj), obj=obj, task="d")
    bad = run(SQUARE, good_closed(SQUARE, obj=obj + RIGHT), obj=obj, task="d")
    circ = run(CIRCLE, good_closed(CIRCLE), task="a")
    t = success_table([good, bad, circ])
    d = t["per_task"]["d"]
    assert (d["n"], d["n_success"], d["rate"]) == (2, 1, 0.5)
    assert d["failed"] == {k: 1 for k in bad["failed"]}
    assert d["metrics"]["coverage"] == pytest.approx(
        (good["metrics"]["coverage"] + bad["metrics"]["coverage"]) / 2
    )
    assert t["per_task"]["a"]["rate"] == 1.0 and t["per_task"]["a"]["kind"] == "circle"
    assert t["overall"] == {"n": 3, "n_success": 2, "rate": pytest.approx(2 / 3)}
    json.dumps(t, allow_nan=False)
    with pytest.raises(ValueError):
        success_table([{**good, "task": None}])


@pytest.mark.slow
def test_calibration_teacher_confusion_is_the_identity():
    """The calibration of docs/metrics.md: 20 contexts per exp1 task, 5 LASA letters x 10.

    Every teacher demonstration must pass its own task and fail the four others; every
    held-out LASA demonstration must pass against four others of its letter and fail
    against the other letters.
    """
    for i in range(20):
        for j, ta in enumerate(EXP1.tasks):
            rng = np.random.default_rng(1000 * i + j)
            obj, start = ta.object.sample(rng), ta.start.sample(rng)
            _, hand = response_path(ta.response, start, obj, rng, rate_hz=RATE)
            for tb in EXP1.tasks:
                ok = run(tb.response, hand, start=start, obj=obj)["success"]
                assert ok == (ta.name == tb.name), (i, ta.name, tb.name)
    letters = ["LShape", "RShape", "WShape", "Sshape", "PShape"]
    for i in range(10):
        demos = {x: lasa_demos(x, 5, 100 * i + k) for k, x in enumerate(letters)}
        for a in letters:
            rep = demos[a][4]
            for b in letters:
                r = run(Lasa(shape=b), rep + START, demos=demos[b][:4], framed_hand=rep)
                assert r["success"] == (a == b), (i, a, b, r["failed"])
