"""Framing choice that sees goals: reaches and pushes towards the object, towards
the origin and along the start-to-object heading, and a stroke drawn from the hand
start when starts vary little.

Policy similarity compares directions only; for such short straight movements
several framings make them look alike, and only one makes them end at the same
place. The fast tests give the learner the teacher's own paths (no body); the slow
one runs a spec written here through the whole pipeline and judges it by the
project's success metrics.
"""

from __future__ import annotations

import numpy as np
import pytest

from gavagai.learning.learner import Demonstration
from gavagai.learning.presets import make_learner
from gavagai.teacher.responses import response_path
from gavagai.teacher.spec import parse_spec

RATE = 20.0
FRAMINGS = ("robot", "object", "start", "start-object")

#: One spec, every task a goal-directed movement in its own region of the
#: workspace; the default start box is small (0.5 x 0.25 units).
SPEC = """
name = "goals"
seed = 0
framings = ["robot", "object", "start", "start-object"]
demos_per_task = 4
tests_per_task = 4

[defaults]
object = { x = [-0.5, 0.5], y = [1.25, 1.75] }
start = { x = [-0.25, 0.25], y = [-1.0, -0.75] }
speech = "none"
gesture = "none"

[[tasks]]
name = "reach-object"
object = { x = [-1.5, -0.75], y = [0.25, 1.0] }
response = { kind = "reach", target = "object" }
framing = "object"

[[tasks]]
name = "push-from-start"
object = { x = [0.75, 1.5], y = [0.25, 1.0] }
response = { kind = "push", distance = 0.6, heading = "from-start" }
framing = "start-object"

[[tasks]]
name = "reach-origin"
start = { x = [1.25, 1.75], y = [0.5, 1.0] }
response = { kind = "reach", target = "origin" }
framing = "robot"

[[tasks]]
name = "push-away"
speech = "away"
response = { kind = "push", distance = 0.6 }
framing = "object"

[[tasks]]
name = "stroke"
speech = "letter"
response = { kind = "lasa", shape = "Sshape", size = 1.0 }
framing = "start"
"""


def spec(leave_out: str | None = None):
    """``SPEC``, optionally without one task."""
    import tomllib

    data = tomllib.loads(SPEC)
    data["tasks"] = [t for t in data["tasks"] if t["name"] != leave_out]
    return parse_spec(data, "test_goal_framings.SPEC")


def teacher_demos(seed: int, leave_out: str | None = None, per_task: int = 4):
    """The teacher's paths for every task (4 each), as the learner sees them."""
    s = spec(leave_out)
    rng = np.random.default_rng(seed)
    demos, truth = [], []
    for task in s.tasks:
        for _ in range(per_task):
            start, obj = task.start.sample(rng), task.object.sample(rng)
            t, xy = response_path(task.response, start, obj, rng, rate_hz=RATE)
            vel = np.gradient(xy, 1.0 / RATE, axis=0)
            demos.append(Demonstration(xy, vel, obj, start, float(t[-1] - t[0])))
            truth.append(task.name)
    return s, demos, np.array(truth)


def framing_per_task(learner, truth):
    """True task -> the framing of the group that holds exactly its demonstrations."""
    out = {}
    for g in range(learner.n_groups_):
        members = learner.labels_ == g
        tasks = set(truth[members])
        if len(tasks) == 1 and members.sum() == (truth == next(iter(tasks))).sum():
            out[tasks.pop()] = learner.group_framings_[g]
    return out


def right_tasks(framings, seed, goals):
    """Tasks grouped exactly and given their true framing, by the default learner."""
    s, demos, truth = teacher_demos(seed, None if "start-object" in framings else "push-from-start")
    learner = make_learner("default", framings, seed, goals=goals)
    learner.fit(np.zeros((len(demos), 1)), demos)
    true = {t.name: t.framing for t in s.tasks}
    return {(seed, t) for t, f in framing_per_task(learner, truth).items() if f == true[t]}, true


@pytest.mark.parametrize("framings", [("robot", "object", "start"), FRAMINGS])
def test_seeing_goals_rights_framings_and_breaks_none(framings):
    """On the same demonstrations (seeds 0-4), the framing choice that sees where
    movements go gets every task right that the direction-only choice gets right,
    and more. With the paper's framings the push along the start-to-object
    heading has no true framing among the candidates and is left out."""
    with_goals, without = set(), set()
    for seed in range(5):
        with_goals |= right_tasks(framings, seed, True)[0]
        without |= right_tasks(framings, seed, False)[0]
    assert without <= with_goals
    assert len(with_goals) > len(without)


