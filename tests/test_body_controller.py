"""The compiled control law equals the numpy one (through MuJoCo's own J, Jdot, M^-1, M),
and the compiled physics loop equals the bindings' step-by-step loop bit for bit."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from dm_control.rl.control import PhysicsError

from gavagai.body import loop, units
from gavagai.body.env import make_environment
from gavagai.body.physics import Physics


def test_compiled_torque_equals_numpy_reference():
    physics = Physics.load()
    m, d, ctrl = physics.model.ptr, physics.data.ptr, physics.controller
    rng = np.random.default_rng(0)
    x0, x1, y0, y1 = units.reachable_box()
    for _ in range(50):
        physics.place(rng.uniform([x0, y0], [x1, y1]), [2.75, 2.75])
        d.qvel[:3] = rng.normal(0.0, 2.0, 3)  # rad/s: Coriolis and Jdot terms matter
        mujoco.mj_step1(m, d)
        ctrl.command(d, rng.normal(0.0, 0.1, 2))
        a_ref = rng.normal(0.0, 1.0, 2)
        ctrl.set_acceleration(a_ref)  # compare the plain law (a_ref as given)
        x_ref, v_ref = ctrl.reference(d.time)
        fast = ctrl.torque(d).copy()
        v_fast = ctrl.last_velocity.copy()
        slow = ctrl.torque_reference(d, x_ref, v_ref, a_ref)
        scale = np.abs(slow).max()
        np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-12 * max(scale, 1.0))
        jac = np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jac, None, ctrl.site_id)
        np.testing.assert_allclose(v_fast, jac[:2] @ d.qvel, rtol=0, atol=1e-14)


def _drive(env, compiled: bool, commands, blow_up_at=None):
    """Run ``commands`` (one per period) through the compiled or the Python loop;
    return everything the runs record. ``blow_up_at``: the period whose middle
    gets a huge joint velocity (MuJoCo warns and resets the state mid-call)."""
    physics = env.physics
    env.reset(start=[0.5, -0.5], object=[0.5, 0.5], object_contact=True)
    physics.tracking_log, physics.qpos_log = [], []
    n_sub = round(env.control_timestep() / physics.model.opt.timestep)
    step = physics.step if compiled else physics.step_python
    errors = []
    for k, v in enumerate(commands):
        physics.command_velocity(v)
        if k == blow_up_at:
            step(n_sub // 2)
            physics.data.qvel[0] = 1e20
        try:
            with physics.check_invalid_state():
                step(n_sub - (n_sub // 2 if k == blow_up_at else 0))
        except PhysicsError as exc:
            errors.append(str(exc))
    d = physics.data
    return (
        np.concatenate(physics.tracking_log),
        np.concatenate(physics.qpos_log),
        np.r_[d.time, d.qpos, d.qvel, d.act, d.ctrl],
        d.warning.number.copy(),
        errors,
    )


@pytest.mark.parametrize("rate", [20.0, 7.0, 300.0])
@pytest.mark.parametrize("blow_up_at", [None, 3])
def test_compiled_loop_equals_python_loop_bitwise(rate, blow_up_at):
    """Pushing the puck (contacts), a full-speed reversal (saturated motors), a
    command out of the workspace (projected), holding without a new command."""
    assert loop.available()  # else both sides would be the Python loop
    up, down, out = [0.0, 0.5], [0.0, -5.0], [50.0, 0.0]
    commands = [up] * 6 + [down, up, out] + [up] * 3
    env = make_environment(rate)
    compiled = _drive(env, True, commands, blow_up_at)
    python = _drive(env, False, commands, blow_up_at)
    for a, b in zip(compiled[:4], python[:4], strict=True):
        np.testing.assert_array_equal(a, b)
    assert compiled[4] == python[4]
    assert (compiled[3].sum() > 0) == (blow_up_at is not None)
    assert len(compiled[0]) == len(commands) * round(
        env.control_timestep() / env.physics.model.opt.timestep
    )


def test_arena_use_is_far_below_its_size():
    """The compiled loop cannot turn a fatal MuJoCo error into an exception
    (gavagai.body.loop); the only one a step can raise here is an exhausted
    arena. Measured: 4,036 bytes of 13.6 MB while pushing the puck."""
    env = make_environment(20.0)
    t = np.linspace(0, 4, 401)
    p = np.c_[np.full_like(t, 0.5), -0.5 + 0.5 * t]
    from gavagai.body.run import replay

    replay(t, p, [0.5, 0.5], env=env, object_contact=True)
    d = env.physics.data.ptr
    assert 0 < d.maxuse_arena < 0.01 * d.narena
