"""dm_control Physics for the planar arm, with accessors in paper units.

Every physics step runs the operational-space controller between ``mj_step1``
and ``mj_step2``: plain ``mj_step`` would compute torques from kinematics one
step stale, a constant ``v dt`` error measured in the reference notes.
"""

from __future__ import annotations

import importlib.resources
import importlib.resources.abc
import math
from pathlib import Path

import mujoco
import numpy as np
from dm_control import mujoco as dm_mujoco

from gavagai.body import kinematics, loop, units
from gavagai.body.controller import OperationalSpaceController
from gavagai.body.workspace import Workspace
from gavagai.errors import OutOfReach

MODEL_NAME = "planar_arm.xml"


def model_file() -> Path | importlib.resources.abc.Traversable:
    """Where the MJCF is: the checkout's ``models/`` beside this source tree if there
    is one, else the installed package data ``gavagai.models`` (a wheel).

    The checkout wins so that code run from a worktree never reads the model of
    another checkout that an editable install maps ``gavagai.models`` to.
    """
    here = Path(__file__).resolve().parents[2] / "models" / MODEL_NAME
    if here.is_file():
        return here
    return importlib.resources.files("gavagai.models") / MODEL_NAME


def model_xml() -> str:
    """The MJCF text of the arm (see :func:`model_file`)."""
    return model_file().read_text(encoding="utf-8")


#: The model file at import time (a path in a checkout or an unzipped install).
MODEL_PATH = model_file()

#: Null-space posture (rad): curled, elbow to the right. From it, nearest-to-rest
#: inverse kinematics reaches the whole workspace plus margin with every joint at
#: least 15 degrees from its limits and within about 80 degrees of this posture
#: (tests/test_body.py checks the grid).
REST_POSTURE = np.deg2rad([45.0, 75.0, 60.0])

#: The hand's speed limit (paper units / s; 0.25 m/s): commands faster than
#: this are scaled down to it, keeping their direction. The teacher's hand never
#: exceeds ``teacher.responses.SPEED_CAP`` = 1.9 units/s, so policies learnt
#: from it ask for less; the limit leaves 2.6x that for closed-loop corrections.
#: A full-speed reversal between two periods saturates the motors for the one
#: step of its acceleration impulse (tests/test_body_limits.py) and is still tracked.
MAX_SPEED = 5.0


class BodyFailure(RuntimeError):
    """The body was given a command it cannot execute (not a finite 2-vector).

    A run that meets one stops there and records the reason
    (:attr:`gavagai.body.run.BodyRun.failure`); the caller goes on.
    """


