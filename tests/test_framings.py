"""Framings: the coordinate systems the learner may see its hand in."""

from __future__ import annotations

import numpy as np
import pytest

from gavagai.learning.learner import Learner
from gavagai.perception import framings
from gavagai.teacher import spec


def test_every_spec_framing_is_implemented():
    assert set(spec.FRAMINGS) == set(framings.FRAMINGS)


def test_translation_framings():
    hand = np.array([[1.0, 2.0], [1.5, 2.5]])
    obj, start = np.array([0.5, 1.0]), np.array([0.0, -1.4])
    np.testing.assert_allclose(framings.FRAMINGS["robot"].states(hand, obj, start), hand)
    np.testing.assert_allclose(framings.FRAMINGS["object"].states(hand, obj, start), hand - obj)
    np.testing.assert_allclose(framings.FRAMINGS["start"].states(hand, obj, start), hand - start)
    both = framings.FRAMINGS["robot+object"].states(hand, obj, start)
    np.testing.assert_allclose(both, np.c_[hand, hand - obj])
    v = np.array([[0.3, -0.2]])
    for f in framings.FRAMINGS.values():
        np.testing.assert_allclose(f.velocity_to_robot(f.velocities(v, obj, start), obj, start), v)


def test_start_target_framing_makes_reaches_from_any_side_alike():
    target = np.zeros(2)
    for start in ([2.0, 1.0], [-1.5, 2.0], [0.3, -2.2]):
        start = np.array(start)
        path = start + np.linspace(0, 1, 11)[:, None] * (target - start)
        f = framings.FRAMINGS["start-origin"]
        s = f.states(path, np.array([5.0, 5.0]), start)
        d = np.linalg.norm(start)
        np.testing.assert_allclose(s, np.c_[np.linspace(d, 0, 11), np.zeros(11)], atol=1e-12)
        v = f.velocities(np.diff(path, axis=0), np.zeros(2), start)
        assert (v[:, 0] < 0).all() and np.allclose(v[:, 1], 0)
    # The object variant: the same, centred on the object.
    obj = np.array([1.0, 1.0])
    s = framings.FRAMINGS["start-object"].states(np.array([[1.0, 3.0]]), obj, np.array([1.0, 3.0]))
    np.testing.assert_allclose(s, [[2.0, 0.0]])


# ------------------------------------------------------------------ the registry
def test_every_framing_has_its_maths_complexity_and_doc():
    for name, f in framings.FRAMINGS.items():
        assert f.name == name and f.doc.strip() and f.complexity >= 0
    assert framings.FRAMINGS["robot"].complexity < framings.FRAMINGS["object"].complexity
    assert framings.FRAMINGS["object"].complexity < framings.FRAMINGS["robot+object"].complexity


def test_docs_table_lists_every_registered_framing():
    from pathlib import Path

    text = Path(__file__).parents[1].joinpath("docs", "spec.md").read_text()
    for name in framings.FRAMINGS:
        assert f'| `"{name}"` |' in text, name


def test_unknown_and_duplicate_framings_raise():
    with pytest.raises(KeyError, match="unknown framing 'nowhere'"):
        framings.get_framing("nowhere")
    with pytest.raises(KeyError):
        Learner(["robot", "nowhere"]).fit(np.zeros((2, 1)), [])
    with pytest.raises(ValueError, match="already registered"):
        framings.register_framing("robot", complexity=0.0, doc="again")
    with pytest.raises(ValueError, match="doc"):
        framings.register_framing("undocumented", complexity=1.0, doc=" ")
    with pytest.raises(ValueError, match="complexity"):
        framings.register_framing("costly", complexity=-1.0, doc="negative")
    assert "undocumented" not in spec.FRAMINGS and "costly" not in spec.FRAMINGS


@pytest.fixture
def midway():
    """A framing centred midway between the object and the hand start, registered
    from this file alone (and removed afterwards)."""

    @framings.FRAMINGS.add("midway", complexity=1.0)
    def _midway(obj, start):
        """Centred midway between the object and the hand start."""
        return (np.asarray(obj, float) + np.asarray(start, float)) / 2

    yield framings.FRAMINGS["midway"]
    framings.FRAMINGS.remove("midway")
    assert "midway" not in spec.FRAMINGS


def test_a_registered_framing_has_its_maths_and_a_name_specs_may_use(midway):
    assert midway.doc == "Centred midway between the object and the hand start."
    assert "midway" in spec.FRAMINGS
    obj, start = np.array([1.0, 2.0]), np.array([-1.0, 0.0])
    np.testing.assert_allclose(midway.states(np.array([[0.0, 1.0]]), obj, start), [[0, 0]])


MIDWAY_SPEC = """
name = "midway"
seed = 0
framings = ["robot", "object", "midway"]
demos_per_task = 4
tests_per_task = 2

[defaults]
start = { x = [-0.25, 0.25], y = [-1.0, -0.75] }
speech = "none"
gesture = "none"

[[tasks]]
name = "circle"
object = { x = [-1.5, -0.5], y = [0.5, 1.5] }
response = { kind = "circle", center = "object", radius = 0.4 }
framing = "object"

[[tasks]]
name = "home"
object = { x = [0.5, 1.5], y = [0.5, 1.5] }
response = { kind = "reach", target = "origin" }
framing = "robot"
"""


@pytest.mark.slow
def test_a_registered_framing_runs_end_to_end(midway, tmp_path):
    """A spec that offers the new framing, through teacher, body, perception (the
    hand start is perceived in it), both learners and reproductions, judged by
    the project's metrics: the default learner is not misled by it."""
    import tomllib

    from gavagai.experiment import run_experiment

    s = spec.parse_spec(tomllib.loads(MIDWAY_SPEC), "MIDWAY_SPEC")
    run = run_experiment(s, tmp_path / "midway", video=False, show_progress=False)
    assert run["candidate_framings"] == ["robot", "object", "midway"]
    report = run["learners"]["default"]
    assert report["grouping"]["tasks_recovered"] == 2
    assert report["framing_accuracy"] == 1.0
    assert report["reproduction"]["success_rate"] == 1.0
