"""Tests of the policy distance of appendix VI-A (gavagai.learning.similarity)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.distance import cdist

from gavagai.errors import InputError
from gavagai.learning.similarity import (
    CHANCE_LEVEL,
    DEFAULT_MIN_SPEED,
    directed_distance,
    similarity_tensor,
)

DT = 0.05


def line(p0, p1, speed=1.0):
    """Straight movement from p0 to p1 at constant speed, sampled at 20 Hz."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    n = max(2, int(np.linalg.norm(p1 - p0) / (speed * DT)) + 1)
    s = np.linspace(0.0, 1.0, n)[:, None]
    xy = p0 + s * (p1 - p0)
    vel = np.tile((p1 - p0) / np.linalg.norm(p1 - p0) * speed, (n, 1))
    return xy, vel


def circle(center, radius, ccw=True, laps=1.0, speed=1.0, phase=0.0):
    omega = speed / radius * (1 if ccw else -1)
    t = np.arange(0.0, laps * 2 * np.pi * radius / speed, DT)
    a = phase + omega * t
    xy = np.asarray(center) + radius * np.column_stack([np.cos(a), np.sin(a)])
    vel = radius * omega * np.column_stack([-np.sin(a), np.cos(a)])
    return xy, vel


def random_demo(rng, n=None):
    n = n or int(rng.integers(40, 120))
    xy = np.cumsum(rng.normal(0, 0.05, (n, 2)), axis=0) + rng.uniform(-2, 2, 2)
    vel = rng.normal(0, 1, (n, 2))
    return xy, vel


def reference_directed(s_t, v_t, s_k, v_k, min_speed=DEFAULT_MIN_SPEED, max_gap=None):
    """Brute-force D_{t;k}: all-pairs distances, arccos of unit-vector dot products."""
    mt = np.linalg.norm(v_t, axis=1) >= min_speed
    mk = np.linalg.norm(v_k, axis=1) >= min_speed
    if not mt.any() or not mk.any():
        return CHANCE_LEVEL
    dist = cdist(s_t[mt], s_k[mk])
    j = np.argmin(dist, axis=1)
    ut = v_t[mt] / np.linalg.norm(v_t[mt], axis=1, keepdims=True)
    uk = v_k[mk][j] / np.linalg.norm(v_k[mk][j], axis=1, keepdims=True)
    delta = np.arccos(np.clip(np.sum(ut * uk, axis=1), -1.0, 1.0))
    d2 = delta**2
    if max_gap is not None:
        d2 = np.where(dist[np.arange(len(j)), j] > max_gap, CHANCE_LEVEL, d2)
    return float(np.mean(d2))


# --------------------------------------------------------------------------------
# Closed forms
# --------------------------------------------------------------------------------
def test_identical_demonstrations_have_zero_distance():
    xy, vel = circle([0.3, -0.2], 0.7, laps=1.5)
    assert directed_distance(xy, vel, xy, vel) == 0.0
    delta = similarity_tensor([[xy, xy.copy()]], [[vel, vel.copy()]])
    np.testing.assert_array_equal(delta, np.zeros((1, 2, 2)))


def test_reversed_direction_on_a_straight_line_is_pi_squared():
    xy, vel = line([0, 0], [2, 0])
    back_xy, back_vel = line([2, 0], [0, 0])
    assert directed_distance(xy, vel, back_xy, back_vel) == pytest.approx(np.pi**2, abs=1e-12)
    for sym in ("min", "max"):
        delta = similarity_tensor([[xy, back_xy]], [[vel, back_vel]], sym)
        assert delta[0, 0, 1] == pytest.approx(np.pi**2, abs=1e-12)


def test_perpendicular_crossing_lines_are_a_quarter_pi_squared():
    # Every point of the horizontal line has its nearest point of the dense vertical
    # line at the crossing height, where the vertical line moves at 90 degrees.
    hx, hv = line([-1, 0], [1, 0])
    vx = np.column_stack([np.zeros(2001), np.linspace(-1, 1, 2001)])
    vv = np.tile([0.0, 1.0], (2001, 1))
    assert directed_distance(hx, hv, vx, vv) == pytest.approx(np.pi**2 / 4, abs=1e-12)