def test_the_tightest_framing_of_a_reach_is_its_target():
    """Reaches to the object are tightest where they end, in the object frame."""
    _, demos, truth = teacher_demos(1, "push-from-start")
    learner = make_learner("default", ("robot", "object", "start"), 0)
    learner.fit(np.zeros((len(demos), 1)), demos)
    tightest = {}
    for g in range(learner.n_groups_):
        tasks = set(truth[learner.labels_ == g])
        if len(tasks) == 1:
            tightest[tasks.pop()] = int(np.argmin(learner.grouping_.track_error_[g]))
    assert tightest["reach-object"] == 1  # object
    assert tightest["reach-origin"] == 0  # robot


@pytest.mark.slow
def test_goal_directed_spec_end_to_end(tmp_path):
    """The spec above through teacher, body, both learners and reproductions.

    Judged by the project's metrics: every task grouped exactly, with its true
    framing, and at least 3 of its 4 reproductions successful (the default
    learner; before the framing choice saw goals, seed 0 gave 2/5 framings right
    and 10/20 reproductions).
    """
    from gavagai.experiment import run_experiment

    run = run_experiment(spec(), tmp_path / "goals", video=False, show_progress=False)
    report = run["learners"]["default"]
    for task in report["framing"]["per_task"]:
        assert report["grouping"]["per_task"][task], task
        assert report["framing"]["per_task"][task], (task, report["framing"]["predicted"])
        assert report["reproduction"]["per_task"][task]["rate"] >= 0.75, task


#: A reach to the object and a push along the start-to-object heading, from the
#: same regions: the hand moves the same way in every framing until the reach stops.
ALIKE = """
name = "alike"
seed = 0
framings = ["robot", "object", "start", "start-object"]
demos_per_task = 6

[defaults]
object = { x = [-0.5, 0.5], y = [1.25, 1.75] }
start = { x = [-1.0, 1.0], y = [-1.0, -0.5] }
gesture = "none"

[[tasks]]
name = "reach"
speech = "reach"
response = { kind = "reach", target = "object" }
framing = "start-object"

[[tasks]]
name = "push"
speech = "push"
response = { kind = "push", distance = 0.4, heading = "from-start" }
framing = "start-object"

# Unrelated tasks: what "unrelated" looks like (the grouping's background).
[[tasks]]
name = "circle"
speech = "circle"
response = { kind = "circle", center = [1.5, 0.5], radius = 0.4 }
framing = "robot"

[[tasks]]
name = "stroke"
speech = "stroke"
response = { kind = "lasa", shape = "Sshape", size = 1.0 }
framing = "start"
"""


def _pushing_demos(text: str, name: str, seed: int, shifts: bool):
    """The teacher's paths of spec ``text``; a push moved the object by its distance
    (along its heading, given as ``object_shift`` when ``shifts``), the rest did not."""
    import tomllib

    s = parse_spec(tomllib.loads(text), f"test_goal_framings.{name}")
    rng = np.random.default_rng(seed)
    demos, truth = [], []
    for task in s.tasks:
        push = task.response.kind == "push"
        for _ in range(s.demos_per_task):
            start, obj = task.start.sample(rng), task.object.sample(rng)
            t, xy = response_path(task.response, start, obj, rng, rate_hz=RATE)
            vel = np.gradient(xy, 1.0 / RATE, axis=0)
            moved = task.response.distance if push else 0.0
            shift = None
            if shifts:
                shift = moved * task.response.heading_vector(start, obj) if push else np.zeros(2)
            demos.append(Demonstration(xy, vel, obj, start, float(t[-1] - t[0]), moved, shift))
            truth.append(task.name)
    return s, demos, np.array(truth)


def alike_demos(seed: int):
    """The teacher's paths; a push moved the object by its distance, a reach did not."""
    return _pushing_demos(ALIKE, "ALIKE", seed, shifts=False)


