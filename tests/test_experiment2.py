"""Experiment 2 end to end (seed 0), with the paper's framings and with start-origin.

Asserted on metrics computed afresh by the whole pipeline in this session.
"""

from __future__ import annotations

import pytest

from gavagai.experiment import run_experiment
from gavagai.teacher.spec import load_spec

pytestmark = pytest.mark.slow

PAPER_TASKS = ["1-L", "2-R", "3-W", "4-circle", "5-square", "6-push"]


@pytest.fixture(scope="module")
def exp2(tmp_path_factory):
    spec = load_spec("experiments/exp2.toml")
    out = tmp_path_factory.mktemp("e2") / "exp2"
    return run_experiment(spec, out, video=False, show_progress=False)["learners"]["default"]


@pytest.fixture(scope="module")
def exp2_beyond(tmp_path_factory):
    spec = load_spec("experiments/exp2_beyond.toml")
    out = tmp_path_factory.mktemp("e2b") / "exp2_beyond"
    return run_experiment(spec, out, video=False, show_progress=False)["learners"]["default"]


def test_exp2_tasks_1_to_6_recovered_with_right_framing(exp2):
    g = exp2["grouping"]
    for task in PAPER_TASKS:
        assert g["per_task"][task], f"task {task} not recovered exactly"
        assert exp2["framing"]["per_task"][task], f"task {task} framing wrong"


def test_exp2_selection_and_reproduction_per_task(exp2):
    per = exp2["reproduction"]["per_task"]
    for task in PAPER_TASKS:
        assert exp2["selection_per_task"][task] >= 0.95, task
        assert per[task]["rate"] >= 0.9, (task, per[task])


def test_exp2_task_7_is_reported_honestly(exp2):
    """With the paper's framings no framing makes task 7's reaches alike."""
    assert not exp2["grouping"]["per_task"]["7-reach"]


def test_exp2_push_really_moves_the_object(exp2):
    pushes = [r for r in exp2["reproduction"]["runs"] if r["task"] == "6-push"]
    assert pushes and all(r["metrics"]["displacement"] >= 0.5 for r in pushes)


def test_exp2_beyond_recovers_all_seven_tasks(exp2_beyond):
    g = exp2_beyond["grouping"]
    assert g["tasks_recovered"] == 7 == g["n_tasks"]
    assert exp2_beyond["framing_accuracy"] == 1.0
    reach = next(gr for gr in exp2_beyond["groups"] if set(gr["true_tasks"]) == {"7-reach"})
    assert reach["framing"] == "start-origin"


def test_exp2_beyond_selection_and_reproduction(exp2_beyond):
    per = exp2_beyond["reproduction"]["per_task"]
    for task in [*PAPER_TASKS, "7-reach"]:
        assert exp2_beyond["selection_per_task"][task] >= 0.95, task
        assert per[task]["rate"] >= 0.9, (task, per[task])


def test_exp1_with_start_origin_still_finds_five_tasks(tmp_path):
    import dataclasses

    spec = load_spec("experiments/exp1.toml")
    spec = dataclasses.replace(spec, framings=(*spec.framings, "start-origin"))
    from gavagai.experiment import learn, make_env, perceive_demonstrations, speech_episode
    from gavagai.teacher.demos import make_episodes

    demos, tests = make_episodes(spec)
    perceive_demonstrations(demos, make_env(spec))
    result = learn(spec, demos, tests, "default", speech_episode(spec), None)
    from gavagai.evaluation.metrics import grouping_scores

    scores = grouping_scores([d.task for d in demos], result.learner.labels_)
    assert scores["tasks_recovered"] == 5