def test_opposite_circles_are_pi_squared_and_same_circles_zero():
    ccw = circle([0, 0], 1.0, ccw=True, laps=1.0, speed=0.5)
    cw = (ccw[0][::-1], -ccw[1][::-1])  # the same points travelled the other way
    assert directed_distance(*ccw, *cw) == pytest.approx(np.pi**2, rel=1e-12)
    shifted = circle([0, 0], 1.0, ccw=True, laps=1.0, speed=0.5, phase=1.234)
    assert directed_distance(*ccw, *shifted) < 1e-3


def test_invariant_to_translating_both_in_a_translation_framing():
    rng = np.random.default_rng(1)
    t, k = random_demo(rng), random_demo(rng)
    shift = np.array([3.7, -1.2])
    d = directed_distance(*t, *k)
    moved = directed_distance(t[0] + shift, t[1], k[0] + shift, k[1])
    assert moved == pytest.approx(d, abs=1e-12)


def test_invariant_to_rotating_states_and_velocities_together():
    rng = np.random.default_rng(2)
    t, k = random_demo(rng), random_demo(rng)
    a = 0.7
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    d = directed_distance(*t, *k)
    rotated = directed_distance(t[0] @ rot.T, t[1] @ rot.T, k[0] @ rot.T, k[1] @ rot.T)
    assert rotated == pytest.approx(d, abs=1e-9)


def test_matches_brute_force_reference_on_random_demos():
    rng = np.random.default_rng(3)
    demos = [random_demo(rng) for _ in range(6)]
    for t in demos:
        for k in demos:
            assert directed_distance(*t, *k) == pytest.approx(reference_directed(*t, *k), abs=1e-9)


def test_tensor_matches_pairwise_directed_distances_and_symmetrisation():
    rng = np.random.default_rng(4)
    demos = [[random_demo(rng) for _ in range(5)] for _ in range(2)]
    states = [[d[0] for d in fr] for fr in demos]
    vels = [[d[1] for d in fr] for fr in demos]
    dmin = similarity_tensor(states, vels, "min")
    dmax = similarity_tensor(states, vels, "max")
    for f in range(2):
        for i in range(5):
            for j in range(5):
                if i == j:
                    assert dmin[f, i, j] == 0.0 and dmax[f, i, j] == 0.0
                    continue
                dij = reference_directed(states[f][i], vels[f][i], states[f][j], vels[f][j])
                dji = reference_directed(states[f][j], vels[f][j], states[f][i], vels[f][i])
                assert dmin[f, i, j] == pytest.approx(min(dij, dji), abs=1e-9)
                assert dmax[f, i, j] == pytest.approx(max(dij, dji), abs=1e-9)
    assert np.all(dmin <= dmax)


def test_min_and_max_differ_for_a_short_segment_inside_a_long_demo():
    # A short push to the right matches the first leg of an L exactly (D = 0 one way),
    # while the L's upward leg finds nothing alike in the push (D > 0 the other way).
    push = line([0, 0], [0.5, 0])
    l_xy = np.vstack([line([0, 0], [1, 0])[0], line([1, 0], [1, 1])[0][1:]])
    l_vel = np.vstack([line([0, 0], [1, 0])[1], line([1, 0], [1, 1])[1][1:]])
    d_push_l = directed_distance(*push, l_xy, l_vel)
    d_l_push = directed_distance(l_xy, l_vel, *push)
    assert d_push_l == 0.0
    assert d_l_push > 0.5
    states, vels = [[push[0], l_xy]], [[push[1], l_vel]]
    assert similarity_tensor(states, vels, "min")[0, 0, 1] == 0.0
    assert similarity_tensor(states, vels, "max")[0, 0, 1] == pytest.approx(d_l_push)