def test_a_push_and_a_reach_along_one_heading_stay_apart_by_their_effect():
    """Directions alone merge them (seeds 0-4, without the contact rule: merged in
    every seed); the object moving in one and not the other keeps them apart."""
    merged_without = 0
    for seed in range(5):
        s, demos, truth = alike_demos(seed)
        contexts = np.zeros((len(demos), 1))
        with_rule = make_learner("default", s.framings, seed).fit(contexts, demos)
        found = framing_per_task(with_rule, truth)
        assert found.get("reach") == found.get("push") == "start-object", (seed, found)
        without = make_learner("default", s.framings, seed, contact=False).fit(contexts, demos)
        merged_without += not {"reach", "push"} <= set(framing_per_task(without, truth))
    assert merged_without == 5


PUSHES = """
name = "pushes"
framings = ["robot", "object", "start", "start-object"]
demos_per_task = 8

[defaults]
object = { x = [-0.4, 0.4], y = [0.6, 1.0] }
start = { x = [0.8, 1.8], y = [-1.0, 0.2] }

[[tasks]]
name = "away"
speech = "away"
response = { kind = "push", distance = 0.6, heading = "away" }
framing = "object"

[[tasks]]
name = "along"
speech = "along"
response = { kind = "push", distance = 0.6, heading = "from-start" }
framing = "start-object"

[[tasks]]
name = "stroke"
speech = "stroke"
response = { kind = "lasa", shape = "Sshape", size = 1.0 }
framing = "start"
"""


def push_demos(seed: int):
    """The teacher's paths, each push having moved the object along its heading."""
    return _pushing_demos(PUSHES, "PUSHES", seed, shifts=True)


def test_groups_of_pushes_keep_the_framing_in_which_their_pushes_agree():
    """Starts to one side of the object (seeds 0-3): pushed "away", the object goes
    the same way in the object frame and not in the start-object one; pushed from
    the start, the other way round. Every group of one push (the grouping may split
    "away" by the way its hand goes round the object) keeps its push's framing."""
    for seed in range(4):
        s, demos, truth = push_demos(seed)
        learner = make_learner("default", s.framings, seed).fit(np.zeros((len(demos), 1)), demos)
        true = {t.name: t.framing for t in s.tasks}
        for g in range(learner.n_groups_):
            tasks = set(truth[learner.labels_ == g])
            if len(tasks) == 1:
                assert learner.group_framings_[g] == true[tasks.pop()], (seed, g)


@pytest.mark.slow
def test_a_push_away_takes_the_object_framing_by_its_effect_end_to_end():
    """Development seed 14 of ``gavagai generate``: 3-push ("away", triggered by a
    word) is grouped whole, and its approach from the start agrees best in the
    start-object framing; where it sends the object agrees only in the object one."""
    from gavagai.experiment import collect, gesture_prototype_episode, learn, speech_episode
    from gavagai.teacher.generate import random_spec

    spec = random_spec(14)
    data = collect(spec)
    args = (spec, data.demos, data.tests, "default", speech_episode(spec))
    push = np.array([ep.task == "3-push" for ep in data.demos])
    for effects, framing in ((True, "object"), (False, "start-object")):
        learner = learn(*args, gesture_prototype_episode(spec), effects=effects).learner
        (g,) = set(learner.labels_[push])
        assert g >= 0 and learner.group_framings_[g] == framing, effects


def test_effect_candidates_closed_form():
    """Unit shift directions' RMS spread about their mean, per framing; kept within
    ``1 / theta`` of the smallest."""
    from gavagai.learning.grouping import _effect_candidates

    same = np.tile([0.0, 2.0], (4, 1))
    turned = np.array([[0.0, 1.0], [1.0, 0.0], [0.0, 1.0], [1.0, 0.0]])  # spread sqrt(2)/2
    slight = np.array([[0.0, 1.0], [0.1, 1.0], [0.0, 1.0], [-0.1, 1.0]])
    np.testing.assert_array_equal(
        _effect_candidates([same, turned, slight], np.arange(4), 0.5), [True, False, False]
    )
    np.testing.assert_array_equal(
        _effect_candidates([turned, slight], np.arange(4), 0.5), [False, True]
    )


def test_shifts_of_the_wrong_shape_are_refused():
    from gavagai.learning.grouping import DefaultGrouping

    delta = np.ones((2, 4, 4)) - np.eye(4)
    moved = np.ones(4, bool)
    with pytest.raises(ValueError, match="shifts"):
        DefaultGrouping().fit(delta, moved=moved, shifts=[np.zeros((4, 2))])
    with pytest.raises(ValueError, match=r"shifts\[1\]"):
        DefaultGrouping().fit(delta, moved=moved, shifts=[np.zeros((4, 2)), np.zeros((3, 2))])
