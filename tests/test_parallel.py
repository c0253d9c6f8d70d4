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