# --------------------------------------------------------------------------------
# Near-zero velocities and options
# --------------------------------------------------------------------------------
def test_slow_points_are_left_out_on_both_sides():
    rng = np.random.default_rng(5)
    t, k = random_demo(rng), random_demo(rng)
    # Append resting points with tiny random velocities at the start of both demos.
    rest_t = (np.tile(t[0][:1], (10, 1)), rng.normal(0, 0.01, (10, 2)))
    rest_k = (np.tile(t[0][:1] + 0.01, (10, 1)), rng.normal(0, 0.01, (10, 2)))
    t2 = (np.vstack([rest_t[0], t[0]]), np.vstack([rest_t[1], t[1]]))
    k2 = (np.vstack([rest_k[0], k[0]]), np.vstack([rest_k[1], k[1]]))
    assert directed_distance(*t2, *k2) == pytest.approx(directed_distance(*t, *k), abs=1e-12)


def test_a_demo_that_never_moves_is_at_chance_level():
    still = (np.zeros((20, 2)), np.zeros((20, 2)))
    moving = line([0, 0], [1, 1])
    assert directed_distance(*still, *moving) == CHANCE_LEVEL
    assert directed_distance(*moving, *still) == CHANCE_LEVEL
    delta = similarity_tensor([[still[0], moving[0]]], [[still[1], moving[1]]], "max")
    assert delta[0, 0, 1] == CHANCE_LEVEL


def test_max_gap_scores_far_points_at_chance():
    rng = np.random.default_rng(6)
    t, k = random_demo(rng), random_demo(rng)
    for gap in (0.05, 0.5, 5.0):
        got = directed_distance(*t, *k, max_gap=gap)
        assert got == pytest.approx(reference_directed(*t, *k, max_gap=gap), abs=1e-9)
    far = (t[0] + 100.0, t[1])
    assert directed_distance(*t, *far, max_gap=1.0) == pytest.approx(CHANCE_LEVEL)


def test_concatenated_four_dimensional_framing():
    rng = np.random.default_rng(7)
    a, b = random_demo(rng, 50), random_demo(rng, 60)
    sa = np.hstack([a[0], a[0] - [1.0, 2.0]])
    sb = np.hstack([b[0], b[0] - [0.5, -1.0]])
    got = directed_distance(sa, a[1], sb, b[1])
    assert got == pytest.approx(reference_directed(sa, a[1], sb, b[1]), abs=1e-9)


def test_permuting_demonstrations_permutes_the_tensor_exactly():
    rng = np.random.default_rng(8)
    demos = [random_demo(rng) for _ in range(7)]
    states = [[d[0] for d in demos], [d[0] - d[0][0] for d in demos]]
    vels = [[d[1] for d in demos]] * 2
    delta = similarity_tensor(states, vels, "max")
    p = rng.permutation(7)
    permuted = similarity_tensor(
        [[s[i] for i in p] for s in states], [[v[i] for i in p] for v in vels], "max"
    )
    np.testing.assert_array_equal(permuted, delta[:, p][:, :, p])


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (
            lambda: directed_distance(np.zeros((3, 2)), np.zeros((4, 2)), *line([0, 0], [1, 0])),
            "states_t",
        ),
        (
            lambda: directed_distance(
                np.zeros((3, 2)), np.ones((3, 2)), np.zeros((3, 3)), np.ones((3, 2))
            ),
            "states_k",
        ),
        (
            lambda: directed_distance(*line([0, 0], [1, 0]), *line([0, 0], [1, 0]), min_speed=0.0),
            "min_speed",
        ),
        (
            lambda: similarity_tensor([[np.zeros((3, 2))]], [[np.ones((3, 2))]], "mean"),
            "symmetrize",
        ),
        (
            lambda: similarity_tensor([[np.full((3, 2), np.nan)]], [[np.ones((3, 2))]]),
            "states[0][0]",
        ),
    ],
)
def test_bad_arguments_are_internal_errors(call, field):
    """Arrays come from our own code: a bad one is a bug (ValueError, traceback)."""
    with pytest.raises(ValueError) as err:
        call()
    assert str(err.value).startswith(f"{field}: ")
    assert not isinstance(err.value, InputError)


