"""Shared fixtures: experiment 1 run once per session (used by the end-to-end tests)."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def exp1_spec():
    from gavagai.teacher.spec import load_spec

    return load_spec("experiments/exp1.toml")


@pytest.fixture(scope="session")
def exp1_episodes(exp1_spec):
    """Experiment 1's demonstrations (replayed through the body) and tests, seed 0."""
    from gavagai.experiment import make_env, perceive_demonstrations
    from gavagai.teacher.demos import make_episodes

    demos, tests = make_episodes(exp1_spec)
    perceive_demonstrations(demos, make_env(exp1_spec))
    return demos, tests


@pytest.fixture(scope="session")
def exp1_speech_episode(exp1_spec):
    from gavagai.teacher.demos import speech_episode

    return speech_episode(exp1_spec)


@pytest.fixture(scope="session")
def exp1_run(exp1_spec, tmp_path_factory):
    """The whole of `gavagai run experiments/exp1.toml --no-video`, seed 0."""
    from gavagai.experiment import run_experiment

    out = tmp_path_factory.mktemp("exp1") / "exp1"
    report = run_experiment(exp1_spec, out, video=False, show_progress=False)
    return out, report
