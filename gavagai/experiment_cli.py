"""``gavagai run SPEC``: an experiment end to end."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path


def add_run_parser(sub) -> None:
    r = sub.add_parser(
        "run",
        help="run an experiment spec end to end",
        description="Teacher, body, perception, both learners, reproductions, report, figures "
        "and videos for one experiment spec (see docs/spec.md).",
    )
    r.add_argument("spec", type=Path, help="experiment spec (TOML)")
    r.add_argument("--seed", type=int, help="override the spec's seed")
    r.add_argument("--out", type=Path, help="output folder (default renders/<name>/)")
    r.add_argument("--no-video", action="store_true", help="skip the reproduction videos")
    r.add_argument("--force", action="store_true", help="replace an existing output folder")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(handler=cmd_run)


def cmd_run(args: argparse.Namespace) -> int:
    from gavagai.errors import InputError
    from gavagai.experiment import run_experiment
    from gavagai.teacher.spec import load_spec

    spec = load_spec(args.spec)
    if args.seed is not None:
        spec = dataclasses.replace(spec, seed=args.seed)
    out = args.out or Path("renders") / spec.name
    if out.exists() and any(out.iterdir()) and not args.force:
        raise InputError(
            out, None, "output folder exists and is not empty; pass --force to replace it"
        )
    if not args.no_video:
        from gavagai.body.render import check_rendering

        check_rendering()
    report = run_experiment(spec, out, video=not args.no_video, show_progress=not args.quiet)
    g = report["grouping"]
    p = report["paper"] if report["learner"] == "default" else report["default"]
    print(
        f"{spec.name} (seed {spec.seed}, {report['learner']} learner): "
        f"{g['n_groups']} groups, {g['tasks_recovered']}/{g['n_tasks']} tasks recovered "
        f"(ARI {g['ari']:.3f}), framings {100 * report['framing_accuracy']:.0f}%, selection "
        f"{100 * report['selection_accuracy']:.0f}%, reproduction "
        f"{report['reproduction']['n_success']}/{report['reproduction']['n']}"
    )
    pg = p["grouping"]
    print(
        f"  other learner on the same demonstrations: {pg['tasks_recovered']}/{pg['n_tasks']} "
        f"tasks (ARI {pg['ari']:.3f}), selection {100 * p['selection_accuracy']:.0f}%"
    )
    print(
        f"wrote {out}/report.md, report.json, figures/" + (", videos/" if not args.no_video else "")
    )
    return 0
