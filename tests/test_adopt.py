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
    out, with contexts among group 1's; weights per framing (two framings)."""
    rng = np.random.default_rng(0)
    centres = np.array([[0, 0], [5, 0], [0, 5]], float)
    contexts = np.vstack([c + rng.normal(0, 0.3, (4, 2)) for c in centres])
    contexts = np.vstack([contexts, contexts[4:8].mean(0) + rng.normal(0, 0.02, (4, 2))])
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


def test_a_context_unlike_the_chosen_group_s_is_not_adopted():
    """The selector names a group for any context: experiment 2's task 7, which has
    no group, was given to the group of L. Row 12 moves like group 1 and its context
    is nearest group 1's, but 2.5 units off where group 1's members lie 0.3 apart."""
    contexts, labels, framings, demos, w = _case()
    contexts[12] = [5.0, 2.5]
    learner = Learner(("robot", "object"), adopt=True)
    learner.grouping_ = _grouping(w)
    assert learner._new_selector().fit(contexts, labels).predict(contexts[12:13])[0] == 1
    out = learner._adopt(contexts, labels, framings, demos)
    assert out[12:].tolist() == [-1, -1, -1, -1]


def test_the_context_spread_is_a_leave_one_out_mahalanobis_reach():
    """Typical means no farther from the group's mean (pooled Ledoit-Wolf covariance of
    standardised contexts) than its farthest member is from the mean of the others."""
    from sklearn.covariance import ledoit_wolf

    from gavagai.learning.learner import _ContextSpread

    contexts, labels, _, _, _ = _case()
    spread = _ContextSpread(contexts, labels)
    x = contexts[labels >= 0]
    z = (x - x.mean(0)) / x.std(0)
    g = labels[labels >= 0]
    means = np.array([z[g == k].mean(0) for k in range(3)])
    prec = np.linalg.inv(ledoit_wolf(z - means[g], assume_centered=True)[0])
    for k in range(3):
        zk = z[g == k]
        loo = [zk[j] - np.delete(zk, j, 0).mean(0) for j in range(len(zk))]
        reach = max(r @ prec @ r for r in loo)
        np.testing.assert_allclose(spread.reach_[k], reach, rtol=1e-9)
        inside = means[k] * x.std(0) + x.mean(0)
        assert spread(inside, k)
        assert not spread(inside + 10 * x.std(0), k)


def test_adoption_is_off_by_default_and_needs_the_weights():
    contexts, labels, framings, demos, w = _case()
    learner = Learner(("robot", "object"))
    learner.grouping_ = _grouping(w)
    np.testing.assert_array_equal(learner._adopt(contexts, labels, framings, demos), labels)
    learner.adopt, learner.grouping_ = True, SimpleNamespace()
    with pytest.raises(ValueError, match="pair_weights_"):
        learner._adopt(contexts, labels, framings, demos)


def test_the_default_learner_adopts_and_the_paper_learner_does_not():
    assert make_learner("default", ("robot",), 0).adopt
    assert not make_learner("paper", ("robot",), 0).adopt
    assert not make_learner("default", ("robot",), 0, adopt=False).adopt


def test_with_one_group_nothing_is_adopted():
    """One group: the selector and the movement can only name it, which says nothing
    (the studio's two circles and a square: the square stays out)."""
    contexts, labels, _, demos, w = _case()
    labels = np.where(labels == 1, 0, -1)
    learner = Learner(("robot", "object"), adopt=True)
    learner.grouping_ = _grouping(w)
    np.testing.assert_array_equal(learner._adopt(contexts, labels, [1], demos), labels)


