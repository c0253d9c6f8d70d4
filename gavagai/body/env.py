"""The body as a dm_env environment: action = desired hand velocity.

Follows dm_control's Physics/Task split: :class:`~gavagai.body.physics.Physics`
knows the model, :class:`HandVelocityTask` knows what an action and an
observation are. Units are paper units throughout.
"""

from __future__ import annotations

import collections

import numpy as np
from dm_control.rl import control
from dm_control.suite import base
from dm_env import specs

from gavagai.body.physics import Physics

#: Commands are clipped to this speed (paper units / s): about 3x the fastest
#: human demonstration, enough for any policy and safe for the controller.
MAX_SPEED = 5.0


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
        physics.command_velocity(np.clip(np.asarray(action, float), -MAX_SPEED, MAX_SPEED))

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
    """The arm environment with the policy running at ``control_rate_hz``."""
    physics = Physics.load(**controller_kwargs)
    n_sub = round(1.0 / (control_rate_hz * physics.model.opt.timestep))
    if n_sub < 1 or abs(n_sub * control_rate_hz * physics.model.opt.timestep - 1) > 1e-9:
        raise ValueError(
            f"control rate {control_rate_hz} Hz is not a whole divisor of the physics rate "
            f"{1 / physics.model.opt.timestep:.0f} Hz"
        )
    return ArmEnvironment(
        physics,
        HandVelocityTask(),
        time_limit=time_limit,
        n_sub_steps=n_sub,
    )
