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

The law runs compiled (:func:`_osc_torque`, numba) at every physics step: the
numpy version (:meth:`OperationalSpaceController.torque_reference`, kept as the
tests' exact reference) cost 6x more per step and held the controlled physics at
about 0.1 of raw ``mj_step`` (benchmarks/bench_body.py). The reference state is
one array (:data:`_XK` ...) so that :func:`_control`, the whole step of the
controller, runs inside the compiled physics loop (:mod:`gavagai.body.loop`).
"""

from __future__ import annotations

import mujoco
import numba
import numpy as np

from gavagai.body.workspace import Workspace

#: Layout of the controller's reference state array: hand position at the
#: period's start (2), velocity (2), start time, hold time, period, acceleration
#: impulse (2), whether it is pending (0/1), the velocity before the command (2).
_XK, _V, _TK, _HOLD, _PERIOD, _AIMP, _PENDING, _VB, _NREF = 0, 2, 4, 5, 6, 7, 9, 10, 12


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

    def __init__(  # noqa: PLR0913 (controller gains)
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
        if n_arm != 3:
            raise ValueError("the compiled control law is written for the 3-link arm")
        self._gains = np.array([self.kp, self.kd, self.kn, self.dn])
        self._data = None
        planar = (model.jnt_type[:3] == mujoco.mjtJoint.mjJNT_HINGE).all() and np.allclose(
            model.jnt_axis[:3], [0.0, 0.0, 1.0]
        )
        if not planar or model.jnt_dofadr[2] != 2:
            raise ValueError("the compiled control law is written for a planar 3-hinge arm")
        # Where each entry of the arm's 3x3 block sits in MuJoCo's sparse
        # lower-triangular M (rows M_rowadr, columns M_colind).
        self._midx = np.zeros((3, 3), dtype=np.int64)
        for i in range(3):
            for k in range(model.M_rownnz[i]):
                adr = model.M_rowadr[i] + k
                j = model.M_colind[adr]
                self._midx[i, j] = self._midx[j, i] = adr
        nv = model.nv
        self._jacp = np.zeros((3, nv))
        self._jdot = np.zeros((3, nv))
        self._tau = np.zeros(n_arm)
        self._body = model.site_bodyid[self.site_id]
        self._timestep = model.opt.timestep
        # The reference state (see _REF_FIELDS) lives in one array, read and
        # updated in place by the compiled law; _out receives x_ref, the hand
        # velocity J qd and v_ref of the latest step.
        self._ref = np.zeros(_NREF)
        self._out = np.zeros(6)
        self.period = float(period)
        self._ref[_HOLD] = self.period + 0.5 * model.opt.timestep

    # Reference state (metres): position at the start of the period, velocity,
    # start time, how long the command holds, and the acceleration impulse still
    # to apply on the next physics step (with the velocity it steps from).
    @property
    def period(self) -> float:
        """Control period (s): how long one command is held."""
        return float(self._ref[_PERIOD])

    @period.setter
    def period(self, value: float) -> None:
        self._ref[_PERIOD] = float(value)

    @property
    def x_k(self) -> np.ndarray:
        return self._ref[_XK : _XK + 2].copy()

    @property
    def v(self) -> np.ndarray:
        return self._ref[_V : _V + 2].copy()

    @property
    def t_k(self) -> float:
        return float(self._ref[_TK])

    @property
    def last_reference(self) -> tuple[np.ndarray, np.ndarray]:
        """(x_ref, v_ref) of the latest step: buffers that the next step overwrites."""
        return self._out[0:2], self._out[4:6]

    @property
    def last_velocity(self) -> np.ndarray:
        """Hand velocity J qd of the latest step (a buffer, as :attr:`last_reference`)."""
        return self._out[2:4]

    # -- reference ---------------------------------------------------------
    def reset(self, data: mujoco.MjData) -> None:
        """Hold the hand where it is, at rest."""
        r = self._ref
        r[_XK : _XK + 2] = data.site_xpos[self.site_id, :2]
        r[_V : _V + 2] = 0.0
        r[_TK] = data.time
        r[_HOLD] = self.period + 0.5 * self.model.opt.timestep
        r[_AIMP : _AIMP + 2] = 0.0
        r[_PENDING] = 0.0
        r[_VB : _VB + 2] = 0.0

    def command(self, data: mujoco.MjData, velocity: np.ndarray) -> None:
        """Start a new period with hand velocity ``velocity`` (m/s) from now.

        When the period's end would leave :attr:`workspace`, the end is
        projected onto it and the velocity lowered to reach the projection: the
        workspace is convex, so the whole reference stays inside.
        """
        velocity = np.asarray(velocity, float)
        r, period = self._ref, self.period
        x_k = self._held(data.time)
        ws = self.workspace
        if ws is not None:
            end = x_k + velocity * period
            if not ws.contains(end):
                velocity = (ws.project(end) - x_k) / period
        r[_XK : _XK + 2] = x_k
        r[_TK] = data.time
        # A command is held for one period (half a step of slack for rounding).
        r[_HOLD] = period + 0.5 * self.model.opt.timestep
        # The velocity change is a step: feed it forward as one physics step of
        # acceleration, so the reference stays exactly piecewise linear.
        r[_AIMP : _AIMP + 2] = (velocity - r[_V : _V + 2]) / self.model.opt.timestep
        r[_PENDING] = 1.0
        r[_VB : _VB + 2] = r[_V : _V + 2]
        r[_V : _V + 2] = velocity

    def _held(self, time: float) -> np.ndarray:
        """Reference position at ``time``; it stops at the end of the period."""
        r = self._ref
        dt = time - r[_TK]
        if dt > r[_HOLD]:
            dt = r[_PERIOD]
        return r[_XK : _XK + 2] + r[_V : _V + 2] * dt

    def reference(self, time: float) -> tuple[np.ndarray, np.ndarray]:
        """Reference hand position and velocity (m, m/s) at ``time``.

        A command is held for one period; without a new one the reference
        stops where the period ended, so it never runs out of the workspace.
        """
        r = self._ref
        if time - r[_TK] > r[_HOLD]:
            return r[_XK : _XK + 2] + r[_V : _V + 2] * r[_PERIOD], np.zeros(2)
        return r[_XK : _XK + 2] + r[_V : _V + 2] * (time - r[_TK]), self.v

    def set_acceleration(self, a_ref: np.ndarray) -> None:
        """Feed ``a_ref`` forward at every step from now (the plain law, for tests):
        no impulse pending, so v_ref is the command's velocity."""
        self._ref[_AIMP : _AIMP + 2] = a_ref
        self._ref[_PENDING] = 0.0

    # -- control law -------------------------------------------------------
    def torque(self, data: mujoco.MjData) -> np.ndarray:
        """Joint torques (3,) for the current (mj_step1-fresh) state; one step of
        the reference (a pending impulse is spent).

        The returned array, :attr:`last_reference` and :attr:`last_velocity` are
        buffers that the next call overwrites: copy them to keep them.
        """
        if data is not self._data:
            self._bind(data)
        _control(self._ref, data.time, self.rest, self._gains, *self.views, self._tau, self._out)
        return self._tau

    def _bind(self, data: mujoco.MjData) -> None:
        """Keep views of ``data``'s arrays: each attribute access builds a new
        numpy view (about 0.2 us), and the buffers never move."""
        self._data = data
        #: The state the compiled law reads (see :func:`_control`).
        self.views = (
            data.M,
            self._midx,
            data.xanchor,
            data.site_xpos[self.site_id],
            data.qpos,
            data.qvel,
            data.qfrc_bias,
            data.qfrc_passive,
        )

    def bound_views(self, data: mujoco.MjData) -> tuple:
        """:attr:`views` of ``data`` (bound on first use)."""
        if data is not self._data:
            self._bind(data)
        return self.views

    def torque_reference(self, data: mujoco.MjData, x_ref, v_ref, a_ref) -> np.ndarray:
        """The control law in numpy, through MuJoCo's own M^-1 and M products.

        The exact reference for the compiled :func:`_osc_torque` (tests compare
        them); not used in the loop.
        """
        m, n = self.model, self.n
        mujoco.mj_jacSite(m, data, self._jacp, None, self.site_id)
        mujoco.mj_jacDot(m, data, self._jdot, None, data.site_xpos[self.site_id], self._body)
        jac = self._jacp[:2]
        J = jac[:, :n]
        qd = data.qvel[:n]
        x = data.site_xpos[self.site_id, :2]
        v = J @ qd
        minv_jt = np.zeros((2, m.nv))
        mujoco.mj_solveM(m, data, minv_jt, jac)
        Lambda = _inv_sym2(minv_jt[:, :n] @ J.T)
        jdot_qd = self._jdot[:2, :n] @ qd
        F = Lambda @ (a_ref + self.kp * (x_ref - x) + self.kd * (v_ref - v) - jdot_qd)
        # Posture error projected on the kinematic null space in the joint (not
        # the mass) metric: its equilibrium is the posture nearest ``rest`` in
        # plain joint angles, the one inverse kinematics resets to.
        dq = self.rest - data.qpos[:n]
        dq = dq - J.T @ (_inv_sym2(J @ J.T) @ (J @ dq))
        u = np.zeros(m.nv)
        u[:n] = self.kn * dq - self.dn * qd
        mu = np.zeros(m.nv)
        mujoco.mj_mulM(m, data, mu, u)
        tau_null = mu[:n] - J.T @ (Lambda @ (J @ u[:n]))
        return J.T @ F + tau_null + data.qfrc_bias[:n] - data.qfrc_passive[:n]


@numba.njit(cache=True)
def _inv2_nb(a: float, b: float, d: float, eps: float = 1e-10):
    """Entries (a, b, d) of the inverse of [[a, b], [b, d]]; pinv near singular (as _inv_sym2)."""
    det = a * d - b * b
    if det < eps * max(a * d, 1e-30):
        P = np.linalg.pinv(np.array([[a, b], [b, d]]), rcond=1e-6)
        return P[0, 0], P[0, 1], P[1, 1]
    return d / det, -b / det, a / det


@numba.njit(cache=True)
def _chol_solve3(M, J):
    """M[:3, :3]^-1 J^T (3, 2) by Cholesky: M's arm block is symmetric positive definite."""
    L = np.zeros((3, 3))
    for i in range(3):
        for j in range(i + 1):
            acc = M[i, j]
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            L[i, j] = np.sqrt(acc) if i == j else acc / L[j, j]
    X = np.zeros((3, 2))
    for c in range(2):
        y = np.zeros(3)
        for i in range(3):
            acc = J[c, i]
            for k in range(i):
                acc -= L[i, k] * y[k]
            y[i] = acc / L[i, i]
        for i in range(2, -1, -1):
            acc = y[i]
            for k in range(i + 1, 3):
                acc -= L[k, i] * X[k, c]
            X[i, c] = acc / L[i, i]
    return X


@numba.njit(cache=True)
def _osc_torque(  # noqa: PLR0913 (numba kernel)
    Msp, midx, xanchor, xsite, qpos, qvel, x_ref, v_ref, a_ref, rest, gains, bias, passive, tau, v
):
    """The control law of the module docstring for the 3 arm dofs, compiled.

    Planar arm (hinges about z, checked at construction): the Jacobian column of
    joint i is z x (x - p_i) with p_i its anchor, and its time derivative
    z x (xdot - p_i dot), as mj_jacSite and mj_jacDot compute them. The arm's
    block of M (read from MuJoCo's sparse M) is separate from the puck's, so
    M^-1 J^T is solved on the 3x3 block (Cholesky). Loops, not BLAS: for 2x3
    matrices the library calls cost more than the arithmetic. Writes the
    torques into ``tau`` (3,) and the hand velocity J qd into ``v`` (2,).
    """
    n = 3
    kp, kd, kn, dn = gains[0], gains[1], gains[2], gains[3]
    qd = qvel[:n]
    J = np.empty((2, n))
    M = np.empty((n, n))
    for i in range(n):
        J[0, i] = -(xsite[1] - xanchor[i, 1])
        J[1, i] = xsite[0] - xanchor[i, 0]
        for j in range(n):
            M[i, j] = Msp[midx[i, j]]
    v[0] = J[0, 0] * qd[0] + J[0, 1] * qd[1] + J[0, 2] * qd[2]
    v[1] = J[1, 0] * qd[0] + J[1, 1] * qd[1] + J[1, 2] * qd[2]
    # Jdot qd = sum_i qd_i z x (v - p_i dot), p_i dot = sum_{j<i} qd_j z x (p_i - p_j).
    jdq0 = 0.0
    jdq1 = 0.0
    for i in range(n):
        pd0 = 0.0
        pd1 = 0.0
        for j in range(i):
            pd0 -= qd[j] * (xanchor[i, 1] - xanchor[j, 1])
            pd1 += qd[j] * (xanchor[i, 0] - xanchor[j, 0])
        jdq0 -= qd[i] * (v[1] - pd1)
        jdq1 += qd[i] * (v[0] - pd0)
    minv_jt = _chol_solve3(M, J)  # (3, 2) = M^-1 J^T
    A = np.zeros((2, 2))
    B = np.zeros((2, 2))
    for r in range(2):
        for c in range(2):
            for i in range(n):
                A[r, c] += J[r, i] * minv_jt[i, c]
                B[r, c] += J[r, i] * J[c, i]
    la, lb, ld = _inv2_nb(A[0, 0], A[0, 1], A[1, 1])
    e0 = a_ref[0] + kp * (x_ref[0] - xsite[0]) + kd * (v_ref[0] - v[0]) - jdq0
    e1 = a_ref[1] + kp * (x_ref[1] - xsite[1]) + kd * (v_ref[1] - v[1]) - jdq1
    F0, F1 = la * e0 + lb * e1, lb * e0 + ld * e1
    # Null space: joint-metric projection of the posture error (see torque_reference).
    dq = rest - qpos[:n]
    ia, ib, id_ = _inv2_nb(B[0, 0], B[0, 1], B[1, 1])
    w0 = J[0, 0] * dq[0] + J[0, 1] * dq[1] + J[0, 2] * dq[2]
    w1 = J[1, 0] * dq[0] + J[1, 1] * dq[1] + J[1, 2] * dq[2]
    y0, y1 = ia * w0 + ib * w1, ib * w0 + id_ * w1
    u = np.empty(n)
    for i in range(n):
        u[i] = kn * (dq[i] - (J[0, i] * y0 + J[1, i] * y1)) - dn * qd[i]
    mu = np.zeros(n)
    for r in range(n):
        for c in range(n):
            mu[r] += M[r, c] * u[c]
    ju0 = J[0, 0] * u[0] + J[0, 1] * u[1] + J[0, 2] * u[2]
    ju1 = J[1, 0] * u[0] + J[1, 1] * u[1] + J[1, 2] * u[2]
    g0, g1 = la * ju0 + lb * ju1, lb * ju0 + ld * ju1
    for i in range(n):
        tau[i] = J[0, i] * (F0 - g0) + J[1, i] * (F1 - g1) + mu[i] + bias[i] - passive[i]


@numba.njit(cache=True)
def _control(  # noqa: PLR0913 (numba kernel)
    ref, time, rest, gains, Msp, midx, xanchor, xsite, qpos, qvel, bias, passive, tau, out
):
    """One physics step of the controller, compiled: the reference at ``time``
    (:meth:`OperationalSpaceController.reference`), the pending impulse spent,
    then :func:`_osc_torque` into ``tau``. ``out`` (6,) receives x_ref, the hand
    velocity J qd and v_ref (the tracking log's order)."""
    x_ref, v_hand, v_ref = out[0:2], out[2:4], out[4:6]
    dt = time - ref[_TK]
    held = dt > ref[_HOLD]
    for i in range(2):
        if held:
            x_ref[i] = ref[_XK + i] + ref[_V + i] * ref[_PERIOD]
            v_ref[i] = 0.0
        else:
            x_ref[i] = ref[_XK + i] + ref[_V + i] * dt
            v_ref[i] = ref[_V + i]
    pending = ref[_PENDING] != 0.0
    if pending:
        # MuJoCo integrates velocity before position, so one step of the
        # impulse lands exactly on the new line; until it has, the velocity to
        # damp towards is the old one.
        v_ref[0], v_ref[1] = ref[_VB], ref[_VB + 1]
    a_ref = ref[_AIMP : _AIMP + 2]
    _osc_torque(
        Msp,
        midx,
        xanchor,
        xsite,
        qpos,
        qvel,
        x_ref,
        v_ref,
        a_ref,
        rest,
        gains,
        bias,
        passive,
        tau,
        v_hand,
    )
    if pending:
        ref[_PENDING] = 0.0
        ref[_AIMP] = ref[_AIMP + 1] = 0.0


def _inv_sym2(A: np.ndarray, eps: float = 1e-10) -> np.ndarray:
    """Inverse of a symmetric 2x2 matrix; damped near singular postures."""
    a, b, d = A[0, 0], A[0, 1], A[1, 1]
    det = a * d - b * b
    if det < eps * max(a * d, 1e-30):
        return np.linalg.pinv(A, rcond=1e-6)
    return np.array([[d, -b], [-b, a]]) / det
