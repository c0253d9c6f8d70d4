"""The package installs from a wheel and works outside the checkout (the MJCF is package data)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import sysconfig
import tomllib
from pathlib import Path

import numpy as np
import pytest
from setuptools import find_packages

ROOT = Path(__file__).resolve().parents[1]


def test_package_list_matches_source_tree():
    listed = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    found = set(find_packages(str(ROOT), include=["gavagai", "gavagai.*"]))
    assert set(listed["packages"]) == found | {"gavagai.models"}
    assert listed["package-dir"] == {"gavagai.models": "models"}
    assert (ROOT / "models" / "planar_arm.xml").is_file()


def _run(cmd: list, cwd: Path) -> str:
    proc = subprocess.run(
        [str(c) for c in cmd], cwd=cwd, capture_output=True, text=True, check=False
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc.stdout


@pytest.mark.slow
def test_wheel_installs_into_fresh_venv_and_replays_from_elsewhere(tmp_path):
    # Build from a copy so that the checkout gets no build/ or egg-info debris.
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for name in ("gavagai", "models"):
        shutil.copytree(ROOT / name, src / name, ignore=ignore)
    wheels = tmp_path / "wheels"
    pip = [sys.executable, "-m", "pip"]
    _run([*pip, "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", wheels, src], tmp_path)
    (wheel,) = wheels.glob("gavagai-*.whl")

    # A fresh venv holding only the wheel; dependencies come from this venv's
    # site-packages through a .pth file (offline and fast).
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", venv], tmp_path)
    py = venv / "bin" / "python"
    _run([*pip, "--python", py, "install", "--no-deps", "--no-index", "-q", wheel], tmp_path)
    site = Path(
        _run(
            [py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], tmp_path
        ).strip()
    )
    (site / "shared_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    where = _run(
        [py, "-c", "import gavagai.body.physics as p; print(p.__file__); print(p.model_file())"],
        elsewhere,
    ).split()
    assert all(Path(w).is_relative_to(venv) for w in where), where

    # The studio's page and its files are package data: served from the wheel.
    serve = (
        "import urllib.request as u, threading, time, uvicorn;"
        "from gavagai.studio.app import make_app;"
        "s = uvicorn.Server(uvicorn.Config(make_app('lesson'), port=0, log_level='error'));"
        "threading.Thread(target=s.run, daemon=True).start();"
        "[time.sleep(0.1) for _ in range(600) if not s.started];"
        "port = s.servers[0].sockets[0].getsockname()[1];"
        "get = lambda p: u.urlopen(f'http://127.0.0.1:{port}{p}').read().decode();"
        "print('gavagai studio' in get('/'), 'pagePoint' in get('/static/studio.js'));"
        "s.should_exit = True"
    )
    assert _run([py, "-c", serve], elsewhere).split() == ["True", "True"]

    t = np.linspace(0, 2, 41)
    rows = "\n".join(f"{a},{0.4 * a},{-1.4 + 0.5 * a}" for a in t)
    (elsewhere / "path.csv").write_text("t,x,y\n" + rows + "\n")
    _run([venv / "bin" / "gavagai", "replay", "path.csv", "--report", "r.json"], elsewhere)
    run = json.loads((elsewhere / "r.json").read_text())["runs"]["path.csv"]
    assert run["duration_s"] == pytest.approx(2.0)
    assert run["position_rms_mm"] < 1.0
