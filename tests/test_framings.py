"""Framings: the coordinate systems the learner may see its hand in."""

from __future__ import annotations

import numpy as np

from gavagai.perception import framings
from gavagai.teacher import spec


def test_every_spec_framing_is_implemented():
    assert set(spec.FRAMINGS) <= set(framings.FRAMINGS)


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
