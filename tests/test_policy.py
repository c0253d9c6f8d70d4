"""The default learner's group policy: the spring that holds the hand on the data."""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import pytest

from gavagai.learning.policy import PolicyRecipe, _nearest_other, moving_span

DT = 0.02


def _lines(n: int, spread: float = 0.1, length: float = 2.0) -> list[np.ndarray]:
    """``n`` demonstrations along x, side by side at heights spread over +-``spread``."""
    x = np.arange(0.0, length, DT)
    return [np.c_[x, np.full_like(x, y)] for y in np.linspace(-spread, spread, n)]


def _policy(states: list[np.ndarray]):
    velocities = [np.gradient(s, DT, axis=0) for s in states]
    durations = [len(s) * DT for s in states]
    return PolicyRecipe().build(states, velocities, "robot", durations, random_state=0)[0]


@pytest.mark.parametrize("m", [2, 3, 8, 33])
def test_nearest_other_equals_a_tree_of_all_but_one_demonstration(m):
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(m)
    states = [
        np.cumsum(rng.normal(0, 0.02, (int(rng.integers(20, 90)), 2)), axis=0) for _ in range(m)
    ]
    states[-1][:5] = states[0][:5]  # shared points: distance 0 across demonstrations
    for i, got in enumerate(_nearest_other(states)):
        others = np.concatenate([s for j, s in enumerate(states) if j != i])
        assert np.array_equal(got, cKDTree(others).query(states[i])[0])
    assert np.all(_nearest_other(states)[0][:5] == 0.0)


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


def _square(side: float, speed: float, laps: int = 2) -> np.ndarray:
    """A square from (0, 0), counter-clockwise, sampled every ``DT`` at ``speed``."""
    corners = np.array([[0, 0], [side, 0], [side, side], [0, side], [0, 0]], float)
    loop = np.concatenate([np.linspace(a, b, 200, endpoint=False) for a, b in pairwise(corners)])
    path = np.concatenate([loop] * laps + [loop[:1]])
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))]
    t = np.arange(0.0, s[-1], speed * DT)
    return np.c_[np.interp(t, s, path[:, 0]), np.interp(t, s, path[:, 1])]


def test_the_midpoint_command_is_the_velocity_half_a_period_ahead():
    states = _lines(5)
    velocities = [np.gradient(s, DT, axis=0) for s in states]
    durations = [len(s) * DT for s in states]
    policy = PolicyRecipe(hold="midpoint").build(states, velocities, "robot", durations, 0)[0]
    hand, zero, period = np.array([0.7, 0.04]), np.zeros(2), 0.05
    ahead = hand + 0.5 * period * policy.velocity(hand, zero, zero)
    np.testing.assert_array_equal(
        policy.command(hand, zero, zero, period), policy.velocity(ahead, zero, zero)
    )
    policy.hold = "start"
    np.testing.assert_array_equal(
        policy.command(hand, zero, zero, period), policy.velocity(hand, zero, zero)
    )
    assert PolicyRecipe.paper().hold == "start" and PolicyRecipe().hold == "midpoint"
    with pytest.raises(ValueError, match="hold"):
        PolicyRecipe(hold="end")


