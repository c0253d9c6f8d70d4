"""The same seed gives the same report and the same figure bytes, whatever PYTHONHASHSEED."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.test_cli_run import GOOD

ROOT = Path(__file__).resolve().parents[1]


def _run(spec: Path, out: Path, hashseed: str) -> dict:
    env = {**os.environ, "PYTHONHASHSEED": hashseed}
    cmd = [sys.executable, "-m", "gavagai.cli", "run", str(spec), "--out", str(out)]
    subprocess.run([*cmd, "--no-video", "--quiet"], cwd=ROOT, env=env, check=True)
    report = json.loads((out / "report.json").read_text())
    report.pop("timing_s")
    return report


@pytest.mark.slow
def test_same_seed_same_report_and_figures_under_any_hash_seed(tmp_path):
    spec = tmp_path / "tiny.toml"
    # Gestures too: their prototypes come from LASA shapes chosen by name.
    spec.write_text(GOOD.replace('speech = "point"', 'speech = "point"\ngesture = "Sshape"'))
    a = _run(spec, tmp_path / "a", "1")
    b = _run(spec, tmp_path / "b", "2")
    assert a == b
    figs = sorted(p.name for p in (tmp_path / "a" / "figures").iterdir())
    assert figs and figs == sorted(p.name for p in (tmp_path / "b" / "figures").iterdir())
    for name in figs:
        assert (tmp_path / "a" / "figures" / name).read_bytes() == (
            tmp_path / "b" / "figures" / name
        ).read_bytes(), name
