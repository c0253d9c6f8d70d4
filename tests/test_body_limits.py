"""A body that cannot be broken by its commands (issue 8).

Speeds saturate at ``MAX_SPEED``, torques at the motors' ``ctrlrange``, the
reference is projected onto the workspace, a non-finite command stops that run
with a recorded failure, and any control rate in the documented [1, 1000] Hz
works. A fuzz test drives the body with random, huge and NaN commands.
"""

from __future__ import annotations

import numpy as np
import pytest

from gavagai.body import units
from gavagai.body.env import make_environment
from gavagai.body.physics import MAX_SPEED, Physics
from gavagai.body.run import closed_loop, replay
from gavagai.evaluation.tracking import tracking_errors


@pytest.fixture(scope="module")
def env():
    return make_environment(20.0)


def scripted(commands):
    it = iter(commands)
    return lambda _obs: next(it)


def test_reachable_mask_equals_scalar_reachable():
    physics = Physics.load()
    x0, x1, y0, y1 = units.reachable_box()
    rng = np.random.default_rng(0)
    # Points around and well beyond the workspace, plus its exact corners and edges.
    pts = rng.uniform([x0 - 3, y0 - 3], [x1 + 3, y1 + 3], size=(1500, 2))
    edges = np.array([[x0, y0], [x1, y1], [x0, y1], [x1, y0], [x0 - 1e-9, 0.0], [x1, 1.0]])
    pts = np.concatenate([pts, edges, [[np.nan, 0.0], [np.inf, 1.0]]])
    mask = physics.reachable_mask(pts)
    scalar = np.array([physics.reachable(p) for p in pts])
    np.testing.assert_array_equal(mask, scalar)
    assert 0.2 < mask.mean() < 0.8  # both answers are exercised
    assert physics.reachable_mask(pts.reshape(-1, 1, 2)).shape == (len(pts), 1)


def test_speed_saturates_at_limit_keeping_direction(env):
    env.reset(start=[0.0, 0.0], object=[2.75, 2.75])
    env.step([3e6, 4e6])  # direction (0.6, 0.8), far too fast
    v_ref = env.physics.controller.v / units.SCALE
    np.testing.assert_allclose(np.linalg.norm(v_ref), MAX_SPEED, rtol=1e-12)
    np.testing.assert_allclose(v_ref / np.linalg.norm(v_ref), [0.6, 0.8], atol=1e-12)


def test_command_out_of_workspace_is_projected(env):
    x1 = units.reachable_box()[1]
    start = np.array([x1 - 0.1, 0.0])
    run = closed_loop(scripted([[1.0, 0.5]] * 20), start, [2.75, 2.75], 1.0, env=env)
    assert run.failure is None and run.warnings == 0
    assert env.physics.workspace.contains(run.reference_fine).all()
    # The reference slides along the wall x = x1 instead of leaving it (the log
    # holds the reference at the start of each physics step).
    dt = env.physics.model.opt.timestep
    np.testing.assert_allclose(run.reference_fine[-1], [x1, 0.5 * (1.0 - dt)], atol=1e-9)
    assert abs(run.hand[-1, 0] - x1) < 0.01


def test_reference_stops_when_no_new_command(env):
    env.reset(start=[0.0, 0.0], object=[2.75, 2.75])
    env.physics.command_velocity(np.array([1.0, 0.0]))
    env.physics.step(500)  # 1 s: 20 periods of 0.05 s without a new command
    np.testing.assert_allclose(env.physics.hand_position(), [0.05, 0.0], atol=1e-3)


@pytest.mark.parametrize("bad", [[np.nan, 0.0], [0.0, np.inf], [-np.inf, 1.0], [1.0, 2.0, 3.0]])
def test_non_finite_command_stops_run_with_failure_and_body_goes_on(env, bad):
    cmds = [[0.5, 0.0]] * 3 + [bad] + [[0.5, 0.0]] * 5
    run = closed_loop(scripted(cmds), [0.0, -1.4], [2.75, 2.75], 0.45, env=env)
    assert run.failure is not None and "period 3 of 9" in run.failure
    assert "finite" in run.failure
    assert len(run.hand) == 4 and len(run.times) == 4 and len(run.command) == 3
    assert np.isfinite(run.hand).all() and run.warnings == 0
    # The same environment runs the next episode normally.
    ok = closed_loop(scripted([[0.5, 0.0]] * 9), [0.0, -1.4], [2.75, 2.75], 0.45, env=env)
    assert ok.failure is None
    assert tracking_errors(ok)["position_rms_mm"] <= 1.0


