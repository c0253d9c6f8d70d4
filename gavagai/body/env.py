"""The body as a dm_env environment: action = desired hand velocity.

Follows dm_control's Physics/Task split: :class:`~gavagai.body.physics.Physics`
knows the model, :class:`HandVelocityTask` knows what an action and an
observation are. Units are paper units throughout.
"""

from __future__ import annotations

import collections
import math

import numpy as np
from dm_control.rl import control
from dm_control.suite import base
from dm_env import specs

from gavagai.body.physics import MAX_SPEED, Physics

__all__ = ["MAX_SPEED", "ArmEnvironment", "HandVelocityTask", "make_environment"]


class HandVelocityTask(base.Task):
    """Drive the hand with 2-D velocity commands; no reward (this is imitation)."""

    def __init__(self, random=None) -> None:
        super().__init__(random=random)
        self.start = np.array([0.0, -1.4])
        self.object = np.array([0.0, 1.5])
        self.object_contact = True

    def set_context(
        self, start: np.ndarray, obj: np.ndarray, object_contact: bool | None = None
    ) -> None:
        self.start = np.asarray(start, float).copy()
        self.object = np.asarray(obj, float).copy()
        if object_contact is not None:
            self.object_contact = bool(object_contact)

    def initialize_episode(self, physics: Physics) -> None:
        physics.set_object_contact(self.object_contact)
        physics.place(self.start, self.object)

    def action_spec(self, physics: Physics) -> specs.BoundedArray:
        return specs.BoundedArray((2,), np.float64, -MAX_SPEED, MAX_SPEED, name="hand_velocity")

    def before_step(self, action, physics: Physics) -> None:
        # Saturation, workspace projection and refusal of non-finite commands
        # happen in the physics, for every caller.
        physics.command_velocity(action)

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        return collections.OrderedDict(
            hand_position=physics.hand_position(),
            hand_velocity=physics.hand_velocity(),
            object_position=physics.object_position(),
        )

    def get_reward(self, physics: Physics) -> float:
        return 0.0


class ArmEnvironment(control.Environment):
    """``reset(start, object, object_contact)`` puts the arm at rest, hand at ``start``.

    ``object_contact`` (kept from the last reset when None) says whether the hand
    touches the puck during this episode (see ``Physics.set_object_contact``).

    Raises :class:`gavagai.errors.OutOfReach` when ``start`` cannot be reached.
    """

    def reset(self, start=None, object=None, object_contact=None):
        task: HandVelocityTask = self.task
        task.set_context(
            task.start if start is None else start,
            task.object if object is None else object,
            object_contact,
        )
        return super().reset()


def make_environment(
    control_rate_hz: float = 20.0, time_limit: float = float("inf"), **controller_kwargs
) -> ArmEnvironment:
    """The arm environment with the policy running at ``control_rate_hz``.

    The physics steps at most every 2 ms (the model's timestep): at rates that
    do not divide 500 Hz (1000 Hz, 300 Hz, ...) the timestep is shortened to
    ``1 / (rate * n)`` with ``n`` the fewest steps per period that keep it
    <= 2 ms, so every period is a whole number of steps. Rates dividing 500 Hz
    (20 Hz, 1 Hz, ...) keep the model's timestep exactly.
    """
    rate = float(control_rate_hz)
    if not (math.isfinite(rate) and rate > 0):
        raise ValueError(f"control rate must be a positive number of Hz, got {control_rate_hz!r}")
    physics = Physics.load(**controller_kwargs)
    dt0 = physics.model.opt.timestep
    n_sub = max(1, math.ceil(1.0 / (rate * dt0) - 1e-9))
    if abs(n_sub * rate * dt0 - 1.0) > 1e-9:
        physics.model.opt.timestep = 1.0 / (rate * n_sub)
    physics.controller.period = n_sub * physics.model.opt.timestep
    env = ArmEnvironment(
        physics,
        HandVelocityTask(),
        time_limit=time_limit,
        n_sub_steps=n_sub,
    )
    #: The arguments that make this environment again (in a worker process:
    #: :mod:`gavagai.body.batch`).
    env.recipe = (
        ("control_rate_hz", control_rate_hz),
        ("time_limit", time_limit),
        *sorted(controller_kwargs.items()),
    )
    return env
