"""Many runs of the body at once, spread over worker processes (:mod:`gavagai.parallel`).

A run of the body is a function of its inputs alone (the path or the policy, the
context, the environment's recipe): every episode starts from ``mj_resetData``,
so a worker's own environment gives the bytes the caller's would (compared in
tests/test_parallel.py). A worker keeps one environment per recipe. Jobs that
cannot travel (a policy in a framing registered at run time) run in this process.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from gavagai.body.env import ArmEnvironment, make_environment
from gavagai.body.run import BodyRun, closed_loop, replay
from gavagai.parallel import map_chunks

_ENVS: dict[tuple, ArmEnvironment] = {}


@dataclass(frozen=True)
class Replay:
    """A kinesthetic replay (:func:`gavagai.body.run.replay`): the teacher's path."""

    times: np.ndarray
    positions: np.ndarray
    obj: np.ndarray
    object_contact: bool


@dataclass(frozen=True)
class Drive:
    """A closed-loop run of ``policy.command(hand, obj, start, period)`` (a reproduction):
    the hand velocity to hold for one control period."""

    policy: Any
    start: np.ndarray
    obj: np.ndarray
    duration: float
    object_contact: bool


def run_one(job: Replay | Drive, env: ArmEnvironment) -> BodyRun:
    """One job on ``env``."""
    if isinstance(job, Replay):
        return replay(job.times, job.positions, job.obj, env=env, object_contact=job.object_contact)
    policy, obj, start = job.policy, job.obj, job.start
    period = env.control_timestep()

    def act(obs: dict) -> np.ndarray:
        return policy.command(obs["hand_position"], obj, start, period)

    return closed_loop(act, start, obj, job.duration, env=env, object_contact=job.object_contact)


def _run_chunk(recipe: tuple, jobs: list) -> list[BodyRun]:
    """Jobs in a worker, on its environment for ``recipe``."""
    env = _ENVS.get(recipe)
    if env is None:
        env = _ENVS[recipe] = make_environment(**dict(recipe))
    return [run_one(job, env) for job in jobs]


def _travels(jobs: list) -> bool:
    """Whether every job can be rebuilt in another process (see :class:`Drive`)."""
    policies = {id(j.policy): j.policy for j in jobs if isinstance(j, Drive)}
    return all(getattr(p, "portable", False) for p in policies.values())


def run_all(jobs: list[Replay | Drive], env: ArmEnvironment, workers: int | None = None) -> list:
    """Every job's :class:`BodyRun`, in order: the runs a serial loop on ``env`` gives.

    Serial, on ``env`` itself, with one worker, for an environment without a
    recipe, or when a job cannot travel.
    """
    recipe = getattr(env, "recipe", None)
    if recipe is None or not _travels(jobs):
        workers = 1
    if workers == 1 or len(jobs) < 2:
        return [run_one(job, env) for job in jobs]
    return map_chunks(_run_chunk, (recipe,), list(jobs), workers)


def warm() -> None:
    """Load the compiled loop and the controller from numba's cache (0.4 s a
    process, measured): done once in the workers' forkserver, which every worker
    is forked from (:data:`gavagai.parallel.PRELOAD`)."""
    env = make_environment(20.0)
    replay(np.array([0.0, 0.05]), np.array([[0.0, -1.4], [0.01, -1.4]]), [2.75, 2.75], env=env)