def _stray_case():
    """Groups 0-2 of five around (0, 0), (5, 0), (0, 5) and a group 3 of two around
    (5, 5). Row 4 is labelled 0 but its context lies among group 1's; row 14 of group
    2 likewise among group 1's; row 16 of group 3 as well."""
    rng = np.random.default_rng(1)
    centres = np.array([[0, 0], [5, 0], [0, 5], [5, 5]], float)
    sizes = [5, 5, 5, 2]
    contexts = np.vstack(
        [c + rng.normal(0, 0.3, (n, 2)) for c, n in zip(centres, sizes, strict=True)]
    )
    for row in (4, 14, 16):
        contexts[row] = centres[1] + rng.normal(0, 0.1, 2)
    labels = np.repeat([0, 1, 2, 3], sizes)
    w = np.zeros((2, 17, 17))
    for g, f in enumerate([0, 1, 0, 1]):
        m = np.flatnonzero(labels == g)
        w[f][np.ix_(m, m)] = 1.0
    # Row 4 moves like group 1 and not like its own; row 14 like its own (0.6 to
    # the other four) a little more than like group 1 (0.5): with its own 0 on the
    # diagonal counted, its own group's mean would fall to 0.48; row 16 like group 1.
    w[0, 4, :5] = w[0, :5, 4] = -1.0
    w[1, 4, 5:10] = w[1, 5:10, 4] = 1.0
    w[0, 14, 10:15] = w[0, 10:15, 14] = 0.6
    w[1, 14, 5:10] = w[1, 5:10, 14] = 0.5
    w[1, 16, 5:10] = w[1, 5:10, 16] = 1.0
    idx = np.arange(17)
    w[:, idx, idx] = 0.0
    return contexts, labels, [0, 1, 0, 1], [_demo() for _ in range(17)], w


def test_a_member_that_context_and_movement_place_elsewhere_is_reassigned():
    contexts, labels, framings, demos, w = _stray_case()
    learner = Learner(("robot", "object"), reassign=True)
    learner.grouping_ = _grouping(w)
    out = learner._reassign(contexts, labels, framings, demos)
    assert learner.reassigned_.tolist() == [4]
    expected = labels.copy()
    expected[4] = 1
    # Row 14 stays (its own group, itself left out, is what it moves like most);
    # row 16 stays: its group of two would be left one demonstration.
    np.testing.assert_array_equal(out, expected)


def test_reassignment_is_off_unless_asked_and_the_paper_learner_leaves_it_off():
    contexts, labels, framings, demos, w = _stray_case()
    learner = Learner(("robot", "object"))
    learner.grouping_ = _grouping(w)
    np.testing.assert_array_equal(learner._reassign(contexts, labels, framings, demos), labels)
    assert learner.reassigned_.tolist() == []
    assert make_learner("default", ("robot",), 0).reassign
    assert not make_learner("paper", ("robot",), 0).reassign
    assert not make_learner("default", ("robot",), 0, reassign=False).reassign


def test_reassignment_never_leaves_a_group_a_single_member():
    """Rows 1 and 2 of the three in group 0 both belong, by context and movement,
    with group 1: the first (lowest index) moves, the second stays with row 0."""
    rng = np.random.default_rng(2)
    centres = np.array([[0, 0], [5, 0], [0, 5]], float)
    labels = np.repeat([0, 1, 2], [3, 5, 5])
    contexts = centres[labels] + rng.normal(0, 0.3, (13, 2))
    contexts[1:3] = centres[1] + rng.normal(0, 0.1, (2, 2))
    w = np.where(labels[:, None] == labels[None, :], 1.0, 0.0)
    w[1:3, :3] = w[:3, 1:3] = -1.0
    w[1:3, 3:8] = w[3:8, 1:3] = 1.0
    w = np.stack([w, w])
    w[:, np.arange(13), np.arange(13)] = 0.0
    learner = Learner(("robot", "object"), reassign=True)
    learner.grouping_ = _grouping(w)
    out = learner._reassign(contexts, labels, [0, 0, 0], [_demo() for _ in range(13)])
    assert learner.reassigned_.tolist() == [1]
    assert out[:3].tolist() == [0, 1, 0]
