"""The compiled control law equals the numpy one (through MuJoCo's own J, Jdot, M^-1, M)."""

from __future__ import annotations

import mujoco
import numpy as np

from gavagai.body import units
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
        ctrl._impulse_pending = False  # compare the plain law (a_ref as given below)
        a_ref = rng.normal(0.0, 1.0, 2)
        ctrl._a_impulse = a_ref
        x_ref, v_ref = ctrl.reference(d.time)
        fast = ctrl.torque(d).copy()
        v_fast = ctrl.last_velocity.copy()
        slow = ctrl.torque_reference(d, x_ref, v_ref, a_ref)
        scale = np.abs(slow).max()
        np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-12 * max(scale, 1.0))
        jac = np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jac, None, ctrl.site_id)
        np.testing.assert_allclose(v_fast, jac[:2] @ d.qvel, rtol=0, atol=1e-14)
