"""Figures and videos drawn by worker processes: the same files as a serial run."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from gavagai import parallel
from gavagai.errors import InputError
from gavagai.evaluation import figures as F
from tests.test_cli_run import GOOD

ROOT = Path(__file__).resolve().parents[1]


def _runs():
    th = np.linspace(0, 2 * np.pi, 60)
    return [
        {
            "task": task,
            "hand": np.c_[np.cos(th), np.sin(th)] * (0.5 + 0.1 * i),
            "object0": np.array([0.5, 1.0]),
            "object_final": np.array([0.5, 1.0 + 0.1 * i]),
            "start": np.array([0.0, -1.4]),
            "selected": f"group {i}",
            "framing": "robot",
            "success": i % 2 == 0,
        }
        for i, task in enumerate(["a", "b", "a"])
    ]


def _draw(folder: Path) -> list[Path]:
    rng = np.random.default_rng(0)
    return [
        F.speech_projection(folder / "s.png", rng.normal(size=(8, 3)), list("aabbccdd"), dpi=40),
        F.reproductions(folder / "r.png", _runs(), task_order=["a", "b"], dpi=40),
    ]


def test_figures_drawn_by_workers_are_the_serial_bytes(tmp_path):
    serial = _draw(tmp_path / "serial")
    with parallel.Pool(2) as pool, pool.deferring():
        deferred = _draw(tmp_path / "pool")
        assert pool._pool is not None  # really in worker processes
    assert [p.name for p in deferred] == [p.name for p in serial]
    for a, b in zip(serial, deferred, strict=True):
        assert a.read_bytes() == b.read_bytes(), a.name


def test_a_workers_error_is_raised_when_the_block_ends(tmp_path):
    with pytest.raises(ValueError, match="PNG"), parallel.Pool(2) as pool, pool.deferring():
        F.speech_projection(tmp_path / "s.jpg", np.zeros((2, 3)), ["a", "b"])  # queued
    assert not list(tmp_path.iterdir())


@parallel.deferrable
def _slow(path: Path, seconds: float) -> Path:
    time.sleep(seconds)
    Path(path).write_text("late")
    return Path(path)


def test_an_interrupt_in_the_block_terminates_the_workers(tmp_path):
    with pytest.raises(KeyboardInterrupt), parallel.Pool(2) as pool, pool.deferring():
        for i in range(4):
            _slow(tmp_path / f"{i}.txt", 60.0)
        workers = list(pool._pool._pool)
        assert workers and all(w.is_alive() for w in workers)
        raise KeyboardInterrupt  # what a SIGINT or SIGTERM raises in a run
    assert not any(w.is_alive() for w in workers)
    assert not list(tmp_path.iterdir())


def test_one_worker_draws_in_this_process_at_once(tmp_path, monkeypatch):
    monkeypatch.setenv("GAVAGAI_WORKERS", "1")
    with parallel.Pool() as pool, pool.deferring():
        assert pool._pool is None
        path = F.speech_projection(tmp_path / "s.png", np.zeros((2, 3)), ["a", "b"], dpi=30)
        assert path.exists()  # drawn before the block ends


@pytest.mark.parametrize("raw", ["0", "-2", "two"])
def test_a_bad_worker_count_is_refused(monkeypatch, raw):
    monkeypatch.setenv("GAVAGAI_WORKERS", raw)
    with pytest.raises(InputError) as err:
        parallel.worker_count()
    assert err.value.field == "GAVAGAI_WORKERS"


def test_gavagai_run_refuses_a_bad_worker_count_before_any_work(tmp_path):
    spec = tmp_path / "tiny.toml"
    spec.write_text(GOOD)
    env = {**os.environ, "GAVAGAI_WORKERS": "0"}
    cmd = [sys.executable, "-m", "gavagai.cli", "run", str(spec), "--out", str(tmp_path / "o")]
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    assert proc.returncode == 2 and "GAVAGAI_WORKERS" in proc.stderr, proc.stderr
    assert not (tmp_path / "o").exists()


def _run(spec: Path, out: Path, workers: str) -> dict:
    env = {**os.environ, "GAVAGAI_WORKERS": workers}
    cmd = [sys.executable, "-m", "gavagai.cli", "run", str(spec), "--out", str(out), "--quiet"]
    subprocess.run(cmd, cwd=ROOT, env=env, check=True)
    report = json.loads((out / "report.json").read_text())
    report.pop("timing_s")
    return report


@pytest.mark.slow
def test_a_run_is_the_same_whatever_the_number_of_workers(tmp_path):
    spec = tmp_path / "tiny.toml"
    spec.write_text(GOOD)
    one, two = _run(spec, tmp_path / "one", "1"), _run(spec, tmp_path / "two", "2")
    assert one == two
    for sub in ("figures", "videos"):
        names = sorted(p.name for p in (tmp_path / "one" / sub).iterdir())
        assert names and names == sorted(p.name for p in (tmp_path / "two" / sub).iterdir())
        for name in names:
            a, b = (tmp_path / w / sub / name for w in ("one", "two"))
            assert a.read_bytes() == b.read_bytes(), name


# ------------------------------------------------- work shared between processes
def _square_and_pid(chunk: list) -> list:
    time.sleep(0.05 * len(chunk))  # long enough that the pool takes its share
    return [(x * x, os.getpid()) for x in chunk]


@pytest.mark.parametrize("n_items", [2, 7, 30])
def test_map_chunks_gives_the_serial_list_and_uses_the_workers(n_items):
    parallel._lazy_pool(1).ready.wait(120)  # the pool is up: it takes chunks too
    before = parallel.CHUNKS["workers"]
    out = parallel.map_chunks(_square_and_pid, (), list(range(n_items)), workers=2)
    assert [y for y, _ in out] == [x * x for x in range(n_items)]
    assert parallel.CHUNKS["workers"] > before
    assert {pid for _, pid in out} - {os.getpid()}  # some items came from a worker


def _fail_on_three(chunk: list) -> list:
    if 3 in chunk:
        raise ValueError("three")
    return chunk


def test_map_chunks_raises_an_error_from_either_side():
    for _ in range(3):  # whichever process gets the item
        with pytest.raises(ValueError, match="three"):
            parallel.map_chunks(_fail_on_three, (), list(range(8)), workers=2)
    assert parallel.map_chunks(_fail_on_three, (), [0, 1, 2], workers=2) == [0, 1, 2]


def _same_runs(a, b) -> None:
    for x, y in zip(a, b, strict=True):
        for name, value in vars(x).items():
            if isinstance(value, np.ndarray):
                np.testing.assert_array_equal(value, getattr(y, name), err_msg=name)
            else:
                assert value == getattr(y, name), name


def test_replays_and_reproductions_in_workers_are_the_serial_runs(
    exp1_spec, exp1_episodes, exp1_speech_episode
):
    """Kinesthetic replays and closed-loop reproductions (policies sent by value,
    framings by name) give the bytes of a serial loop on the caller's environment."""
    from gavagai.body.batch import Replay, run_all
    from gavagai.experiment import learn, make_env
    from gavagai.reproduction.reproduce import reproduction

    demos, tests = exp1_episodes
    result = learn(exp1_spec, demos, tests, "default", exp1_speech_episode, None)
    jobs = [Replay(ep.path_t, ep.path_xy, ep.object, ep.object_contact) for ep in demos[::3]]
    jobs += [
        reproduction(result.learner, int(g), ep.start, ep.object)
        for ep, g in zip(tests[::3], result.selected[::3], strict=True)
    ]
    assert {j.policy.framing.name for j in jobs[-7:]} >= {"robot", "object"}
    env = make_env(exp1_spec)
    serial = run_all(jobs, env, workers=1)
    parallel._lazy_pool(1).ready.wait(120)
    before = parallel.CHUNKS["workers"]
    _same_runs(serial, run_all(jobs, env, workers=2))
    assert parallel.CHUNKS["workers"] > before


def test_a_policy_in_a_framing_registered_at_run_time_runs_here(exp1_episodes):
    """Its framing cannot travel by name: the job runs in this process, unchanged."""
    import pickle

    from gavagai.body.batch import Drive, _travels
    from gavagai.learning.policy import PolicyRecipe
    from gavagai.perception import framings

    demos, _ = exp1_episodes
    hand = [d.perceived.hand for d in demos[:3]]
    vel = [d.perceived.velocity for d in demos[:3]]
    policy, _ = PolicyRecipe().build(hand, vel, "robot", [1.0] * 3)
    copy = pickle.loads(pickle.dumps(policy))
    x = np.array([0.3, -0.2])
    np.testing.assert_array_equal(copy.velocity(x, x, x), policy.velocity(x, x, x))
    assert policy.portable and _travels([Drive(policy, x, x, 1.0, False)])
    framings.register_framing("shifted", origin=lambda o, s: o + 1.0, complexity=1.0, doc="t")
    try:
        local, _ = PolicyRecipe().build(hand, vel, "shifted", [1.0] * 3)
        assert not local.portable and not _travels([Drive(local, x, x, 1.0, False)])
    finally:
        framings.FRAMINGS.remove("shifted")
