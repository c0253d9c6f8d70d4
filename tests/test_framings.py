"""Framings: the coordinate systems the learner may see its hand in."""

from __future__ import annotations

import numpy as np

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
