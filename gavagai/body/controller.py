"""Operational-space control of the hand from velocity commands.

A velocity command ``v`` given at the policy rate and held for one period
becomes a reference ``x_ref(t) = x_k + v (t - t_k)``. The reference starts where
the previous one ended (not where the hand is), so tracking errors never
accumulate into drift. At every physics step the controller computes

    F   = Lambda (a_ref + Kp (x_ref - x) + Kd (v_ref - J qd) - Jdot qd)
    tau = J^T F + N^T M (Kn P (q0 - q) - Dn qd) + qfrc_bias - qfrc_passive

with the task-space inertia ``Lambda = (J M^-1 J^T)^-1``, the mass-weighted
null space ``N = I - M^-1 J^T Lambda J`` and the joint-metric null-space
projector ``P = I - J^T (J J^T)^-1 J``. Measured in the reference notes:
dropping the acceleration feed-forward doubles the error and dropping the
passive-force compensation multiplies it by 13.

Why ``P``: without it the posture settles where ``(q - q0)^T M (q - q0)`` is
least, and the light wrist takes the whole deviation from ``q0``; on strokes
near the base (LASA W shape, circles at the workspace's lower corners) it drove
the wrist onto its 160 degree limit, giving 1.6-2.9 mm RMS (W) and up to 24 mm
RMS (a circle of radius 0.5 at (3.25, -2.25)). With ``P`` the posture settles
nearest ``q0`` in joint angles, as inverse kinematics resets it, and the same
runs track at 0.0003 mm and 0.04 mm RMS (tests/test_body_tracking.py).
"""

from __future__ import annotations

import mujoco
import numpy as np

from gavagai.body.workspace import Workspace