def test_a_closed_figure_held_at_20_hz_keeps_its_size_with_the_midpoint_rule():
    """Euler's rule (the command taken where the hand is and held for the period)
    spirals out of a turning field: experiment 1's small square at 20 Hz was drawn
    0.08 units too large (seed 2, every test failed; docs/learners.md "Policies")."""
    states = [_square(0.5 * k, 0.9) for k in (0.96, 1.0, 1.04)]  # edges 0.48-0.52
    velocities = [np.gradient(s, DT, axis=0) for s in states]
    durations = [len(s) * DT for s in states]
    period, zero = 0.05, np.zeros(2)
    reach = {}
    for hold in ("start", "midpoint"):
        policy = PolicyRecipe(hold=hold).build(states, velocities, "robot", durations, 0)[0]
        hand, path = np.zeros(2), []
        for _ in range(int(8.0 / period)):  # about three laps
            hand = hand + period * policy.command(hand, zero, zero, period)
            path.append(hand)
        late = np.array(path[len(path) // 2 :])
        # How far the late laps leave the demonstrations' envelope, outwards.
        reach[hold] = max(-late.min(), late.max() - 0.52)
    assert reach["midpoint"] < 0.01  # on the demonstrations (measured 0.002)
    assert reach["start"] > 0.02  # Euler's: outside them (measured 0.03)


def test_a_reproduction_lasts_as_long_as_the_member_that_started_nearest_it():
    """Reaches from near and far starts: the median duration cut the far ones
    before they arrived (development seed 76: 0 of 4 reaches rested at the origin)."""
    starts = [np.array([r, 0.0]) for r in (0.3, 0.4, 0.5, 1.2)]
    states = [np.linspace(s, [0.0, 0.0], int(100 * np.linalg.norm(s))) for s in starts]
    velocities = [np.gradient(s, DT, axis=0) for s in states]
    durations = [len(s) * DT for s in states]  # 0.6 to 2.4 s
    recipe = PolicyRecipe()
    policy, typical = recipe.build(states, velocities, "robot", durations, 0)
    assert typical == pytest.approx(np.median(durations) * recipe.duration_margin)
    zero = np.zeros(2)
    far = policy.duration(np.array([1.1, 0.05]), zero, typical)
    assert far == pytest.approx(durations[3] * recipe.duration_margin)
    # Never shorter than the typical: a near start keeps it.
    assert policy.duration(np.array([0.3, 0.0]), zero, typical) == typical
    paper = PolicyRecipe.paper().build(states, velocities, "robot", durations, 0)[0]
    assert paper.timing_ is None and paper.duration(starts[3], zero, 1.5) == 1.5
    with pytest.raises(ValueError, match="timing"):
        PolicyRecipe(timing="longest")


def test_a_hand_past_the_end_of_the_data_is_pulled_back_along_its_motion():
    """The spring acts across the motion; behind the hand and off the data it also
    acts along it, in proportion to how far off (a LASA stroke crept 0.1 units past
    its end, development seed 22)."""
    states = _lines(5, spread=0.02)
    policy = _policy(states)
    zero, tube = np.zeros(2), policy.tube_
    end = states[0][-1, 0]
    hand = np.array([end + 0.8 * tube, 0.0])  # past the end, within the tube
    s = hand[None]
    v = policy.regressor.predict(s)[0]
    d = float(policy._tree.query(hand)[0])
    centre = policy._centre(hand, d)
    t = v / np.linalg.norm(v)
    along = centre @ t
    assert along < 0 and d < tube  # the data's middle is behind the hand
    keep = d / tube
    expected = v + policy.spring * (centre - (1 - keep) * along * t)
    np.testing.assert_allclose(policy.velocity(hand, zero, zero), expected, atol=1e-12)
    # Ahead of the hand, the pull along the motion is left out as before.
    hand = np.array([-0.5 * tube, 0.0])  # before the start: the data lie ahead
    v = policy.regressor.predict(hand[None])[0]
    t = v / np.linalg.norm(v)
    c = policy._centre(hand, float(policy._tree.query(hand)[0]))
    assert c @ t > 0
    np.testing.assert_allclose(
        policy.velocity(hand, zero, zero), v + policy.spring * (c - (c @ t) * t), atol=1e-12
    )


def test_a_demonstration_that_ends_where_it_began_loses_its_final_rest():
    """Kept, that rest taught "stay still" at every reproduction's start: start-framed
    triangles never left it (development seeds 13, 21 and 27, every test; one of
    them end to end below). A demonstration that ends elsewhere keeps it: it
    teaches a reach where to stop."""
    rest = np.zeros((15, 2))
    figures = [np.concatenate([rest, _square(0.5 * k, 0.6, 1), rest]) for k in (0.96, 1, 1.04)]
    reaches = [np.concatenate([rest, s, np.repeat(s[-1:], 15, 0)]) for s in _lines(3)]
    for states, kept in ((figures, False), (reaches, True)):
        velocities = [np.gradient(s, DT, axis=0) for s in states]
        durations = [len(s) * DT for s in states]
        policy = PolicyRecipe().build(states, velocities, "robot", durations, 0)[0]
        spans = [moving_span(v, keep_end=kept) for v in velocities]
        assert len(policy._X) == sum(len(s[k]) for s, k in zip(states, spans, strict=True))
        assert sum(len(s[k]) for s, k in zip(states, spans, strict=True)) < sum(map(len, states))


@pytest.mark.slow
def test_a_triangle_drawn_from_the_hand_start_is_reproduced():
    """Development seed 13's 2-triangle (corner at the hand start): 0 of 4 before."""
    import dataclasses

    from gavagai import experiment as ex
    from gavagai.teacher import random_spec

    spec = random_spec(13)
    data = ex.collect(spec)
    res = ex.learn(spec, data.demos, data.tests, "default", [], None)
    mine = [i for i, t in enumerate(data.tests) if t.task == "2-triangle"]
    tests = [data.tests[i] for i in mine]
    res = dataclasses.replace(res, selected=res.selected[mine])
    reps = ex.reproduce_tests(spec, data.demos, tests, res, data.env)
    assert len(reps) == 4
    assert all(r.success["success"] for r in reps), [r.success["checks"] for r in reps]