class Physics(dm_mujoco.Physics):
    """The arm, hand and puck. Positions and velocities are in paper units."""

    controller: OperationalSpaceController
    #: When a list, every :meth:`step` appends an array (steps, 9) of (time, x, y,
    #: x_ref, y_ref, vx, vy, vx_ref, vy_ref) in metres: the raw material of the
    #: tracking report.
    tracking_log: list | None = None
    #: When a list, every :meth:`step` appends the qpos of its steps (steps, nq)
    #: (for rendering).
    qpos_log: list | None = None

    @classmethod
    def load(cls, **controller_kwargs) -> Physics:
        physics = cls.from_xml_string(model_xml())
        physics.controller = OperationalSpaceController(
            physics.model.ptr, "hand", REST_POSTURE, **controller_kwargs
        )
        physics._site = physics.model.ptr.site("hand").id
        physics._puck_site = physics.model.ptr.site("puck").id
        physics._hand_geom = physics.model.ptr.geom("hand").id
        physics._puck_qadr = physics.model.ptr.joint("puck_x").qposadr[0]
        m = physics.model.ptr
        physics.geometry = kinematics.ArmGeometry(
            base=m.body("base").pos[:2].copy(),
            lengths=np.array(
                [m.body("link2").pos[0], m.body("link3").pos[0], m.body("hand").pos[0]]
            ),
            lower=m.jnt_range[:3, 0].copy(),
            upper=m.jnt_range[:3, 1].copy(),
        )
        x0, x1, y0, y1 = units.reachable_box()
        #: The workspace in paper units (see :mod:`gavagai.body.workspace`).
        physics.workspace = Workspace(np.array([x0, y0]), np.array([x1, y1]))
        physics.controller.workspace = physics.workspace.scaled(units.SCALE)
        return physics

    # -- accessors (paper units) ------------------------------------------
    def hand_position(self) -> np.ndarray:
        return units.to_paper(self.data.ptr.site_xpos[self._site, :2])

    def hand_velocity(self) -> np.ndarray:
        d = self.data.ptr
        jac = np.zeros((3, self.model.ptr.nv))
        mujoco.mj_jacSite(self.model.ptr, d, jac, None, self._site)
        return units.to_paper(jac[:2] @ d.qvel)

    def object_position(self) -> np.ndarray:
        return units.to_paper(self.data.ptr.site_xpos[self._puck_site, :2])

    def object_pose(self) -> tuple[float, float]:
        """Puck height (m) and tilt (deg) from the table normal."""
        d = self.data.ptr
        z_axis = d.site_xmat[self._puck_site].reshape(3, 3)[:, 2]
        tilt = np.degrees(np.arccos(np.clip(z_axis[2], -1.0, 1.0)))
        return float(d.site_xpos[self._puck_site, 2]), float(tilt)

    def joint_angles(self) -> np.ndarray:
        return self.data.ptr.qpos[:3].copy()

    # -- state -----------------------------------------------------------
    def set_object_contact(self, enabled: bool) -> None:
        """Lower the hand to puck height (contact) or let it hover over the puck.

        The paper's object is a point that the hand may cross (task d's square has
        a corner on it); only a pushing hand should move it. Contact is a property
        of a run, not of the model, so one physics serves both.
        """
        bit = 2 if enabled else 0
        self.model.ptr.geom_contype[self._hand_geom] = bit
        self.model.ptr.geom_conaffinity[self._hand_geom] = bit

    def object_contact(self) -> bool:
        return bool(self.model.ptr.geom_contype[self._hand_geom])

    def place(self, hand: np.ndarray, obj: np.ndarray) -> None:
        """Put the arm at rest with the hand at ``hand`` and the puck at ``obj`` (paper units).

        Raises
        ------
        OutOfReach
            If ``hand`` is outside the workspace (or no posture reaches it with
            every joint clear of its limits).
        """
        hand = np.asarray(hand, float)
        q = None
        if self.workspace.contains(hand):
            q = kinematics.inverse(self.geometry, units.to_metres(hand), REST_POSTURE)
        if q is None:
            raise OutOfReach(
                f"hand position ({hand[0]:.3f}, {hand[1]:.3f}) is out of the arm's reach"
            )
        d = self.data.ptr
        d.qpos[:] = 0.0
        d.qvel[:] = 0.0
        d.qpos[:3] = q
        puck = units.to_metres(obj) - self.model.ptr.body("puck").pos[:2]
        d.qpos[self._puck_qadr : self._puck_qadr + 2] = puck
        d.ctrl[:] = 0.0
        mujoco.mj_forward(self.model.ptr, d)
        self.controller.reset(d)

    def reachable(self, hand: np.ndarray) -> bool:
        """Whether :meth:`place` accepts ``hand``: inside the workspace and reached by
        inverse kinematics with every joint clear of its limits (one point, slow:
        for many points use :meth:`reachable_mask`)."""
        hand = np.asarray(hand, float)
        if not self.workspace.contains(hand):
            return False
        return kinematics.inverse(self.geometry, units.to_metres(hand), REST_POSTURE) is not None

    def reachable_mask(self, points: np.ndarray) -> np.ndarray:
        """Boolean mask (...,) of the points (..., 2) (paper units) the hand can be placed at
        and commanded to: :meth:`reachable` in closed form over arrays (tested equal)."""
        return self.workspace.contains(points)

    def command_velocity(self, velocity: np.ndarray) -> None:
        """Hand velocity (paper units / s) for the coming control period.

        Faster than :data:`MAX_SPEED` is scaled down to it (same direction); a
        period whose end leaves the workspace is projected onto it (by the
        controller). Raises :class:`BodyFailure` for anything but a finite 2-vector.
        """
        v = np.asarray(velocity, dtype=float)
        if v.shape != (2,) or not np.isfinite(v).all():
            raise BodyFailure(
                f"hand velocity command {np.asarray(velocity).tolist()!r} is not a finite 2-vector"
            )
        speed = math.hypot(v[0], v[1])
        if speed > MAX_SPEED:
            v = v * (MAX_SPEED / speed)
        self.controller.command(self.data.ptr, units.to_metres(v))

    def warning_count(self) -> int:
        """MuJoCo warnings raised since the last reset (all kinds)."""
        return int(self.data.ptr.warning.number.sum())

    def step(self, nstep: int = 1) -> None:
        """``nstep`` controlled physics steps (compiled, see :mod:`gavagai.body.loop`)."""
        track, qlog = self.tracking_log, self.qpos_log
        with self.check_invalid_state():
            done = 0
            if loop.available():
                done, log, qpos = loop.run(self, nstep, track is not None, qlog is not None)
                if track is not None:
                    track.append(log)
                if qlog is not None:
                    qlog.append(qpos)
            if done < nstep:
                self.step_python(nstep - done)

    def step_python(self, nstep: int = 1) -> None:
        """:meth:`step` through the bindings, step by step: the reference that
        the compiled loop is tested equal to, and its fallback."""
        m, d, ctrl = self.model.ptr, self.data.ptr, self.controller
        track, qlog = self.tracking_log, self.qpos_log
        # Views made once: each MjData attribute access builds a new array view.
        u, x, qpos = d.ctrl, d.site_xpos[self._site], d.qpos
        step1, step2, torque = mujoco.mj_step1, mujoco.mj_step2, ctrl.torque
        for _ in range(nstep):
            # Invariant: d holds mj_step1 results for the current state.
            u[:3] = torque(d)
            if track is not None:
                track.append(np.r_[d.time, x[:2], ctrl._out][None])
            if qlog is not None:
                qlog.append(qpos[None].copy())
            step2(m, d)
            step1(m, d)
