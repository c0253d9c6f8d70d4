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
    r.add_argument(
        "--dataset",
        type=Path,
        help="learn from this dataset folder (docs/dataset.md) instead of the teacher",
    )
    r.set_defaults(handler=cmd_run)

    w = sub.add_parser(
        "sweep",
        help="run a spec over several seeds and tabulate both learners",
        description="Run SPEC for each seed (no videos) and write sweep.md / sweep.json: "
        "grouping ARI, tasks recovered, framing, selection and reproduction success for the "
        "default and the paper learner on the same demonstrations.",
    )
    w.add_argument("spec", type=Path)
    w.add_argument("--seeds", default="0-9", help="e.g. 0-9 or 0,3,5 (default 0-9)")
    w.add_argument("--out", type=Path, help="output folder (default renders/<name>_sweep/)")
    w.add_argument("--force", action="store_true")
    w.set_defaults(handler=cmd_sweep)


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
    if args.dataset is not None:
        from gavagai.teacher.dataset import load_dataset

        load_dataset(args.dataset)  # validate before anything is made
    report = run_experiment(
        spec, out, video=not args.no_video, show_progress=not args.quiet, dataset=args.dataset
    )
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


def _seeds(text: str) -> list[int]:
    from gavagai.errors import InputError

    try:
        out = []
        for part in text.split(","):
            if "-" in part:
                a, b = part.split("-")
                out.extend(range(int(a), int(b) + 1))
            else:
                out.append(int(part))
        return out
    except ValueError:
        raise InputError(None, "--seeds", f"expected e.g. 0-9 or 0,3,5, got {text!r}") from None


def cmd_sweep(args: argparse.Namespace) -> int:
    import json

    from gavagai.cli import write_text_atomic
    from gavagai.errors import InputError
    from gavagai.evaluation.report import sweep_markdown, sweep_row
    from gavagai.experiment import run_experiment
    from gavagai.teacher.spec import load_spec

    spec = load_spec(args.spec)
    seeds = _seeds(args.seeds)
    out = args.out or Path("renders") / f"{spec.name}_sweep"
    if out.exists() and any(out.iterdir()) and not args.force:
        raise InputError(
            out, None, "output folder exists and is not empty; pass --force to replace it"
        )
    rows = []
    for seed in seeds:
        s = dataclasses.replace(spec, seed=seed)
        report = run_experiment(s, out / f"seed_{seed}", video=False, show_progress=False)
        rows.append(sweep_row(report))
        print(json.dumps(rows[-1]), flush=True)
    write_text_atomic(out / "sweep.json", json.dumps(rows, indent=1))
    write_text_atomic(out / "sweep.md", sweep_markdown(spec.name, rows))
    print(f"wrote {out}/sweep.md")
    return 0
