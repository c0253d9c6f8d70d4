"""The teacher's hand paths: right figure, human variation, smooth, from rest to rest."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from gavagai.teacher.lasa import load_lasa
from gavagai.teacher.responses import SPEED_CAP, nominal_shape, response_path
from gavagai.teacher.spec import Circle, Lasa, Point, Push, Reach, Square, Triangle, load_spec

EXP1 = load_spec(Path(__file__).resolve().parents[1] / "experiments" / "exp1.toml")
START = np.array([0.1, -1.4])
UPPER = np.array([0.4, 1.5])  # an object in the spoken tasks' box

CASES = {
    **{f"exp1-{t.name}": (t.response, t.object.center) for t in EXP1.tasks},
    "lasa-W": (Lasa(shape="WShape", size=1.5), UPPER),
    "lasa-S": (Lasa(shape="Sshape"), UPPER),
    "push": (Push(distance=0.5), UPPER),
    "reach": (Reach(target=Point("fixed", (0.5, 1.0))), UPPER),
}


def kinematics(t, p):
    """Speed, acceleration and jerk magnitudes by finite differences."""
    dt = t[1] - t[0]
    v = np.diff(p, axis=0) / dt
    a = np.diff(v, axis=0) / dt
    j = np.diff(a, axis=0) / dt
    return tuple(np.linalg.norm(x, axis=1) for x in (v, a, j))


def signed_area(p):
    x, y = p[:, 0], p[:, 1]
    return 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)


def fit_circle(p):
    """Algebraic (Kasa) least-squares circle: x^2 + y^2 + D x + E y + F = 0."""
    A = np.column_stack([p, np.ones(len(p))])
    b = -(p**2).sum(axis=1)
    d, e, f = np.linalg.lstsq(A, b, rcond=None)[0]
    c = np.array([-d / 2, -e / 2])
    return c, np.sqrt(c @ c - f)


def after_entry(p, figure, tol=0.03):
    """The part of a path from where it first touches the nominal figure."""
    d, _ = cKDTree(figure).query(p)
    return p[np.argmax(d < tol) :]


# ------------------------------------------------------------------ every kind


@pytest.mark.parametrize("case", CASES)
def test_from_rest_at_start_to_rest(case):
    response, obj = CASES[case]
    t, p = response_path(response, START, obj, np.random.default_rng(1), rate_hz=100)
    assert t.shape == (len(p),) and p.shape[1] == 2
    np.testing.assert_allclose(np.diff(t), 0.01, atol=1e-12)
    assert t[0] == 0.0
    assert np.array_equal(p[0], START)
    v, _, _ = kinematics(t, p)
    assert v[0] < 0.01 and v[-1] < 0.01  # starts and ends at rest
    assert v.max() > 0.3  # and moves in between


@pytest.mark.parametrize("case", CASES)
def test_speed_acceleration_and_duration_bounds(case):
    response, _ = CASES[case]
    task = EXP1.task(case[-1]) if case.startswith("exp1") else EXP1.task("a")
    rng = np.random.default_rng(11)
    for _ in range(8):  # contexts drawn as the experiment draws them
        start, obj = task.start.sample(rng), task.object.sample(rng)
        t, p = response_path(response, start, obj, rng)
        v, a, j = kinematics(t, p)
        assert v.max() <= SPEED_CAP <= 2.0
        assert a.max() < 12.0  # units/s^2; 1 unit = 5 cm, so < 0.6 m/s^2
        assert j.max() < 400.0
        assert 2.0 < t[-1] < 20.0


@pytest.mark.parametrize("case", CASES)
def test_paths_are_c2(case):
    # A path whose acceleration jumps has a finite-difference jerk that grows with
    # the sampling rate (about delta_a * rate); a C2 path's does not.
    response, obj = CASES[case]
    for seed in range(3):
        j100 = kinematics(*response_path(response, START, obj, seed, rate_hz=100))[2].max()
        j400 = kinematics(*response_path(response, START, obj, seed, rate_hz=400))[2].max()
        assert j400 < 2.0 * j100


def test_the_c2_check_catches_an_acceleration_jump():
    # A line joined tangentially to a circle at constant speed: C1, not C2.
    def path(rate):
        t = np.arange(int(4 * rate) + 1) / rate
        s = t * 1.0
        line = np.column_stack([s - 1.0, np.full_like(s, -0.5)])
        arc = np.column_stack([0.5 * np.sin(s - 1.0), -0.5 * np.cos(s - 1.0)])
        return t, np.where((s < 1.0)[:, None], line, arc)

    j100 = kinematics(*path(100))[2].max()
    j400 = kinematics(*path(400))[2].max()
    assert j400 > 3.0 * j100


def test_same_seed_same_path_other_seed_other_path():
    r = EXP1.task("a").response
    t1, p1 = response_path(r, START, UPPER, 7)
    t2, p2 = response_path(r, START, UPPER, np.random.default_rng(7))
    t3, p3 = response_path(r, START, UPPER, 8)
    assert np.array_equal(t1, t2) and np.array_equal(p1, p2)
    assert len(t1) != len(t3) or not np.allclose(p1, p3)


def test_demonstrations_vary_like_a_human_teachers():
    r = EXP1.task("a").response
    durations, speeds, radii = [], [], []
    for seed in range(8):
        t, p = response_path(r, START, UPPER, seed)
        v, _, _ = kinematics(t, p)
        durations.append(t[-1])
        speeds.append(v.mean())
        radii.append(fit_circle(p[len(p) // 2 :])[1])
    assert np.std(durations) > 0.3
    assert np.std(speeds) / np.mean(speeds) > 0.05
    assert 0.01 < np.std(radii) < 0.06  # about the +-8 % size variation of a 0.5 circle


# ------------------------------------------------------------------ closed figures


@pytest.mark.parametrize(("direction", "laps"), [("ccw", 2.0), ("cw", 2.0), ("ccw", 3.0)])
def test_circle_centre_radius_direction_laps(direction, laps):
    r = Circle(center=Point("object"), radius=0.5, direction=direction, laps=laps)
    for seed in range(4):
        obj = np.array([-0.5 + 0.3 * seed, 1.2 + 0.2 * seed])
        _t, p = response_path(r, START, obj, seed)
        near = np.linalg.norm(p - obj, axis=1) < 0.6
        fig = p[np.argmax(near) :]
        c, radius = fit_circle(fig)
        assert np.linalg.norm(c - obj) < 0.06
        assert abs(radius - 0.5) < 0.06
        sign = 1 if direction == "ccw" else -1
        assert sign * signed_area(fig) > 0
        angle = np.unwrap(np.arctan2(*(fig - obj)[:, ::-1].T))
        assert abs(sign * (angle[-1] - angle[0]) / (2 * np.pi) - laps) < 0.3


def test_circle_around_the_origin_ignores_the_object():
    r = EXP1.task("e").response
    _t1, p1 = response_path(r, START, np.array([0.5, -1.0]), 3)
    _t2, p2 = response_path(r, START, np.array([1.8, -0.6]), 3)
    assert np.array_equal(p1, p2)
    c, radius = fit_circle(p1[len(p1) // 2 :])
    assert np.linalg.norm(c) < 0.06 and abs(radius - 0.5) < 0.06


@pytest.mark.parametrize("task", ["b", "c", "d"])
def test_polygons_follow_their_nominal_figure(task):
    t_ = EXP1.task(task)
    side = t_.response.side
    rng = np.random.default_rng(5)
    for _ in range(4):
        start, obj = t_.start.sample(rng), t_.object.sample(rng)
        nominal = nominal_shape(t_.response, start, obj)
        _t, p = response_path(t_.response, start, obj, rng)
        fig = after_entry(p, nominal)
        d, _ = cKDTree(nominal).query(fig)
        assert d.mean() < 0.04 * side + 0.02
        assert d.max() < 0.15 * side + 0.05
        back, _ = cKDTree(fig).query(nominal)  # and the whole figure is drawn
        assert back.max() < 0.15 * side + 0.05
        sign = 1 if t_.response.direction == "ccw" else -1
        assert sign * signed_area(fig) > 0
        assert sign * signed_area(nominal) > 0


def test_nominal_square_corner_at_the_object():
    obj = np.array([-0.6, -0.9])
    sq = nominal_shape(Square(side=0.5, corner="bottom-right", at=Point("object")), START, obj)
    np.testing.assert_allclose([sq[:, 0].max(), sq[:, 1].min()], obj, atol=1e-12)
    np.testing.assert_allclose(np.ptp(sq, axis=0), [0.5, 0.5], atol=1e-12)
    tri = nominal_shape(Triangle(side=1.0, corner="center", at=Point("origin")), START, obj)
    np.testing.assert_allclose(tri[:-1].mean(axis=0), [0, 0], atol=0.01)  # centroid
    np.testing.assert_allclose(np.ptp(tri, axis=0), [1.0, np.sqrt(3) / 2], atol=1e-12)
    assert np.argmax(tri[:, 1]) == np.argmin(np.abs(tri[:, 0]))  # apex away from the robot
    circle = nominal_shape(Circle(radius=0.7), START, obj)
    np.testing.assert_allclose(np.linalg.norm(circle - obj, axis=1), 0.7, atol=1e-12)
    assert np.array_equal(circle[0], circle[-1])  # closed


# ------------------------------------------------------------------ open paths


@pytest.mark.parametrize("shape", ["LShape", "RShape", "WShape", "Sshape", "PShape"])
def test_lasa_path_is_one_of_the_demos_from_the_start_at_the_size(shape):
    r = Lasa(shape=shape, size=1.2)
    demos = [d[1] for d in load_lasa(shape)]
    for seed in range(2):
        _t, p = response_path(r, START, UPPER, seed)
        assert np.array_equal(p[0], START)
        assert abs(np.ptp(p, axis=0).max() - 1.2) < 0.05
        # The stroke is a LASA demo moved to the start: compare with each demo so placed.
        dists = []
        for demo in demos:
            placed = START + (demo - demo[0]) * 1.2 / np.ptp(demo, axis=0).max()
            dists.append(cKDTree(placed).query(p)[0].mean())
        assert min(dists) < 0.015


def test_lasa_rotation_turns_the_stroke_about_the_start():
    demo = load_lasa("LShape")
    r0, r90 = Lasa(shape="LShape"), Lasa(shape="LShape", rotation=90.0)
    _, p0 = response_path(r0, START, UPPER, 2)
    _, p90 = response_path(r90, START, UPPER, 2)
    assert len(demo) == 7
    d0, d90 = p0[-1] - START, p90[-1] - START
    np.testing.assert_allclose(d90, [-d0[1], d0[0]], atol=1e-9)


def test_lasa_nominal_shape_is_placed_like_the_paths():
    n = nominal_shape(Lasa(shape="WShape", size=1.5), START, UPPER)
    assert np.allclose(n[0], START)
    assert abs(np.ptp(n, axis=0).max() - 1.5) < 1e-9


@pytest.mark.parametrize("heading", ["away", "from-start"])
def test_push_ends_beyond_the_object_by_the_distance(heading):
    r = Push(distance=0.5, heading=heading)
    for seed in range(4):
        obj = np.array([-0.6 + 0.4 * seed, 0.8 + 0.2 * seed])
        u = (
            np.array([0.0, 1.0])
            if heading == "away"
            else (obj - START) / np.linalg.norm(obj - START)
        )
        _t, p = response_path(r, START, obj, seed, contact_offset=0.2)
        contact = obj - 0.2 * u
        # the hand reaches the side of the object that faces the robot ...
        assert np.linalg.norm(p - contact, axis=1).min() < 0.03
        # ... and moves it: the path ends (distance - contact offset) beyond it, along u
        np.testing.assert_allclose(p[-1], obj + 0.3 * u, atol=0.06)
        push = p[np.argmin(np.linalg.norm(p - contact, axis=1)) :]
        step = push[-1] - push[0]
        assert step @ u / np.linalg.norm(step) > 0.99
        assert abs(np.linalg.norm(step) - 0.5) < 0.06
    nominal = nominal_shape(r, START, obj)
    np.testing.assert_allclose(nominal[-1], obj + 0.3 * u, atol=1e-9)


#: Starts level with or ahead of an object at (0.5, 0.5), for a push "away" (+y):
#: in line, beside, far beside, level with the contact point, and far to the side
#: a little behind it (where the heading's noise decides which side of the line).
AHEAD = [(0.5, 1.9), (0.3, 1.6), (-1.2, 1.2), (1.9, 0.35), (0.45, 1.0), (3.2, 0.4)]


@pytest.mark.parametrize("start", AHEAD)
def test_a_push_from_ahead_of_the_object_goes_round_it(start):
    """Straight to behind the object, the hand would knock it sideways (the hand
    touches the puck 0.36 units from its centre): the way round keeps clear of it
    until the hand is behind the contact point, then pushes along +y."""
    from gavagai.teacher.kinds.push import CLEARANCE

    obj, u = np.array([0.5, 0.5]), np.array([0.0, 1.0])
    for seed in range(4):
        _t, p = response_path(Push(distance=0.5), np.array(start), obj, seed, contact_offset=0.2)
        before = (p - obj) @ u > -0.2
        first_behind = int(np.argmax(~before))
        gap = np.linalg.norm(p[:first_behind] - obj, axis=1)
        assert gap.min() > 0.36 + 0.03 and gap.min() > CLEARANCE - 0.06
        np.testing.assert_allclose(p[-1], obj + 0.3 * u, atol=0.06)


def test_a_push_from_behind_goes_straight_to_its_runway():
    """The way round is only for starts level with the object or ahead of it."""
    obj = np.array([0.5, 0.5])
    for start in ([0.5, -1.0], [-1.5, -0.2], START):
        way = Push(distance=0.5).geometry(np.array(start, float), obj, 0.2)[1]
        assert len(way) == 2


def test_reach_ends_on_target_with_a_bell_shaped_speed():
    r = Reach(target=Point("origin"))
    start = np.array([1.5, 1.8])
    for seed in range(4):
        t, p = response_path(r, start, UPPER, seed)
        np.testing.assert_allclose(p[-1], [0, 0], atol=1e-6)
        v, _, _ = kinematics(t, p)
        peak = np.argmax(v) / len(v)
        assert 0.3 < peak < 0.7
        assert v.mean() > 0.4 * v.max()  # one bell, not a crawl with a spike
        d, _ = cKDTree(nominal_shape(r, start, UPPER)).query(p)
        assert d.max() < 0.15 * np.linalg.norm(start)  # slightly curved, not wandering


def test_reach_to_where_the_hand_already_is_stays_put():
    t, p = response_path(Reach(target=Point("start")), START, UPPER, 0, rate_hz=20)
    assert len(t) > 1 and np.all(p == START)


points = st.one_of(
    st.sampled_from([Point("object"), Point("origin"), Point("start")]),
    st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 2.0)).map(lambda xy: Point("fixed", xy)),
)
directions = st.sampled_from(["ccw", "cw"])
responses = st.one_of(
    st.builds(
        Circle,
        center=points,
        radius=st.floats(0.1, 1.2),
        direction=directions,
        laps=st.floats(0.3, 3.0),
        speed=st.floats(0.2, 1.5),
    ),
    st.builds(
        Square,
        side=st.floats(0.1, 2.0),
        corner=st.sampled_from(["center", "bottom-left", "bottom-right", "top-left", "top-right"]),
        at=points,
        direction=directions,
        laps=st.floats(0.3, 3.0),
    ),
    st.builds(
        Triangle,
        side=st.floats(0.1, 2.0),
        corner=st.sampled_from(["center", "bottom-left", "bottom-right", "top"]),
        at=points,
        direction=directions,
    ),
    st.builds(
        Lasa,
        shape=st.sampled_from(["LShape", "RShape", "WShape", "Sshape", "PShape", "Angle"]),
        size=st.floats(0.2, 2.5),
        rotation=st.floats(-180, 180),
    ),
    st.builds(Push, distance=st.floats(0.05, 1.5), heading=st.sampled_from(["away", "from-start"])),
    st.builds(Reach, target=points, speed=st.floats(0.2, 1.5)),
)
positions = st.tuples(st.floats(-1.5, 2.0), st.floats(-1.5, 2.0)).map(np.array)


@settings(max_examples=40, deadline=None)
@given(response=responses, start=positions, obj=positions, seed=st.integers(0, 2**31))
def test_any_response_from_anywhere_is_a_rest_to_rest_path(response, start, obj, seed):
    t, p = response_path(response, start, obj, seed, rate_hz=50)
    assert np.all(np.isfinite(p))
    assert np.array_equal(p[0], start)
    v, a, _ = kinematics(t, p)
    assert v.max() <= SPEED_CAP
    assert v[0] < 0.02 and v[-1] < 0.02
    assert a.max() < 40.0


EXTREMES = [
    Circle(radius=1e-6),
    Circle(laps=1e-6),
    Circle(laps=20.0, speed=1.5, radius=0.05),
    Square(side=1e-6),
    Triangle(side=0.8, corner="top", laps=0.01),
    Lasa(shape="Sshape", size=1e-6),
    Lasa(size=3.0, rotation=360.0, speed=1.5),
    Push(distance=1e-6),
    Push(distance=3.0, heading="from-start", speed=1.5),
    Reach(target=Point("start")),
    Circle(center=Point("start"), radius=0.01),
]


@pytest.mark.parametrize("response", EXTREMES, ids=repr)
@pytest.mark.parametrize("rate", [1.0, 500.0])
def test_documented_extremes_give_sane_paths(response, rate):
    """Values at the documented bounds: a finite path from the start, at rest at both ends,
    under the speed cap, at the control rates the body can run."""
    start, obj = np.array([0.0, -1.4]), np.array([0.0, 1.0])
    t, xy = response_path(response, start, obj, 0, rate_hz=rate)
    assert np.isfinite(xy).all() and np.array_equal(xy[0], start)
    assert np.allclose(np.diff(t), 1.0 / rate)
    if len(xy) > 1:
        speed = np.linalg.norm(np.diff(xy, axis=0), axis=1) * rate
        assert speed.max() <= SPEED_CAP
    assert len(nominal_shape(response, start, obj)) >= 2
