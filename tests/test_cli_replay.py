"""`gavagai replay`: outputs on good input; exit 2, one line, no outputs on bad input."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from gavagai.cli import main


def write_csv(path, rows, header="t,x,y"):
    path.write_text(header + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")
    return path


@pytest.fixture
def good(tmp_path):
    t = np.linspace(0, 2, 41)
    return write_csv(tmp_path / "path.csv", np.c_[t, 0.4 * t, -1.4 + 0.5 * t])


def test_replay_writes_report_and_video(good, tmp_path, capsys):
    report, video = tmp_path / "out" / "r.json", tmp_path / "out" / "v.mp4"
    rc = main(
        [
            "replay",
            str(good),
            "--report",
            str(report),
            "--video",
            str(video),
            "--width",
            "96",
            "--height",
            "96",
            "--fps",
            "10",
        ]
    )
    assert rc == 0
    data = json.loads(report.read_text())
    run = data["runs"]["path.csv"]
    assert run["position_rms_mm"] < 1.0 and run["duration_s"] == pytest.approx(2.0)
    assert "pos RMS (mm)" in report.with_suffix(".md").read_text()
    assert video.stat().st_size > 1000
    assert "position error RMS" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("rows", "header", "field"),
    [
        ([[0, 0, -1.4], [1, float("nan"), -1.0]], "t,x,y", "sample 2 (x)"),
        ([[0, 0, -1.4]], "t,x,y", "samples"),
        ([[0, 0, -1.4], [1, 0, -1.3], [1, 0, -1.2]], "t,x,y", "sample 3 (t)"),
        ([[0, 0, -1.4], [1, 30.0, 30.0]], "t,x,y", "sample 2 (x, y)"),
        ([[0, 0, -1.4], [1, 0, -1.3]], "t,x", "header"),
        ([[0, 0, -1.4], [1, "abc", -1.3]], "t,x,y", "line 3 (x)"),
        ([[0, 0, -1.4], [1e300, 0, -1.3]], "t,x,y", "t: the path lasts 1e+300 s"),
        ([[0, 0, -1.4], [300.5, 0, -1.3]], "t,x,y", "at most 300 s"),
        ([[0, 0, -1.4], [1, 0, -1.3, 7]], "t,x,y", "line 3: 4 fields; the header names 3"),
    ],
)
def test_bad_path_exit_2_names_file_and_field(tmp_path, capsys, rows, header, field):
    bad = write_csv(tmp_path / "bad.csv", rows, header)
    report = tmp_path / "r.json"
    rc = main(["replay", str(bad), "--report", str(report), "--video", str(tmp_path / "v.mp4")])
    err = capsys.readouterr().err
    assert rc == 2
    assert str(bad) in err and field in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.csv"]


def test_missing_file_and_existing_output(tmp_path, good, capsys):
    assert main(["replay", str(tmp_path / "nope.csv")]) == 2
    assert "no such file" in capsys.readouterr().err
    report = tmp_path / "mine.json"
    report.write_text("user data")
    assert main(["replay", str(good), "--report", str(report)]) == 2
    assert "--force" in capsys.readouterr().err
    assert report.read_text() == "user data"


def test_bad_input_prints_no_traceback(tmp_path):
    bad = write_csv(tmp_path / "bad.csv", [[0, 0, -1.4]])
    proc = subprocess.run(
        [sys.executable, "-m", "gavagai.cli", "replay", str(bad)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().count("\n") == 0


def test_help_explains_format(capsys):
    with pytest.raises(SystemExit):
        main(["replay", "--help"])
    assert "t,x,y" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("flags", "field"),
    [
        (["--rate", "0"], "--rate"),
        (["--rate", "-5"], "--rate"),
        (["--rate", "nan"], "--rate"),
        (["--rate", "1001"], "--rate"),
        (["--fps", "0"], "--fps"),
        (["--fps", "100000"], "--fps"),
        (["--width", "0"], "--width"),
        (["--width", "481"], "--width"),
        (["--height", "100000"], "--height"),
        (["--report", "{tmp}/r.md"], "--report"),
        (["--report", "{tmp}"], "--report"),
        (["--video", "{tmp}/v.avi"], "--video"),
    ],
)
def test_bad_flags_exit_2_name_the_flag(tmp_path, good, capsys, flags, field):
    before = sorted(tmp_path.iterdir())
    argv = ["replay", str(good), *(f.format(tmp=tmp_path) for f in flags), "--force"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert field in err and err.count("\n") == 1, err
    assert sorted(tmp_path.iterdir()) == before


@pytest.mark.parametrize("rate", ["1", "30", "1000"])
def test_extreme_valid_rates_replay(tmp_path, good, capsys, rate):
    report = tmp_path / "r.json"
    assert main(["replay", str(good), "--rate", rate, "--report", str(report)]) == 0
    run = json.loads(report.read_text())["runs"]["path.csv"]
    assert np.isfinite(run["position_rms_mm"])


def test_a_folder_a_text_npz_and_complex_times_are_named(tmp_path, capsys):
    """A folder is no path file; numpy calls any non-zip file "pickled data" and drops
    complex parts with a warning: each is one line naming what it is."""
    (tmp_path / "adir").mkdir()
    (tmp_path / "garbage.npz").write_text("t,x,y\n0,0,-1.4\n")
    t = np.linspace(0, 1, 20)
    np.savez(tmp_path / "complex.npz", t=t + 1j, xy=np.c_[0 * t, -1.4 + 0.1 * t])
    for name, words in (
        ("adir", "is a folder"),
        ("garbage.npz", "not a zip archive"),
        ("complex.npz", "t: holds complex numbers"),
    ):
        assert main(["replay", str(tmp_path / name)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and words in err and "Warning" not in err, err


def test_an_output_that_is_a_symbolic_link_is_refused(good, tmp_path, capsys):
    """A dangling link as --video was replaced without --force."""
    video = tmp_path / "v.mp4"
    video.symlink_to(tmp_path / "elsewhere.mp4")
    assert main(["replay", str(good), "--video", str(video)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is a symbolic link" in err, err
    assert video.is_symlink() and not (tmp_path / "elsewhere.mp4").exists()


def test_the_empty_columns_a_spreadsheet_adds_are_read_past(good, tmp_path):
    lines = good.read_text().splitlines()  # rows "t,x,y," under the header "t,x,y"
    trailing = tmp_path / "t.csv"
    trailing.write_text("\n".join([lines[0]] + [line + ", " for line in lines[1:]]) + "\n")
    assert main(["replay", str(trailing), "--report", str(tmp_path / "r.json")]) == 0


def test_a_byte_order_mark_is_read_past(good, tmp_path, capsys):
    """Spreadsheets and Notepad begin UTF-8 files with a byte-order mark."""
    marked = tmp_path / "marked.csv"
    marked.write_bytes(b"\xef\xbb\xbf" + good.read_bytes())
    assert main(["replay", str(marked), "--report", str(tmp_path / "r.json")]) == 0
