"""Adoption: a demonstration the grouping left out joins the group that its context
and its movement both point to, and no other."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from gavagai.learning.learner import Demonstration, Learner
from gavagai.learning.presets import make_learner


def _demo(moved: float = 0.0) -> Demonstration:
    z = np.zeros((5, 2))
    return Demonstration(z, z, np.zeros(2), np.zeros(2), 1.0, moved)


def _case():
    """Groups 0-2 of four, contexts around (0, 0), (5, 0), (0, 5); rows 12-15 left
    out, with contexts near group 1; weights per framing (two framings)."""
    rng = np.random.default_rng(0)
    centres = np.array([[0, 0], [5, 0], [0, 5], [5, 0.2]], float)
    contexts = np.vstack([c + rng.normal(0, 0.3, (4, 2)) for c in centres])
    labels = np.r_[np.repeat([0, 1, 2], 4), [-1] * 4]
    w = np.zeros((2, 16, 16))
    # Row 12 moves like group 1, row 13 like group 2 (context says 1); row 14 like
    # group 1 but it moved the object and group 1 never does; row 15 like nothing.
    w[1, 12, 4:8] = w[1, 4:8, 12] = 1.0
    w[0, 13, 8:12] = w[0, 8:12, 13] = 1.0
    w[1, 14, 4:8] = w[1, 4:8, 14] = 1.0
    w -= 0.5 * np.eye(16)[None]
    demos = [_demo(0.3 if i == 14 else 0.0) for i in range(16)]
    return contexts, labels, [0, 1, 0], demos, w


def _grouping(w: np.ndarray) -> SimpleNamespace:
    """A fitted grouping as adoption reads it: blocks of the pair similarities."""
    return SimpleNamespace(pair_weights_=SimpleNamespace(block=lambda f, r, c: w[f][np.ix_(r, c)]))


def test_only_a_demonstration_whose_context_and_movement_agree_is_adopted():
    contexts, labels, framings, demos, w = _case()
    learner = Learner(("robot", "object"), adopt=True)
    learner.grouping_ = _grouping(w)
    out = learner._adopt(contexts, labels, framings, demos)
    np.testing.assert_array_equal(out[:12], labels[:12])
    assert out[12:].tolist() == [1, -1, -1, -1]
    assert learner.adopted_.tolist() == [12]


def test_adoption_is_off_by_default_and_needs_the_weights():
    contexts, labels, framings, demos, w = _case()
    learner = Learner(("robot", "object"))
    learner.grouping_ = _grouping(w)
    np.testing.assert_array_equal(learner._adopt(contexts, labels, framings, demos), labels)
    learner.adopt, learner.grouping_ = True, SimpleNamespace()
    with pytest.raises(ValueError, match="pair_weights_"):
        learner._adopt(contexts, labels, framings, demos)


def test_adoption_is_a_parameter_of_the_default_learner_off_unless_asked():
    """Off by default: on experiment 2 it adopts the reaches the paper leaves out."""
    assert not make_learner("default", ("robot",), 0).adopt
    assert not make_learner("paper", ("robot",), 0).adopt
    assert make_learner("default", ("robot",), 0, adopt=True).adopt


def test_with_one_group_nothing_is_adopted():
    """One group: the selector and the movement can only name it, which says nothing
    (the studio's two circles and a square: the square stays out)."""
    contexts, labels, _, demos, w = _case()
    labels = np.where(labels == 1, 0, -1)
    learner = Learner(("robot", "object"), adopt=True)
    learner.grouping_ = _grouping(w)
    np.testing.assert_array_equal(learner._adopt(contexts, labels, [1], demos), labels)
