"""Nothing outside the output folder is touched, and nothing of the user's is lost.

Each refusal happens before any work: exit 2, one line naming the folder and the
flag or field, the user's files intact.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from gavagai import io
from gavagai.cli import main
from gavagai.errors import InputError
from tests.test_cli_run import GOOD

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def spec(tmp_path):
    path = tmp_path / "specs" / "tiny.toml"
    path.parent.mkdir()
    path.write_text(GOOD)
    return path


def _run(*argv) -> int:
    return main(["run", *map(str, argv), "--no-video", "--quiet"])


def _refused(capsys, *needles) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for n in needles:
        assert n in err, err
    return err


def test_out_holding_the_spec_is_refused_even_with_force(spec, capsys):
    assert _run(spec, "--out", spec.parent, "--force") == 2
    _refused(capsys, "--out", "holds")
    assert spec.read_text() == GOOD


def test_out_holding_the_dataset_is_refused(spec, tmp_path, capsys):
    data = tmp_path / "runs" / "dataset"
    data.mkdir(parents=True)
    assert _run(spec, "--out", tmp_path / "runs", "--force", "--dataset", data) == 2
    _refused(capsys, "holds")
    assert data.is_dir()


@pytest.mark.parametrize("where", [".", ".."])
def test_current_folder_and_its_parents_are_refused(spec, tmp_path, monkeypatch, capsys, where):
    (tmp_path / "work").mkdir()
    monkeypatch.chdir(tmp_path / "work")
    assert _run(spec, "--out", where, "--force") == 2
    _refused(capsys, "current folder")
    assert spec.exists()


def test_force_refuses_a_folder_gavagai_did_not_write(spec, tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("keep")
    assert _run(spec, "--out", out, "--force") == 2
    _refused(capsys, "not written by gavagai")
    assert (out / "thesis.tex").read_text() == "keep"


def test_force_refuses_a_gavagai_folder_holding_a_users_file(spec, tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.json").write_text("{}")
    io.write_marker(out, "run")
    (out / "notes.txt").write_text("mine")
    assert _run(spec, "--out", out, "--force") == 2
    _refused(capsys, "notes.txt")
    assert (out / "notes.txt").read_text() == "mine"


def test_force_refuses_a_users_file_however_deep(tmp_path):
    """A run's ``figures/`` or ``dataset/audio/`` hold the user's files as surely as
    the top level: the marker lists every path, and one it does not list is named."""
    out = tmp_path / "out"
    with io.work_folder(out, "run") as work:
        (work / "dataset" / "audio").mkdir(parents=True)
        (work / "dataset" / "audio" / "d000.wav").write_bytes(b"x")
        (work / "report.json").write_text("{}")
    assert io.read_marker(out)["files"] == [
        "dataset/",
        "dataset/audio/",
        "dataset/audio/d000.wav",
        "report.json",
    ]
    io.check_output_folder(out, force=True)  # all ours
    for mine in ("dataset/audio/my_recording.wav", "dataset/notes/"):
        path = out / mine
        path.mkdir() if mine.endswith("/") else path.write_text("mine")
        with pytest.raises(InputError, match=re.escape(mine.rstrip("/"))):
            io.check_output_folder(out, force=True)
        path.rmdir() if mine.endswith("/") else path.unlink()
    # A marker of an older gavagai (top-level entries only) vouches for nothing deeper.
    marker = io.read_marker(out)
    del marker["files"]
    (out / io.MARKER).write_text(json.dumps(marker))
    with pytest.raises(InputError, match="older gavagai"):
        io.check_output_folder(out, force=True)


def test_a_subfolder_with_its_own_marker_and_owned_summaries_are_ours(tmp_path):
    """A sweep: each run's folder is marked as it finishes, the sweep's marker after
    it (a kill between the two leaves a run the top marker does not list yet), so
    the sweep's marker owns its runs' folders and its summary files before they
    exist. A marked folder nobody above owns vouches for nothing: an earlier run a
    user moved in, or a copied marker, is theirs."""
    out = tmp_path / "sweep"
    out.mkdir()
    io.write_marker(out, "sweep", owns=("sweep.jsonl", "exp/base/seed_0/"))
    run = out / "exp" / "base" / "seed_0"
    with io.work_folder(run, "sweep-run") as work:
        (work / "report.json").write_text("{}")
    (out / "sweep.jsonl").write_text("{}\n")
    io.check_output_folder(out, force=True)
    (run / "notes.txt").write_text("mine")
    with pytest.raises(InputError, match=re.escape("exp/base/seed_0/notes.txt")):
        io.check_output_folder(out, force=True)
    (run / "notes.txt").unlink()
    with io.work_folder(out / "my_kept_results", "run") as work:  # a run the user keeps
        (work / "report.json").write_text("{}")
    with pytest.raises(InputError, match="my_kept_results"):
        io.check_output_folder(out, force=True)


@pytest.mark.parametrize("files", [None, 3, "report.json", [1], [["a"]]])
def test_a_damaged_marker_vouches_for_nothing(tmp_path, files):
    out = tmp_path / "out"
    with io.work_folder(out, "run") as work:
        (work / "report.json").write_text("{}")
    marker = io.read_marker(out)
    (out / io.MARKER).write_text(json.dumps({**marker, "files": files}))
    with pytest.raises(InputError, match=r"older gavagai|did not write"):
        io.check_output_folder(out, force=True)


def test_a_file_added_during_the_run_is_not_replaced(tmp_path):
    """Ownership is checked again when the finished run replaces the folder."""
    out = tmp_path / "out"
    with io.work_folder(out, "run") as work:
        (work / "report.json").write_text("{}")
    io.check_output_folder(out, force=True)  # at the start of the next run
    (out / "my_notes.txt").write_text("mine")  # while it works
    with pytest.raises(InputError, match=r"my_notes\.txt"), io.work_folder(out, "run") as work:
        (work / "report.json").write_text("{}")
    assert (out / "my_notes.txt").read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no work folder left


def test_out_naming_a_file_is_refused(spec, tmp_path, capsys):
    f = tmp_path / "report"
    f.write_text("x")
    assert _run(spec, "--out", f) == 2
    _refused(capsys, "not a folder")
    assert _run(spec, "--out", f / "sub") == 2
    _refused(capsys, "is a file")
    assert f.read_text() == "x"


@pytest.mark.parametrize("dangling", [False, True])
def test_out_that_is_a_symbolic_link_is_refused(spec, tmp_path, capsys, dangling):
    """The output folder is replaced whole: through a link, the user's link went
    (and a dangling one failed with a traceback after the whole run)."""
    target = tmp_path / ("nowhere/x" if dangling else "big")
    if not dangling:
        target.mkdir()
    link = tmp_path / "out"
    link.symlink_to(target)
    assert _run(spec, "--out", link) == 2
    _refused(capsys, "is a symbolic link")
    assert link.is_symlink() and (dangling or list(target.iterdir()) == [])
    sweep = main(["sweep", str(spec), "--seeds", "0", "--workers", "1", "--out", str(link)])
    assert sweep == 2 and link.is_symlink()
    _refused(capsys, "is a symbolic link")


@pytest.mark.parametrize("name", ["/tmp/evil", "../../evil", "a/b", ".hidden", "..", "a\\b"])
def test_spec_names_are_plain_names(spec, tmp_path, capsys, name):
    spec.write_text(GOOD.replace('name = "tiny"', f"name = {json.dumps(name)}"))
    assert main(["run", str(spec), "--no-video", "--quiet"]) == 2
    _refused(capsys, str(spec), "name", "plain name")


def test_bad_seed_flag_is_refused(spec, capsys):
    assert _run(spec, "--seed", "-1") == 2
    _refused(capsys, "--seed")


# --------------------------------------------------------------------------- io helpers
def test_atomic_files_get_the_umask_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        io.write_text_atomic(tmp_path / "a.json", "{}")
    finally:
        os.umask(old)
    assert (tmp_path / "a.json").stat().st_mode & 0o777 == 0o644
    assert [p.name for p in tmp_path.iterdir()] == ["a.json"]


def test_stale_work_folders_of_dead_processes_are_removed(tmp_path):
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        capture_output=True,
        text=True,
        check=True,
    )
    stale = tmp_path / f"{io.WORK_PREFIX}x.abc"
    stale.mkdir()
    (stale / ".gavagai-work.json").write_text(json.dumps({"pid": int(dead.stdout)}))
    live = tmp_path / f"{io.WORK_PREFIX}y.abc"
    live.mkdir()
    (live / ".gavagai-work.json").write_text(json.dumps({"pid": os.getpid()}))
    unknown = tmp_path / f"{io.WORK_PREFIX}z.abc"  # no info: not ours to judge
    unknown.mkdir()
    assert io.remove_stale_work(tmp_path) == [stale]
    assert live.exists() and unknown.exists()


def test_work_folder_is_removed_on_failure_and_swapped_in_on_success(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(RuntimeError), io.work_folder(out, "run") as work:
        (work / "half.json").write_text("{")
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []
    with io.work_folder(out, "run") as work:
        (work / "report.json").write_text("{}")
    assert sorted(p.name for p in out.iterdir()) == [io.MARKER, "report.json"]
    assert io.read_marker(out)["files"] == ["report.json"]
    assert list(tmp_path.iterdir()) == [out]


# --------------------------------------------------------------------------- interrupts
def _start(spec: Path, out: Path) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "gavagai.cli", "run", str(spec), "--out", str(out)]
    return subprocess.Popen(
        [*cmd, "--no-video", "--quiet"], cwd=ROOT, stderr=subprocess.PIPE, text=True
    )


def _wait_for_work(parent: Path, proc: subprocess.Popen, timeout: float = 120) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end and proc.poll() is None:
        if any(p.name.startswith(io.WORK_PREFIX) for p in parent.iterdir()):
            time.sleep(1.0)  # well into the run
            return
        time.sleep(0.05)
    raise AssertionError("the run never started its work folder")


def _debris(parent: Path) -> list[str]:
    return [p.name for p in parent.iterdir() if p.name.startswith(io.WORK_PREFIX)]


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupt_stops_the_run_and_leaves_nothing(spec, tmp_path, sig):
    out = tmp_path / "runs" / "out"
    out.parent.mkdir()
    proc = _start(spec, out)
    _wait_for_work(out.parent, proc)
    t0 = time.monotonic()
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert time.monotonic() - t0 < 10
    assert proc.returncode == 128 + sig, err
    assert "interrupted" in err and "Traceback" not in err
    assert list(out.parent.iterdir()) == []
    speech = [
        p
        for p in Path(os.environ.get("TMPDIR", "/tmp")).glob("gavagai-espeak-*")
        if p.stat().st_uid == os.getuid() and str(proc.pid) in p.name
    ]
    assert speech == []


@pytest.mark.slow
def test_sigkill_debris_is_cleaned_by_the_next_run(spec, tmp_path):
    out = tmp_path / "runs" / "out"
    out.parent.mkdir()
    proc = _start(spec, out)
    _wait_for_work(out.parent, proc)
    proc.kill()
    proc.communicate(timeout=60)
    assert _debris(out.parent) and not out.exists()
    assert _run(spec, "--out", out) == 0  # no --force needed
    assert _debris(out.parent) == []
    report = json.loads((out / "report.json").read_text())
    assert np.isfinite(report["learners"]["default"]["grouping"]["ari"])
    assert _run(spec, "--out", out, "--force") == 0  # ours: replaced


@pytest.mark.slow
def test_no_tests_is_a_run_that_learns_and_says_so(spec, tmp_path):
    """``tests_per_task = 0`` is documented: groups are learnt, nothing is reproduced."""
    spec.write_text(GOOD.replace("tests_per_task = 1", "tests_per_task = 0"))
    out = tmp_path / "out"
    assert _run(spec, "--out", out) == 0
    report = json.loads((out / "report.json").read_text())
    sec = report["learners"]["default"]
    assert sec["grouping"]["tasks_recovered"] == 2
    assert sec["selection_accuracy"] is None and sec["reproduction"]["n"] == 0
    assert "group selection | - |" in (out / "report.md").read_text()


def test_a_signal_during_speech_synthesis_is_not_swallowed(capfd):
    """eSpeak NG calls back into Python through ctypes, where an exception is printed
    and dropped: the interrupt must still stop the program after the C call, and
    print no traceback."""
    import threading

    from gavagai.teacher.speech import synthesize

    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    io.install_interrupt_handlers()
    text = "a long sentence for the synthesiser to say, " * 20
    try:
        timer = threading.Timer(0.2, os.kill, (os.getpid(), signal.SIGTERM))
        timer.start()
        with pytest.raises(io.Interrupted):
            end = time.monotonic() + 30
            while time.monotonic() < end:
                synthesize(text)
        timer.join()
    finally:
        for s, h in saved.items():
            signal.signal(s, h)
    assert "Traceback" not in capfd.readouterr().err
    synthesize("and after it, speech works again")  # the signal was consumed once


def test_a_signal_inside_a_ctypes_callback_is_delivered_after_it(capfd):
    """A C callback with no deferral around it (numba compiles through llvmlite's
    ctypes callbacks): Python prints and drops an exception raised there, and a
    Ctrl-C during a first run's compilation let the run finish with exit 0 (seen
    once in CI). The signal is sent again and stops the program after the call."""
    import ctypes
    import ctypes.util

    libc = ctypes.CDLL(ctypes.util.find_library("c"))
    compare = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p)
    calls = []

    def cmp(a, b):
        calls.append(1)
        if len(calls) == 1:
            os.kill(os.getpid(), signal.SIGINT)  # handled here, inside the callback
            sum(range(1000))  # a few bytecodes: the handler runs and raises in here
        return 0

    values = (ctypes.c_int * 64)(*range(64))
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    hook = sys.unraisablehook
    io.install_interrupt_handlers()
    try:
        with pytest.raises(io.Interrupted) as caught:
            libc.qsort(values, len(values), ctypes.sizeof(ctypes.c_int), compare(cmp))
            end = time.monotonic() + 10
            while time.monotonic() < end:  # Python code after the C call: delivered here
                pass
            raise AssertionError("the signal was swallowed")
        assert caught.value.signum == signal.SIGINT
    finally:
        for s, h in saved.items():
            signal.signal(s, h)
        sys.unraisablehook = hook
    assert len(calls) > 1  # the sort went on: the first raise was dropped by ctypes
    assert "Exception ignored" not in capfd.readouterr().err


@pytest.mark.parametrize(
    "argv",
    [["run", "x.toml", "--seed", "abc"], ["generate", "--seed", "1.5"], ["sweep"], []],
)
def test_a_bad_flag_is_one_line_and_exit_2(argv, capsys):
    """argparse's own refusals too: one line naming the flag, no usage block."""
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error:" in err and "--help" in err, err


def test_the_temporary_of_an_atomic_write_killed_midway_is_ours(tmp_path):
    """A sweep killed while rewriting its marker or summary leaves ``.<name>.<random>.part``
    beside it: the debris of a file gavagai owns, so resume and --force go on; any
    other hidden file is still the user's."""
    out = tmp_path / "sweep"
    out.mkdir()
    io.write_marker(out, "sweep", owns=("sweep.jsonl",))
    (out / f".{io.MARKER}.k3j_x9q2.part").write_text("{")
    (out / ".sweep.jsonl.ab12cd34.part").write_text("{")
    io.check_output_folder(out, force=True)
    (out / ".notes.ab12cd34.part").write_text("mine")
    with pytest.raises(InputError, match=r"\.notes"):
        io.check_output_folder(out, force=True)
