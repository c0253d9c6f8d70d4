"""`gavagai sweep`: refusals before any run; Ray and serial give the same reports;
a sweep killed at any moment resumes with every run there exactly once."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gavagai.cli import main
from gavagai.evaluation.sweep_report import interval
from tests.test_cli_run import GOOD

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def spec(tmp_path_factory):
    path = tmp_path_factory.mktemp("specs") / "tiny.toml"
    path.write_text(GOOD)
    return path


def _refused(capsys, needle):
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and needle in err, err


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--seeds", "5-3"], "--seeds"),
        (["--seeds", "a-b"], "--seeds"),
        (["--seeds", "1,1"], "--seeds"),
        (["--seeds", "0-999999999"], "--seeds"),
        (["--set", "max_gap=0.3"], "--set"),
        (["--set", "learner.max_gap"], "--set"),
        (["--set", "learner.colour=3"], "learner.default.colour: not a parameter"),
        # The paper's learner has no ridge: a parameter is refused, never ignored.
        (["--set", "learner.paper.reg=0.1"], "learner.paper.reg: not a parameter"),
        (["--set", "learner.reg=-1"], "reg must be >= 0"),
        (["--set", "learner.max_gap=0"], "max_gap must be > 0"),
        (["--set", "learner.max_gap=true"], "learner.default.max_gap: expected a number"),
        (["--set", "learner.max_gap=abc"], "learner.default.max_gap: expected a number"),
        (["--set", "learner.cohesion=2.0"], "cohesion: must be None or a ratio"),
        (["--set", "learner.cohesion_min_part=1"], "cohesion_min_part: must be"),
        (["--set", "learner.track_separation=-4"], "track_separation: must be"),
        (["--set", "learner.nobody.reg=3"], "learner.nobody"),
        (["--set", "spec.colour=red"], "--set: spec.colour: unknown key"),
        (["--set", "spec.video={width=64,height=64,fps=0}"], "--set: spec.video.fps: must be >= 1"),
        (["--set", "spec.demos_per_task=1,4"], "demos_per_task"),
        (["--workers", "0"], "--workers"),
        (["--address", "127.0.0.1:1"], "--address"),
        # one run asked for twice, or a setting that would be ignored
        (["--set", "learner.max_gap=0.3,0.30,3e-1"], "the value 0.3 is given twice"),
        (["--set", "learner.max_gap=1,1.0"], "given twice"),
        (["--set", "learner.max_gap=0.3", "--set", "learner.default.max_gap=0.5"], "set twice"),
        (["--set", "spec.video={width=64}", "--set", "spec.video.width=32"], "set twice"),
        (["--set", "spec.seed=5"], "spec.seed: a sweep's seeds are --seeds"),
        (
            ["--set", "learner.max_gap=" + ",".join(f"0.{i:04d}1" for i in range(1001))],
            "1001 settings",
        ),
    ],
)
def test_refused_before_any_run(spec, tmp_path, capsys, argv, needle):
    out = tmp_path / "sw"
    assert main(["sweep", str(spec), "--seeds", "0", *argv, "--out", str(out)]) == 2
    _refused(capsys, needle)
    assert not out.exists()


def test_two_specs_of_one_name_are_refused(spec, tmp_path, capsys):
    """A copied spec (its name unchanged) or one file twice: their runs would share
    a folder, and one result was silently lost."""
    copy = tmp_path / "copy.toml"
    copy.write_text(spec.read_text())
    for other in (copy, spec):
        out = tmp_path / "sw"
        assert main(["sweep", str(spec), str(other), "--seeds", "0", "--out", str(out)]) == 2
        _refused(capsys, "their runs would share one folder")
        assert not out.exists()


def test_unknown_spec_is_refused(tmp_path, capsys):
    assert main(["sweep", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "sw")]) == 2
    _refused(capsys, "nope.toml")


def test_interval_is_scipys_percentile_bootstrap():
    from scipy.stats import bootstrap

    v = [0.5, 0.7, 0.9, 1.0, 0.8, 0.6]
    ref = bootstrap(
        (v,),
        lambda x: sum(x) / len(x),
        vectorized=False,
        n_resamples=2000,
        method="percentile",
        random_state=0,
    ).confidence_interval
    c = interval(v)
    assert c["mean"] == pytest.approx(0.75)
    assert c["lo"] == pytest.approx(ref.low, abs=1e-12) and c["hi"] == pytest.approx(
        ref.high, abs=1e-12
    )
    assert interval([1.0, 1.0])["lo"] == 1.0 and interval([None])["mean"] is None


def _reports(out: Path) -> dict:
    found = {}
    for p in sorted(out.rglob("report.json")):
        r = json.loads(p.read_text())
        r.pop("timing_s")
        found[str(p.relative_to(out).parent)] = r
    return found


def _sweep(spec, out, *extra) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "gavagai.cli", "sweep", str(spec), "--seeds", "0-2"]
    return subprocess.Popen(
        [*cmd, "--set", "learner.reg=0.05", "--out", str(out), "--quiet", *extra],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


@pytest.fixture(scope="module")
def serial(spec, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial") / "sw"
    proc = _sweep(spec, out, "--workers", "1")
    _, err = proc.communicate(timeout=1200)
    assert proc.returncode == 0, err
    return out


@pytest.mark.slow
def test_serial_sweep_writes_every_run_and_the_summary(serial):
    reports = _reports(serial)
    assert [k.rsplit("/", 1)[1] for k in reports] == ["seed_0", "seed_1", "seed_2"]
    assert all(k.startswith("tiny/learner.reg-0.05+") for k in reports)
    lines = [json.loads(x) for x in (serial / "sweep.jsonl").read_text().splitlines()]
    assert [x["seed"] for x in lines] == [0, 1, 2] and {x["status"] for x in lines} == {"ok"}
    md = (serial / "sweep.md").read_text()
    assert "Paired differences" in md and "default-paper" in md
    assert all(
        (serial / "plots" / f"{m}.png").stat().st_size > 5000 for m in ("ari", "selection_accuracy")
    )


@pytest.mark.slow
def test_another_grid_into_a_sweep_folder_is_refused(spec, serial, capsys):
    """Resuming is the same command again: other seeds or settings into a finished
    sweep would replace its summary with theirs and mix their runs in."""
    before = {p: p.read_bytes() for p in serial.rglob("*") if p.is_file()}
    for seeds, reg in (("0-3", "0.05"), ("0-2", "0.1")):
        argv = ["sweep", str(spec), "--seeds", seeds, "--set", f"learner.reg={reg}"]
        assert main([*argv, "--out", str(serial), "--quiet"]) == 2
        _refused(capsys, "resuming needs the same command")
    assert {p: p.read_bytes() for p in serial.rglob("*") if p.is_file()} == before


@pytest.mark.slow
def test_ray_with_two_workers_gives_identical_reports(spec, serial, tmp_path):
    out = tmp_path / "sw"
    proc = _sweep(spec, out, "--workers", "2")
    _, err = proc.communicate(timeout=1200)
    assert proc.returncode == 0, err
    assert _reports(out) == _reports(serial)


@pytest.mark.slow
def test_sigkill_then_resume_gives_each_run_once(spec, serial, tmp_path):
    out = tmp_path / "sw"
    proc = _sweep(spec, out, "--workers", "1")
    end = time.monotonic() + 600
    while len(list(out.rglob("report.json"))) < 1 and time.monotonic() < end:
        time.sleep(0.1)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=60)
    assert 1 <= len(list(out.rglob("report.json"))) < 3
    assert not (out / "sweep.md").exists()
    proc = _sweep(spec, out, "--workers", "1")
    _, err = proc.communicate(timeout=1200)
    assert proc.returncode == 0, err
    assert _reports(out) == _reports(serial)
    lines = [json.loads(x) for x in (out / "sweep.jsonl").read_text().splitlines()]
    assert sorted(x["key"] for x in lines) == sorted({x["key"] for x in lines})  # once each
    assert len(lines) == 3 and not list(out.rglob(".gavagai-work.*"))


@pytest.mark.slow
def test_sigterm_stops_a_ray_sweep_with_one_line(spec, tmp_path):
    """Ray's core worker installs its own SIGTERM handler (it printed "*** SIGTERM
    received ..." and no line of ours); the sweep puts ours back after joining Ray.

    Eight runs, so that the signal lands while runs are in flight: with three, the
    last could finish within the second below and the signal land inside
    ``ray.shutdown()``, whose C-level reset to the default action no handler of
    ours can cover (exit -15; ``gavagai.sweep.disconnect_ray``)."""
    out = tmp_path / "sw"
    proc = _sweep(spec, out, "--workers", "2", "--seeds", "0-7")
    end = time.monotonic() + 600
    while not list(out.rglob("seed_*")) and time.monotonic() < end:
        time.sleep(0.1)  # runs are under way (Ray is up)
    time.sleep(1.0)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert err.strip().splitlines() == ["gavagai: interrupted (SIGTERM); partial output removed"], (
        err
    )
    assert not (out / "sweep.md").exists() and not list(out.rglob(".gavagai-work.*"))


_AFTER_SHUTDOWN = """
import os, signal, sys, time
from gavagai import sweep
from gavagai.io import Interrupted, install_interrupt_handlers
install_interrupt_handlers()
sweep.connect_ray(None, 1)
sweep.disconnect_ray()
try:
    os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(1.0)  # the handler runs here; the default action would have killed us