def test_torques_stay_within_ctrlrange(env):
    m = env.physics.model.ptr
    assert m.actuator_ctrllimited.all()
    lo, hi = m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
    physics = env.physics
    env.reset(start=[0.0, 0.0], object=[2.75, 2.75])
    n_sub = round(env.control_timestep() / m.opt.timestep)
    peak = np.zeros(3)
    for k in range(10):  # full-speed reversals every period: torque-saturating impulses
        physics.command_velocity(np.array([MAX_SPEED * (-1) ** k, 0.0]))
        for _ in range(n_sub):
            physics.step(1)
            force = physics.data.actuator_force
            assert (force >= lo - 1e-12).all() and (force <= hi + 1e-12).all()
            peak = np.maximum(peak, np.abs(force) / hi)
    assert peak.max() == pytest.approx(1.0)  # the limit was reached, and held
    assert physics.warning_count() == 0


@pytest.mark.parametrize("rate", [1.0, 7.0, 300.0, 1000.0])
def test_any_documented_control_rate_works(rate):
    env = make_environment(rate)
    dt = env.physics.model.opt.timestep
    assert dt <= 0.002 + 1e-15
    n_sub = round(env.control_timestep() / dt)
    assert n_sub * dt == pytest.approx(1.0 / rate, rel=1e-12)
    t = np.linspace(0.0, 2.0, 401)
    p = np.c_[0.5 * np.cos(t), 0.5 * np.sin(t)]
    run = replay(t, p, [2.75, 2.75], env=env)
    assert run.failure is None and run.warnings == 0
    assert run.duration == pytest.approx(2.0)
    assert tracking_errors(run)["position_rms_mm"] <= 1.0
    # A path shorter than one period still gets one period.
    h = env.control_timestep()
    short = replay(np.array([0.0, 0.5 * h]), p[:2], [2.75, 2.75], env=env)
    assert len(short.times) == 2 and short.failure is None


def test_slow_rate_closed_loop_far_target_stays_stable():
    env = make_environment(1.0)
    run = closed_loop(scripted([[50.0, 50.0], [-50.0, 0.0]] * 3), [0.0, -1.4], [1, 1], 6.0, env=env)
    assert run.failure is None and run.warnings == 0
    assert env.physics.workspace.contains(run.reference_fine).all()


def fuzz_commands(rng, kind: int, n: int) -> np.ndarray:
    if kind == 0:  # sane: a policy's speeds
        return rng.normal(size=(n, 2)) * 1.0
    if kind == 1:  # huge, any direction
        return rng.normal(size=(n, 2)) * 10.0 ** rng.uniform(1, 300)
    if kind == 2:  # full-speed reversals
        return np.outer((-1.0) ** np.arange(n), rng.normal(size=2)) * 100.0
    cmds = rng.normal(size=(n, 2)) * 10.0 ** rng.uniform(-1, 3)  # with one non-finite
    cmds[rng.integers(n), rng.integers(2)] = rng.choice([np.nan, np.inf, -np.inf])
    return cmds


def test_fuzz_random_huge_and_nan_commands(env):
    """1,000 short episodes (5 periods each): zero MuJoCo warnings, references in the
    workspace, failures exactly for the runs with a non-finite command."""
    rng = np.random.default_rng(0)
    x0, x1, y0, y1 = units.reachable_box()
    ws = env.physics.workspace
    n_fail = 0
    for episode in range(1000):
        kind = episode % 4
        cmds = fuzz_commands(rng, kind, 5)
        start = rng.uniform([x0, y0], [x1, y1])
        run = closed_loop(scripted(cmds), start, [2.75, 2.75], 0.25, env=env)
        assert run.warnings == 0, (episode, run.warnings)
        assert (run.failure is not None) == (kind == 3), (episode, run.failure)
        n_fail += run.failure is not None
        assert ws.contains(run.reference_fine).all()
        assert np.isfinite(run.hand).all()
    assert n_fail == 250
    # Sane tracking still holds on the fuzzed environment.
    t = np.arange(0, 4.0 + 1e-9, 0.005)
    p = np.c_[0.5 + 0.5 * np.cos(2 * t), 0.5 + 0.5 * np.sin(2 * t)]
    assert tracking_errors(replay(t, p, [2.75, 2.75], env=env))["position_rms_mm"] <= 1.0
