"""Running the body: kinesthetic replay of a path, and closed-loop control.

Both return a :class:`BodyRun`: what the body actually did, sampled at the
policy rate (what the learner perceives), plus the physics-rate tracking log and
joint trajectory (for the tracking report and for rendering).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from dm_control.rl.control import PhysicsError

from gavagai.body import units
from gavagai.body.env import ArmEnvironment, make_environment
from gavagai.body.physics import BodyFailure


@dataclass
class BodyRun:
    """One run of the body. Positions in paper units, times in seconds.

    Attributes
    ----------
    times : (K+1,) sample times at the policy rate, from 0.
    hand, hand_velocity, object : (K+1, 2) what the body did at those times.
    command : (K, 2) velocity commanded for each period.
    physics_time : (S,) physics-step times; ``hand_fine``, ``reference_fine`` (S, 2)
        hand and reference positions, ``velocity_fine``, ``velocity_reference_fine``
        (S, 2) achieved and commanded hand velocities, all in paper units.
    qpos : (S, nq) joint positions at every physics step (for rendering).
    failure : why the run stopped early (a non-finite command, or MuJoCo found
        the state invalid), None when it ran to its end. A failed run holds
        what happened up to the failure (K may be shorter than asked, even 0).
    warnings : MuJoCo warnings raised during the run (``data.warning`` counts).
    """

    times: np.ndarray
    hand: np.ndarray
    hand_velocity: np.ndarray
    object: np.ndarray
    command: np.ndarray
    physics_time: np.ndarray
    hand_fine: np.ndarray
    reference_fine: np.ndarray
    velocity_fine: np.ndarray
    velocity_reference_fine: np.ndarray
    qpos: np.ndarray
    failure: str | None = None
    warnings: int = 0

    @property
    def duration(self) -> float:
        return float(self.times[-1])


def _run(
    env: ArmEnvironment,
    start: np.ndarray,
    obj: np.ndarray,
    n_steps: int,
    next_velocity: Callable[[int, dict], np.ndarray],
    object_contact: bool,
) -> BodyRun:
    ts = env.reset(start=start, object=obj, object_contact=object_contact)
    physics = env.physics
    physics.tracking_log, physics.qpos_log = [], []
    obs = [ts.observation]
    commands = np.zeros((n_steps, 2))
    failure = None
    try:
        for k in range(n_steps):
            v = np.asarray(next_velocity(k, ts.observation), float)
            commands[k] = v if v.shape == (2,) else np.nan
            try:
                ts = env.step(v)
            except (BodyFailure, PhysicsError) as exc:
                failure = f"stopped at period {k} of {n_steps}: {exc}"
                commands = commands[:k]
                break
            obs.append(ts.observation)
        log = np.concatenate([np.zeros((0, 9)), *physics.tracking_log])
        qpos = np.concatenate([np.zeros((0, physics.model.nq)), *physics.qpos_log])
    finally:
        physics.tracking_log, physics.qpos_log = None, None
    return _body_run(env, obs, commands, log, qpos, failure, physics.warning_count())


def _body_run(env, obs, commands, log, qpos, failure, warnings) -> BodyRun:
    t0 = log[0, 0] if len(log) else 0.0
    return BodyRun(
        times=np.arange(len(obs)) * env.control_timestep(),
        hand=np.array([o["hand_position"] for o in obs]),
        hand_velocity=np.array([o["hand_velocity"] for o in obs]),
        object=np.array([o["object_position"] for o in obs]),
        command=commands,
        physics_time=log[:, 0] - t0,
        hand_fine=units.to_paper(log[:, 1:3]),
        reference_fine=units.to_paper(log[:, 3:5]),
        velocity_fine=units.to_paper(log[:, 5:7]),
        velocity_reference_fine=units.to_paper(log[:, 7:9]),
        qpos=qpos,
        failure=failure,
        warnings=warnings,
    )


def replay(
    times: np.ndarray,
    positions: np.ndarray,
    obj: np.ndarray,
    *,
    env: ArmEnvironment | None = None,
    control_rate_hz: float = 20.0,
    object_contact: bool = True,
) -> BodyRun:
    """Kinesthetic replay: the teacher guides the hand along ``positions``.

    The path is sampled at the policy rate (linear interpolation between the
    given samples) and each period's chord becomes a velocity command, so the
    body is moved through the controller exactly as a policy would move it.
    """
    times = np.asarray(times, float)
    positions = np.asarray(positions, float)
    env = env or make_environment(control_rate_hz)
    h = env.control_timestep()
    # Whole periods of the path; a path shorter than one period still gets one.
    n = max(1, int(np.floor((times[-1] - times[0]) / h + 1e-9)))
    tk = times[0] + np.arange(n + 1) * h
    nodes = np.stack([np.interp(tk, times, positions[:, i]) for i in range(2)], 1)
    vel = np.diff(nodes, axis=0) / h
    return _run(env, positions[0], obj, n, lambda k, _obs: vel[k], object_contact)


def closed_loop(
    policy: Callable[[dict], np.ndarray],
    start: np.ndarray,
    obj: np.ndarray,
    duration: float,
    *,
    env: ArmEnvironment | None = None,
    control_rate_hz: float = 20.0,
    object_contact: bool = True,
) -> BodyRun:
    """Run ``policy(observation) -> hand velocity`` for ``duration`` seconds."""
    env = env or make_environment(control_rate_hz)
    n = round(duration / env.control_timestep())
    return _run(env, start, obj, n, lambda _k, obs: policy(obs), object_contact)
