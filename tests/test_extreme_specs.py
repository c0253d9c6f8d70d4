"""Valid-but-extreme specs: the cheap half of issue 8's matrix.

``benchmarks/bench_extremes.py`` runs every case of the matrix end to end and
measures its memory; here, the refusals go through ``gavagai run`` itself (exit 2,
one line naming the file and the field, nothing written), and every case the
benchmark expects to run is checked to be accepted, so that the benchmark keeps
measuring runs rather than refusals.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

from gavagai.cli import main

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location(
    "bench_extremes", ROOT / "benchmarks" / "bench_extremes.py"
)
bench = importlib.util.module_from_spec(_spec)
sys.modules.setdefault("bench_extremes", bench)  # dataclasses look their module up
_spec.loader.exec_module(bench)

CASES = bench.fixed_cases()
REFUSED = [c for c in CASES if c.expect == "refused"]
ACCEPTED = [c for c in CASES if c.expect == "ok"]

#: The field each refusal must name.
FIELDS = {
    "voice_unknown": "tasks[0].speech.voice",
    "laps_over_cap": "tasks[0].response.laps",
    "speed_over_max": "tasks[0].response.speed",
    "lasa_rotation_361": "tasks[3].response.rotation",
    "video_over_side": "video.width",
    "video_over_fps": "video.fps",
    "far_object_box": "defaults.object",
    "far_reach_target": "tasks[5].response.target",
    "far_circle_centre": "tasks[0].response.center",
    "huge_radius": "tasks[0].response.radius",
}


def test_every_refusal_names_its_field():
    assert sorted(FIELDS) == sorted(c.name for c in REFUSED)


@pytest.mark.parametrize("case", REFUSED, ids=[c.name for c in REFUSED])
def test_refused_in_one_line_before_any_work(case, tmp_path, capsys):
    spec = tmp_path / "spec.toml"
    spec.write_text(case.text)
    out = tmp_path / "out"
    argv = ["run", str(spec), "--out", str(out), "--quiet"]
    assert main(argv + ([] if case.video else ["--no-video"])) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith(f"gavagai: error: {spec}: {FIELDS[case.name]}: "), err
    assert not out.exists() and list(tmp_path.iterdir()) == [spec]


@pytest.mark.parametrize("case", ACCEPTED, ids=[c.name for c in ACCEPTED])
def test_the_extremes_the_benchmark_runs_are_accepted(case):
    assert bench._loads(case.text, video=case.video)