class OperationalSpaceController:
    """Hand position/velocity tracking for the planar arm (first ``n_arm`` dofs).

    Parameters
    ----------
    model : mujoco.MjModel
    site : str
        End-effector site.
    rest : array (n_arm,)
        Null-space posture target (rad); a curled posture keeps joints off their limits.
    kp : float
        Task-space stiffness (1/s^2). ``kd`` defaults to critical damping ``2 sqrt(kp)``.
    kn, dn : float
        Null-space stiffness and damping (joint space, 1/s^2 and 1/s).
    workspace : Workspace, optional
        Convex set (metres) the reference is kept in (see :meth:`command`).
    period : float
        Control period (s): how long one command is held.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        site: str = "hand",
        rest: np.ndarray | None = None,
        *,
        kp: float = 1600.0,
        kd: float | None = None,
        kn: float = 100.0,
        dn: float = 20.0,
        n_arm: int = 3,
        workspace: Workspace | None = None,
        period: float = 0.05,
    ) -> None:
        self.model = model
        self.site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
        if self.site_id < 0:
            raise ValueError(f"model has no site {site!r}")
        self.n = n_arm
        self.rest = np.zeros(n_arm) if rest is None else np.asarray(rest, float)
        self.kp = float(kp)
        self.kd = 2.0 * np.sqrt(self.kp) if kd is None else float(kd)
        self.kn, self.dn = float(kn), float(dn)
        self.workspace = workspace
        self.period = float(period)
        nv = model.nv
        self._jacp = np.zeros((3, nv))
        self._jdot = np.zeros((3, nv))
        self._minv_jt = np.zeros((2, nv))
        self._u = np.zeros(nv)
        self._mu = np.zeros(nv)
        self._zero2 = np.zeros(2)
        self._impulse_pending = False
        self.last_reference = (np.zeros(2), np.zeros(2))
        self._body = model.site_bodyid[self.site_id]
        # Reference state (metres): position at the start of the period, velocity,
        # and the acceleration impulse still to apply on the next physics step.
        self.x_k = np.zeros(2)
        self.v = np.zeros(2)
        self.t_k = 0.0
        self._a_impulse = np.zeros(2)
        self._v_before = self.v
        self.last_velocity = np.zeros(2)

    # -- reference ---------------------------------------------------------
    def reset(self, data: mujoco.MjData) -> None:
        """Hold the hand where it is, at rest."""
        self.x_k = data.site_xpos[self.site_id, :2].copy()
        self.v = np.zeros(2)
        self.t_k = data.time
        self._a_impulse = np.zeros(2)
        self._impulse_pending = False
        self._v_before = self.v

    def command(self, data: mujoco.MjData, velocity: np.ndarray) -> None:
        """Start a new period with hand velocity ``velocity`` (m/s) from now.

        When the period's end would leave :attr:`workspace`, the end is
        projected onto it and the velocity lowered to reach the projection: the
        workspace is convex, so the whole reference stays inside.
        """
        velocity = np.asarray(velocity, float)
        self.x_k = self._held(data.time)
        self.t_k = data.time
        ws = self.workspace
        if ws is not None:
            end = self.x_k + velocity * self.period
            if not ws.contains(end):
                velocity = (ws.project(end) - self.x_k) / self.period
        # The velocity change is a step: feed it forward as one physics step of
        # acceleration, so the reference stays exactly piecewise linear.
        self._a_impulse = (velocity - self.v) / self.model.opt.timestep
        self._impulse_pending = True
        self._v_before = self.v
        self.v = velocity.copy()

    def _held(self, time: float) -> np.ndarray:
        """Reference position at ``time``; it stops at the end of the period."""
        dt = time - self.t_k
        if dt > self.period + 0.5 * self.model.opt.timestep:
            dt = self.period
        return self.x_k + self.v * dt

    def reference(self, time: float) -> tuple[np.ndarray, np.ndarray]:
        """Reference hand position and velocity (m, m/s) at ``time``.

        A command is held for one period; without a new one the reference
        stops where the period ended, so it never runs out of the workspace.
        """
        if time - self.t_k > self.period + 0.5 * self.model.opt.timestep:
            return self.x_k + self.v * self.period, self._zero2
        return self.x_k + self.v * (time - self.t_k), self.v

    # -- control law -------------------------------------------------------
    def torque(self, data: mujoco.MjData) -> np.ndarray:
        """Joint torques for the current (mj_step1-fresh) state."""
        m, n = self.model, self.n
        x_ref, v_ref = self.reference(data.time)
        a_ref = self._a_impulse
        if self._impulse_pending:
            # MuJoCo integrates velocity before position, so one step of the
            # impulse lands exactly on the new line; until it has, the velocity
            # to damp towards is the old one.
            v_ref = self._v_before
            self._impulse_pending = False
            self._a_impulse = self._zero2
        self.last_reference = (x_ref, v_ref)

        mujoco.mj_jacSite(m, data, self._jacp, None, self.site_id)
        mujoco.mj_jacDot(m, data, self._jdot, None, data.site_xpos[self.site_id], self._body)
        jac = self._jacp[:2]
        J = jac[:, :n]
        qd = data.qvel[:n]
        x = data.site_xpos[self.site_id, :2]
        v = J @ qd
        self.last_velocity = v
        # M^-1 J^T through MuJoCo's factorisation: no explicit inverse.
        mujoco.mj_solveM(m, data, self._minv_jt, jac)
        Lambda = _inv_sym2(self._minv_jt[:, :n] @ J.T)
        jdot_qd = self._jdot[:2, :n] @ qd
        F = Lambda @ (a_ref + self.kp * (x_ref - x) + self.kd * (v_ref - v) - jdot_qd)
        # Posture error projected on the kinematic null space in the joint (not
        # the mass) metric: its equilibrium is the posture nearest ``rest`` in
        # plain joint angles, the one inverse kinematics resets to.
        dq = self.rest - data.qpos[:n]
        dq = dq - J.T @ (_inv_sym2(J @ J.T) @ (J @ dq))
        u = self._u
        u[:n] = self.kn * dq - self.dn * qd
        mujoco.mj_mulM(m, data, self._mu, u)
        tau_null = self._mu[:n] - J.T @ (Lambda @ (J @ u[:n]))
        return J.T @ F + tau_null + data.qfrc_bias[:n] - data.qfrc_passive[:n]


def _inv_sym2(A: np.ndarray, eps: float = 1e-10) -> np.ndarray:
    """Inverse of a symmetric 2x2 matrix; damped near singular postures."""
    a, b, d = A[0, 0], A[0, 1], A[1, 1]
    det = a * d - b * b
    if det < eps * max(a * d, 1e-30):
        return np.linalg.pinv(A, rcond=1e-6)
    return np.array([[d, -b], [-b, a]]) / det
