"""The default learner's group policy: the spring that holds the hand on the data."""

from __future__ import annotations

import numpy as np
import pytest

from gavagai.learning.policy import PolicyRecipe

DT = 0.02


def _lines(n: int, spread: float = 0.1, length: float = 2.0) -> list[np.ndarray]:
    """``n`` demonstrations along x, side by side at heights spread over +-``spread``."""
    x = np.arange(0.0, length, DT)
    return [np.c_[x, np.full_like(x, y)] for y in np.linspace(-spread, spread, n)]


def _policy(states: list[np.ndarray]):
    velocities = [np.gradient(s, DT, axis=0) for s in states]
    durations = [len(s) * DT for s in states]
    return PolicyRecipe().build(states, velocities, "robot", durations, random_state=0)[0]


@pytest.mark.parametrize("n", [10, 40])
def test_the_centre_is_the_mean_of_each_demonstrations_nearest_state_in_the_tube(n):
    states = _lines(n)
    policy = _policy(states)
    hand = np.array([1.003, 0.1])
    r = policy.tube_
    # By hand: each line within the tube contributes its nearest sample, once.
    near = []
    for s in states:
        d = np.linalg.norm(s - hand, axis=1)
        if d.min() <= r * (1 + 1e-9):
            near.append(s[np.argmin(d)])
    expected = np.mean(near, axis=0) - hand
    np.testing.assert_allclose(policy._centre(hand, 0.0), expected, atol=1e-12)
    # More than one line counts, however many samples the nearest line has nearby.
    assert len(near) > 1 and expected[1] < -0.01


@pytest.mark.parametrize("n", [10, 40])
def test_a_hand_on_the_outermost_demonstration_is_led_inside_the_data(n):
    """Once there were dozens of demonstrations, the spring pulled towards the 8
    nearest states, all on the demonstration the hand was on: a hand on the
    outermost one stayed there (exp1's small square at 40 demonstrations per task
    was reproduced along the outer envelope, docs/learners.md "Policies")."""
    policy = _policy(_lines(n))
    hand, zero = np.array([0.0, 0.1]), np.zeros(2)
    for _ in range(int(1.5 / 0.01)):
        hand = hand + 0.01 * policy.velocity(hand, zero, zero)
    assert hand[0] > 1.0  # it went along the lines
    assert hand[1] < 0.1 - 0.5 * policy.tube_  # and into them, off the edge
