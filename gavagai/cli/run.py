"""``gavagai run SPEC``: an experiment end to end."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from gavagai.cli import command, flags

#: Where outputs go by default: ``renders/<spec name>/``.
RENDERS = Path("renders")


def register(sub) -> None:
    r = command(
        sub,
        "run",
        cmd_run,
        help="run an experiment spec end to end",
        description="Teacher, body, perception, both learners, reproductions, report, figures "
        "and videos for one experiment spec (see docs/spec.md).",
    )
    r.add_argument("spec", type=Path, help="experiment spec (TOML)")
    r.add_argument("--seed", type=int, help="override the spec's seed (an integer >= 0)")
    r.add_argument("--out", type=Path, help="output folder (default renders/<name>/)")
    r.add_argument("--no-video", action="store_true", help="skip the reproduction videos")
    r.add_argument(
        "--force",
        action="store_true",
        help="replace an existing output folder (only one that gavagai wrote)",
    )
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument(
        "--learner",
        action="append",
        metavar="NAME",
        help="a learner to run (repeatable; the first gets the videos). Default: the "
        "spec's learner, then every other registered one (default, paper)",
    )
    r.add_argument(
        "--dataset",
        type=Path,
        help="learn from this dataset folder (docs/dataset.md) instead of the teacher",
    )


def load_run_spec(path: Path, seed: int | None):
    """The spec with the ``--seed`` override applied and checked."""
    from gavagai.teacher.spec import load_spec

    spec = load_spec(path)
    if seed is not None:
        # TOML integers stop at 2**63 - 1: the flag takes what a spec can say.
        flags.finite(seed, "--seed", lo=0, hi=2**63 - 1)
        spec = dataclasses.replace(spec, seed=int(seed))
    return spec


def cmd_run(args: argparse.Namespace) -> int:
    from gavagai.experiment import run_experiment
    from gavagai.io import check_output_folder

    spec = load_run_spec(args.spec, args.seed)
    out = args.out or RENDERS / spec.name
    check_output_folder(out, force=args.force, uses=[args.spec, args.dataset])
    from gavagai.parallel import worker_count

    worker_count()  # GAVAGAI_WORKERS checked before any work
    if not args.no_video:
        from gavagai.body.render import check_rendering
        from gavagai.teacher.resources import check_video_memory

        check_video_memory(spec)
        check_rendering()
    if args.dataset is not None:
        from gavagai.teacher.dataset import load_dataset

        load_dataset(args.dataset)  # validate before anything is made
    _check_learners(args.learner)
    _warn_if_long(spec, video=not args.no_video)
    report = run_experiment(
        spec,
        out,
        learners=args.learner,
        video=not args.no_video,
        show_progress=not args.quiet,
        dataset=args.dataset,
    )
    _print_summary(spec, report)
    print(
        f"wrote {out}/report.md, report.json, figures/" + (", videos/" if not args.no_video else "")
    )
    return 0


#: Runs estimated longer than this (s) are announced with the estimate at the start.
LONG_RUN_S = 600.0


def _warn_if_long(spec, video: bool) -> None:
    from gavagai.teacher.resources import estimate_run_seconds

    est = estimate_run_seconds(spec, video)
    if est > LONG_RUN_S:
        print(
            f"gavagai: {spec.name} will take about {est / 60:.0f} min here (an estimate); "
            "progress below, Ctrl-C stops it cleanly",
            file=sys.stderr,
            flush=True,
        )


def _check_learners(names: list[str] | None) -> None:
    from gavagai.errors import InputError
    from gavagai.learning.presets import LEARNERS

    for n in names or ():
        if n not in LEARNERS:
            raise InputError(None, "--learner", f"unknown learner {n!r}; known: {sorted(LEARNERS)}")


def _pct(x) -> str:
    return "-" if x is None else f"{100 * x:.0f}%"


def _print_summary(spec, report: dict) -> None:
    for name, sec in report["learners"].items():
        g, r = sec["grouping"], sec["reproduction"]
        print(
            f"{spec.name} (seed {spec.seed}, {name} learner): {g['n_groups']} groups, "
            f"{g['tasks_recovered']}/{g['n_tasks']} tasks recovered (ARI {g['ari']:.3f}), "
            f"framings {_pct(sec['framing_accuracy'])}, selection "
            f"{_pct(sec['selection_accuracy'])}, reproduction {r['n_success']}/{r['n']}"
        )
    sys.stdout.flush()
