"""``gavagai sweep SPEC --seeds 0-9``: both learners over many seeds, resumable.

Each seed's run is written atomically into ``seed_<n>/`` as soon as it ends, so a
sweep that is interrupted loses at most the run in progress: the same command
again (or with ``--resume``, the same) skips the seeds already done.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
from pathlib import Path

from gavagai.cli import command
from gavagai.errors import InputError

#: The most seeds one sweep may name (a typo like 0-1000000 is refused, not started).
MAX_SEEDS = 100_000


def register(sub) -> None:
    w = command(
        sub,
        "sweep",
        cmd_sweep,
        help="run a spec over several seeds and tabulate both learners",
        description="Run SPEC for each seed (no videos) and write sweep.md / sweep.json: "
        "grouping ARI, tasks recovered, framing, selection and reproduction success for the "
        "default and the paper learner on the same demonstrations. Rerunning the same "
        "command resumes an interrupted sweep.",
    )
    w.add_argument("spec", type=Path)
    w.add_argument("--seeds", default="0-9", help="e.g. 0-9 or 0,3,5 or 0-4,10 (default 0-9)")
    w.add_argument("--out", type=Path, help="output folder (default renders/<name>_sweep/)")
    w.add_argument("--resume", action="store_true", help="resume (the default when possible)")
    w.add_argument(
        "--force", action="store_true", help="start over, replacing a sweep gavagai wrote"
    )


def parse_seeds(text: str) -> list[int]:
    """``0-9``, ``0,3,5`` or ``0-4,10``: distinct non-negative seeds in the order given."""
    out: list[int] = []
    for part in text.split(","):
        a, sep, b = part.strip().partition("-")
        if not (a.isdigit() and (not sep or b.isdigit())):
            raise InputError(None, "--seeds", f"expected e.g. 0-9 or 0,3,5, got {text!r}")
        lo, hi = int(a), int(b) if sep else int(a)
        if hi < lo:
            raise InputError(None, "--seeds", f"range {part.strip()!r} runs backwards")
        if hi - lo + 1 + len(out) > MAX_SEEDS:
            raise InputError(None, "--seeds", f"more than {MAX_SEEDS} seeds")
        out.extend(range(lo, hi + 1))
    if len(set(out)) != len(out):
        raise InputError(None, "--seeds", f"names a seed twice: {text!r}")
    return out


def _identity(spec_path: Path) -> str:
    return hashlib.sha256(Path(spec_path).read_bytes()).hexdigest()


def _prepare(out: Path, spec_path: Path, force: bool) -> None:
    """Resume a sweep of the same spec; refuse anything else unless forced (and ours)."""
    from gavagai.io import check_output_folder, read_marker, remove_stale_work, write_marker

    marker = read_marker(out) if out.is_dir() else None
    ident = _identity(spec_path)
    if marker and marker.get("command") == "sweep" and marker.get("spec") == ident and not force:
        remove_stale_work(out)  # the run a killed sweep was in the middle of
        check_output_folder(out, force=True, uses=[spec_path])  # ours, nothing foreign
        return
    check_output_folder(out, force=force, uses=[spec_path])
    if out.exists():
        _remove_ours(out)
    out.mkdir(parents=True)
    write_marker(out, "sweep", spec=ident)


def _remove_ours(out: Path) -> None:
    import shutil

    from gavagai.io import make_work_folder

    trash = make_work_folder(out)
    out.rename(trash / "replaced")
    shutil.rmtree(trash, ignore_errors=True)


def _done(folder: Path) -> dict | None:
    from gavagai.io import read_marker

    if read_marker(folder) is None:
        return None
    try:
        return json.loads((folder / "report.json").read_text())
    except (OSError, ValueError):
        return None


def cmd_sweep(args: argparse.Namespace) -> int:
    from gavagai.cli.run import RENDERS
    from gavagai.evaluation.report import sweep_markdown, sweep_row
    from gavagai.experiment import run_experiment
    from gavagai.io import write_marker, write_text_atomic
    from gavagai.teacher.spec import load_spec

    spec = load_spec(args.spec)
    seeds = parse_seeds(args.seeds)
    out = args.out or RENDERS / f"{spec.name}_sweep"
    _prepare(out, args.spec, args.force)
    rows = []
    for seed in seeds:
        folder = out / f"seed_{seed}"
        report = _done(folder)
        if report is None:
            report = run_experiment(
                dataclasses.replace(spec, seed=seed), folder, video=False, show_progress=False
            )
        rows.append(sweep_row(report))
        print(json.dumps(rows[-1]), flush=True)
        write_marker(out, "sweep", spec=_identity(args.spec))
    write_text_atomic(out / "sweep.json", json.dumps(rows, indent=1))
    write_text_atomic(out / "sweep.md", sweep_markdown(spec.name, rows))
    write_marker(out, "sweep", spec=_identity(args.spec))
    print(f"wrote {out}/sweep.md")
    return 0
