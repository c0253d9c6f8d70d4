"""Reproduction: drive the body in closed loop with the selected group's policy.

At every policy step the hand's position (what the body reports) is seen in the
group's framing, ILO-GMR predicts the hand velocity there, and the velocity,
mapped back to the robot frame, is the command for the next period. The run
lasts the group's typical (median) demonstration duration, or, for the default
learner, that of the member whose start is nearest this one if it is longer
(``GroupPolicy.duration``), and the hand touches the object only if the group's
demonstrations moved it.
"""

from __future__ import annotations

import numpy as np

from gavagai.body.batch import Drive, run_one
from gavagai.body.env import ArmEnvironment
from gavagai.body.run import BodyRun
from gavagai.learning.learner import Learner


def reproduction(learner: Learner, group: int, start: np.ndarray, obj: np.ndarray) -> Drive:
    """What reproducing group ``group`` from ``start`` with the object at ``obj`` needs,
    by value (the group's policy, not the learner): a job for a worker process."""
    start, obj = np.asarray(start, float), np.asarray(obj, float)
    policy = learner.policies_[group]
    duration = policy.duration(start, obj, learner.durations_[group])
    return Drive(policy, start, obj, duration, learner.contact_[group])


def reproduce(
    learner: Learner,
    group: int,
    start: np.ndarray,
    obj: np.ndarray,
    env: ArmEnvironment,
) -> BodyRun:
    """Reproduce group ``group`` from hand start ``start`` with the object at ``obj``."""
    return run_one(reproduction(learner, group, start, obj), env)