# --------------------------------------------------------------------------------
# The numba kernel against the k-d tree reference
# --------------------------------------------------------------------------------
def _mixed_demos(rng, n):
    """Random walks and circles of varied length, some that never move, in 2-D and 4-D.

    The 4-D framing is (hand, hand - a per-demonstration offset), like robot+object.
    """
    demos = []
    for i in range(n):
        if i % 7 == 3:
            demos.append((np.zeros((15, 2)), np.zeros((15, 2))))  # never moves
        elif i % 2:
            demos.append(random_demo(rng, int(rng.integers(3, 150))))
        else:
            c = rng.uniform(-1, 1, 2)
            demos.append(circle(c, rng.uniform(0.3, 1.0), laps=rng.uniform(0.5, 2.0)))
    offsets = rng.uniform(-1, 1, (n, 2))
    concat = [np.hstack([d[0], d[0] - o]) for d, o in zip(demos, offsets, strict=True)]
    flat = [[d[0] for d in demos], concat]
    return flat, [[d[1] for d in demos]] * 2


@pytest.mark.parametrize(("sym", "gap"), [("min", None), ("max", None), ("max", 0.3)])
def test_kernel_matches_the_kd_tree_reference(sym, gap):
    from gavagai.learning.similarity import similarity_tensor_reference

    states, vels = _mixed_demos(np.random.default_rng(11), 23)
    got = similarity_tensor(states, vels, sym, max_gap=gap)
    ref = similarity_tensor_reference(states, vels, sym, max_gap=gap)
    # Floating-point noise only: headings differ from arctan2(|cross|, dot) by ~1e-15.
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)


def test_kernel_result_does_not_depend_on_the_number_of_threads():
    states, vels = _mixed_demos(np.random.default_rng(12), 17)
    one = similarity_tensor(states, vels, "max", workers=1)
    every = similarity_tensor(states, vels, "max", workers=-1)
    np.testing.assert_array_equal(one, every)


def test_exact_ties_go_to_the_earliest_point():
    # The point of t at the origin is exactly as far from both points of k; the
    # earlier one moves the same way (angle 0), the later one the opposite way (pi).
    t = (np.zeros((1, 2)), np.array([[0.0, 1.0]]))
    k = (np.array([[-1.0, 0.0], [1.0, 0.0]]), np.array([[0.0, 1.0], [0.0, -1.0]]))
    delta = similarity_tensor([[t[0], k[0]]], [[t[1], k[1]]], "min")
    assert delta[0, 0, 1] == 0.0


def test_exact_ties_go_to_the_earliest_point_across_chunks():
    """The kernel scans the chunk nearer by its box first (the second chunk of eight
    points here, whose box holds the query point); its point at distance 1 moves
    against t (pi), and the earlier chunk's point at the same distance with t (0)."""
    first = np.array([[-1.0 - i, 0.0] for i in range(8)])
    second = np.array([[1.0, 0.0], [-0.2, 1.2]] + [[2.0 + i, 0.0] for i in range(6)])
    k_states = np.vstack([first, second])
    k_vel = np.tile([1.0, 0.0], (16, 1))
    k_vel[0], k_vel[8] = [0.0, 1.0], [0.0, -1.0]
    assert np.linalg.norm(second, axis=1).min() == 1.0
    t = (np.zeros((1, 2)), np.array([[0.0, 1.0]]))
    delta = similarity_tensor([[t[0], k_states]], [[t[1], k_vel]], "min")
    assert delta[0, 0, 1] == 0.0


@pytest.mark.parametrize("sym", ["min", "max"])
def test_float32_storage_is_the_float64_tensor_rounded_once(sym):
    """The default learner stores the tensor in float32 (half the memory): each framing
    is computed in float64 and rounded once, nothing else changes."""
    from gavagai.learning.similarity import Similarity

    states, vels = _mixed_demos(np.random.default_rng(13), 19)
    wide = similarity_tensor(states, vels, sym, max_gap=0.5)
    narrow = Similarity(sym, 0.5, dtype="float32")(states, vels)
    assert narrow.dtype == np.float32 and wide.dtype == np.float64
    np.testing.assert_array_equal(narrow, wide.astype(np.float32))
    with pytest.raises(ValueError, match="dtype"):
        Similarity(dtype="float16")
    with pytest.raises(ValueError, match="dtype"):
        similarity_tensor(states, vels, sym, dtype="int8")
