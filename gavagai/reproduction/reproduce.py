"""Reproduction: drive the body in closed loop with the selected group's policy.

At every policy step the hand's position (what the body reports) is seen in the
group's framing, ILO-GMR predicts the hand velocity there, and the velocity,
mapped back to the robot frame, is the command for the next period. The run
lasts the group's typical (median) demonstration duration, and the hand touches
the object only if the group's demonstrations moved it.
"""

from __future__ import annotations

import numpy as np

from gavagai.body.env import ArmEnvironment
from gavagai.body.run import BodyRun, closed_loop
from gavagai.learning.learner import Learner


def reproduce(
    learner: Learner,
    group: int,
    start: np.ndarray,
    obj: np.ndarray,
    env: ArmEnvironment,
) -> BodyRun:
    """Reproduce group ``group`` from hand start ``start`` with the object at ``obj``."""
    policy = learner.policies_[group]
    obj0, start0 = np.asarray(obj, float), np.asarray(start, float)

    def act(obs: dict) -> np.ndarray:
        return policy.velocity(obs["hand_position"], obj0, start0)

    return closed_loop(
        act,
        start0,
        obj0,
        learner.durations_[group],
        env=env,
        object_contact=learner.contact_[group],
    )
