"""The learner's body: reach, tracking, pushing, reset and the dm_env interface."""

from __future__ import annotations

import numpy as np
import pytest

from gavagai.body import kinematics, units
from gavagai.body.env import make_environment
from gavagai.body.physics import REST_POSTURE, Physics
from gavagai.body.run import closed_loop, replay
from gavagai.errors import OutOfReach
from gavagai.evaluation.tracking import tracking_errors


@pytest.fixture(scope="module")
def env():
    return make_environment(20.0)


def circle_path(center, radius, speed, duration, rate=200.0):
    t = np.arange(0, duration + 1e-9, 1 / rate)
    w = speed / radius
    return t, np.c_[center[0] + radius * np.cos(w * t), center[1] + radius * np.sin(w * t)]


def square_path(corner, side, speed, rate=200.0, laps=2):
    pts = np.array([[0, 0], [side, 0], [side, side], [0, side], [0, 0]]) + corner
    seg = np.tile(pts[1:], (laps, 1))
    path = [pts[0]]
    for a, b in zip(np.r_[[pts[0]], seg[:-1]], seg, strict=True):
        n = round(np.linalg.norm(b - a) / speed * rate)
        path.extend(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
    path = np.array(path)
    return np.arange(len(path)) / rate, path


def test_whole_workspace_reachable_clear_of_joint_limits():
    physics = Physics.load()
    geom = physics.geometry
    x0, x1, y0, y1 = units.reachable_box()
    xs, ys = np.meshgrid(np.linspace(x0, x1, 21), np.linspace(y0, y1, 21))
    margins = []
    for p in np.c_[xs.ravel(), ys.ravel()]:
        q = kinematics.inverse(geom, units.to_metres(p), REST_POSTURE)
        assert q is not None, f"{p} unreachable"
        np.testing.assert_allclose(geom.forward(q), units.to_metres(p), atol=1e-9)
        margins.append(geom.limit_margin(q))
    assert min(margins) >= np.deg2rad(15.0) - 1e-9


def test_geometry_matches_mujoco_forward_kinematics():
    physics = Physics.load()
    for p in ([0.0, -1.4], [2.9, 2.9], [-2.4, 1.0]):
        physics.place(p, [2.75, 2.75])
        np.testing.assert_allclose(physics.hand_position(), p, atol=1e-9)
        np.testing.assert_allclose(
            units.to_metres(physics.hand_position()),
            physics.geometry.forward(physics.joint_angles()),
            atol=1e-12,
        )


def test_reset_places_hand_at_rest_and_refuses_out_of_reach(env):
    ts = env.reset(start=[0.1, -1.3], object=[0.5, 1.5])
    assert ts.first()
    np.testing.assert_allclose(ts.observation["hand_position"], [0.1, -1.3], atol=1e-9)
    np.testing.assert_allclose(ts.observation["hand_velocity"], 0.0, atol=1e-12)
    np.testing.assert_allclose(ts.observation["object_position"], [0.5, 1.5], atol=1e-9)
    assert env.action_spec().shape == (2,)
    ts = env.step([0.0, 0.0])
    assert ts.mid()
    with pytest.raises(OutOfReach, match="out of the arm's reach"):
        env.reset(start=[20.0, 20.0])


def test_hand_velocity_action_moves_hand(env):
    env.reset(start=[0.0, -1.4], object=[2.75, 2.75])
    for _ in range(20):  # 1 s at 0.5 units/s along +x
        ts = env.step([0.5, 0.0])
    np.testing.assert_allclose(ts.observation["hand_position"], [0.5, -1.4], atol=2e-3)
    np.testing.assert_allclose(ts.observation["hand_velocity"], [0.5, 0.0], atol=2e-2)


def test_circle_tracking_within_1mm(env):
    t, p = circle_path([0.5, 0.5], 0.5, 1.0, 10.0)
    run = replay(t, p, [2.75, 2.75], env=env)
    err = tracking_errors(run)
    assert run.duration == pytest.approx(10.0)
    assert err["position_rms_mm"] <= 1.0
    # the body really went round the circle
    r = np.linalg.norm(run.hand - [0.5, 0.5], axis=1)
    assert np.abs(r[10:] - 0.5).max() < 0.01


def test_square_with_sharp_corners_tracking_within_1mm(env):
    t, p = square_path(np.array([-1.0, -0.5]), 1.5, 1.0)
    run = replay(t, p, [2.75, 2.75], env=env)
    err = tracking_errors(run)
    assert err["position_rms_mm"] <= 1.0
    corners = np.array([[-1.0, -0.5], [0.5, -0.5], [0.5, 1.0], [-1.0, 1.0]])
    for c in corners:
        assert np.linalg.norm(run.hand - c, axis=1).min() < 0.02


def push_run(env, contact=True):
    t = np.linspace(0, 4, 401)
    p = np.c_[np.full_like(t, 0.5), -0.5 + 0.5 * t]  # up through the puck at (0.5, 0.5)
    return replay(t, p, [0.5, 0.5], env=env, object_contact=contact)


def test_pushing_moves_object_with_hand_and_keeps_it_on_table(env):
    physics = env.physics
    physics.place([0.5, -0.5], [0.5, 0.5])
    z0, tilt0 = physics.object_pose()
    run = push_run(env)
    moved = np.linalg.norm(run.object - [0.5, 0.5], axis=1) > 1e-4
    assert moved.any()
    k = int(np.argmax(moved))
    hand_travel = np.linalg.norm(run.hand[-1] - run.hand[k - 1])
    displacement = np.linalg.norm(run.object[-1] - [0.5, 0.5])
    assert displacement >= 0.8 * hand_travel
    z1, tilt1 = physics.object_pose()
    assert abs(z1 - z0) <= 1e-3 and abs(tilt1 - tilt0) <= 1.0
    assert tracking_errors(run)["position_rms_mm"] <= 2.0


def test_the_pushs_clearance_is_wider_than_where_hand_and_puck_touch(env):
    """``push.CLEARANCE`` against the model: the hand touches the puck when their
    centres are the sum of their radii apart."""
    from gavagai.teacher.kinds.push import CLEARANCE

    size = env.physics.named.model.geom_size
    radius = [size[g][0] for g in ("hand", "puck")]
    touch = float(units.to_paper(sum(radius)))
    assert touch < CLEARANCE - 0.05, touch


@pytest.mark.parametrize("start", [(0.5, 1.9), (-1.2, 1.2), (3.2, 0.4)])
def test_a_push_away_from_a_start_ahead_of_the_puck_moves_it_away(env, start):
    """The teacher's own demonstrations, replayed: the puck goes along +y (it went
    sideways, by the touching distance, before the hand went round it). The last
    start lies far to the side, a little behind the object (development seed 13)."""
    from gavagai.teacher.responses import response_path
    from gavagai.teacher.spec import Push

    obj = np.array([0.5, 0.5])
    for seed in range(4):
        t, p = response_path(Push(distance=0.5), np.array(start), obj, seed, contact_offset=0.2)
        env.physics.place(p[0], obj)
        run = replay(t, p, obj, env=env, object_contact=True)
        disp = run.object[-1] - obj
        assert np.degrees(np.arctan2(abs(disp[0]), disp[1])) < 15 and 0.5 < disp[1] < 1.0


def test_a_push_keeps_its_heading_whatever_the_heading(env):
    """The puck's friction is the same in every direction: pushed from 16 sides, it
    goes where the hand goes (per-joint Coulomb friction pulled it to the axes)."""
    from gavagai.teacher.responses import response_path
    from gavagai.teacher.spec import Push

    obj = np.array([0.3, 0.8])
    for k, angle in enumerate(np.linspace(0.0, 2 * np.pi, 16, endpoint=False)):
        u = np.array([np.cos(angle), np.sin(angle)])
        t, p = response_path(Push(0.6, "from-start"), obj - 2.0 * u, obj, k, contact_offset=0.2)
        env.physics.place(p[0], obj)
        shift = replay(t, p, obj, env=env, object_contact=True).object[-1] - obj
        assert np.degrees(np.arccos(shift @ u / np.linalg.norm(shift))) < 8, np.degrees(angle)


def test_hovering_hand_crosses_object_without_moving_it(env):
    run = push_run(env, contact=False)
    np.testing.assert_allclose(run.object[-1], [0.5, 0.5], atol=1e-9)


def test_closed_loop_policy_runs_for_duration(env):
    target = np.array([1.0, 0.0])

    def policy(obs):
        return np.clip(2.0 * (target - obs["hand_position"]), -1, 1)

    run = closed_loop(policy, [0.0, -1.4], [2.75, 2.75], 4.0, env=env)
    assert run.times[-1] == pytest.approx(4.0)
    assert np.linalg.norm(run.hand[-1] - target) < 0.02
    assert len(run.qpos) == len(run.physics_time) == 2000


def test_same_commands_give_same_run(env):
    t, p = circle_path([0.0, 0.5], 0.5, 1.0, 2.0)
    a = replay(t, p, [2.75, 2.75], env=env)
    b = replay(t, p, [2.75, 2.75], env=env)
    np.testing.assert_array_equal(a.hand, b.hand)
