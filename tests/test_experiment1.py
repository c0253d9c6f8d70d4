"""Experiment 1 end to end (seed 0): the default learner's task metrics.

These assert measured outcomes of the whole pipeline (teacher -> physics ->
perception -> learning -> closed-loop reproduction), computed afresh in the
test session, against the issue's targets; nothing is read from stored outputs.
"""

from __future__ import annotations

import json

import pytest

pytestmark = pytest.mark.slow


def test_five_groups_each_exactly_one_task(exp1_run):
    report = exp1_run[1]["learners"]["default"]
    g = report["grouping"]
    assert g["n_tasks"] == 5
    assert g["n_groups"] == 5
    assert g["tasks_recovered"] == 5
    assert g["ari"] == pytest.approx(1.0)
    for group in report["groups"]:
        assert group["group"] >= 0, "no demonstration left ungrouped"
        assert len(group["members"]) == 4
        assert len(set(group["true_tasks"])) == 1


def test_all_framings_right(exp1_run):
    assert exp1_run[1]["learners"]["default"]["framing_accuracy"] == 1.0


def test_selection_at_least_95_percent(exp1_run):
    assert exp1_run[1]["learners"]["default"]["selection_accuracy"] >= 0.95


def test_all_twenty_reproductions_succeed(exp1_run):
    rep = exp1_run[1]["learners"]["default"]["reproduction"]
    assert rep["n"] == 20
    failed = [(r["test"], r["task"], r["failed"]) for r in rep["runs"] if not r["success"]]
    assert rep["n_success"] == 20, failed


def test_tracking_within_bounds(exp1_run):
    report = exp1_run[1]
    assert report["tracking"]["replay_rms_mm"] <= 1.0
    assert report["learners"]["default"]["tracking"]["reproduction_rms_mm"] <= 1.0


def test_report_files_and_paper_learner_side_by_side(exp1_run):
    out, report = exp1_run
    saved = json.loads((out / "report.json").read_text())
    assert saved == json.loads(json.dumps(report))
    assert saved["schema_version"] == 2 and list(saved["learners"]) == ["default", "paper"]
    for sec in saved["learners"].values():
        assert {"ari", "n_groups", "tasks_recovered", "n_tasks"} <= set(sec["grouping"])
        assert {"framing_accuracy", "selection_accuracy"} <= set(sec)
        assert {"success_rate", "per_task"} <= set(sec["reproduction"])
        assert sec["reproduction"]["n"] == 20
        assert "reproduction_rms_mm" in sec["tracking"]
    assert "replay_rms_mm" in saved["tracking"]
    assert saved["timing_s"]["total"] > 0
    md = (out / "report.md").read_text()
    assert "paper learner" in md and "default learner" in md
    for fig in report["figures"]:
        assert (out / "figures" / fig).stat().st_size > 10_000
    assert (out / "dataset" / "manifest.json").exists()
    assert not (out / "videos").exists()


def test_seed_2s_small_square_is_drawn_its_own_size(exp1_spec):
    """Seed 2's task d (a square of side 0.5 at the object): with the command taken
    where the hand was and held for the control period (Euler's rule), every
    reproduction spiralled out to about 0.61 x 0.62 units and failed its coverage
    (docs/learners.md, "Policies", the hold)."""
    import dataclasses

    from gavagai import experiment as ex
    from gavagai.teacher.demos import speech_episode

    spec = dataclasses.replace(exp1_spec, seed=2)
    data = ex.collect(spec)
    res = ex.learn(
        spec,
        data.demos,
        data.tests,
        "default",
        speech_episode(spec),
        ex.gesture_prototype_episode(spec),
    )
    reps = ex.reproduce_tests(spec, data.demos, data.tests, res, data.env, None)
    squares = [r for r in reps if r.test.task == "d"]
    assert len(squares) == 4
    for r in squares:
        m = r.success["metrics"]
        assert r.success["success"], r.success["checks"]
        assert m["late_size_rel"] < 1.15, m  # 1.22-1.25 with Euler's rule