except Interrupted:
    sys.exit(0)
sys.exit(1)
"""


@pytest.mark.slow
def test_a_sigterm_after_ray_has_shut_down_still_raises_ours():
    """ray.shutdown() resets SIGTERM to the default action below Python: a signal
    during a sweep's last writes killed it silently (-15) until the handlers were
    put back after it."""
    root = Path(__file__).resolve().parents[1]
    proc = subprocess.run(
        [sys.executable, "-c", _AFTER_SHUTDOWN], cwd=root, capture_output=True, timeout=300
    )
    assert proc.returncode == 0, (proc.returncode, proc.stderr.decode()[-2000:])


def test_set_values_split_at_commas_outside_lists_tables_and_strings():
    from gavagai.sweep import parse_setting

    assert parse_setting("spec.video={width=64,height=64}") == (
        "spec.video",
        [{"width": 64, "height": 64}],
    )
    assert parse_setting("spec.x=[1,[2,3]], 4") == ("spec.x", [[1, [2, 3]], 4])
    assert parse_setting('spec.s="a,b",c') == ("spec.s", ["a,b", "c"])
    # an apostrophe inside a bare word quotes nothing (two words, not one)
    assert parse_setting("spec.defaults.speech=l'eau,d'accord") == (
        "spec.defaults.speech",
        ["l'eau", "d'accord"],
    )


def test_each_setting_runs_under_its_own_spec_name(spec, tmp_path):
    """--set spec.name names each setting's runs (every job once had the last name);
    a byte-order mark before the spec is read past."""
    from gavagai.sweep import expand

    marked = tmp_path / "marked.toml"
    marked.write_bytes(b"\xef\xbb\xbf" + spec.read_bytes())
    jobs = expand([marked], [0], ["spec.name=one,two"])
    assert [j.key.split("/")[0] for j in jobs] == ["one", "two"]
    assert [j.spec_name for j in expand([marked], [0], [])] == ["tiny"]
