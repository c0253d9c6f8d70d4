"""Command line: ``gavagai replay``, ``gavagai run`` and ``gavagai generate``.

User errors (bad files, bad specs, existing outputs) print one line naming the
file and field, exit with status 2, and leave no output behind.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

from gavagai.errors import InputError, OutOfReach, RenderingUnavailable

#: Where the hand sits out of the way when a path file gives no object position.
DEFAULT_OBJECT = (2.75, 2.75)


def _parser() -> argparse.ArgumentParser:
    from gavagai.teacher.pathfile import FORMAT_HELP

    p = argparse.ArgumentParser(prog="gavagai", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser(
        "replay",
        help="replay a hand path through the body (kinesthetic teaching)",
        description="Replay a hand path through the arm's controller and report how well it "
        "was tracked.\n\n" + FORMAT_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    r.add_argument("path", type=Path, help="hand path file (.csv or .npz)")
    r.add_argument("--video", type=Path, help="write an H.264 MP4 of the replay here")
    r.add_argument(
        "--report", type=Path, help="write the tracking report here (JSON; a .md beside it)"
    )
    r.add_argument(
        "--object",
        type=float,
        nargs=2,
        metavar=("X", "Y"),
        default=DEFAULT_OBJECT,
        help="object position in paper units (default: %(default)s, out of the way)",
    )
    r.add_argument("--rate", type=float, default=20.0, help="policy rate in Hz (default 20)")
    r.add_argument("--width", type=int, default=480)
    r.add_argument("--height", type=int, default=480)
    r.add_argument("--fps", type=int, default=25)
    r.add_argument("--force", action="store_true", help="overwrite existing output files")

    from gavagai import experiment_cli

    experiment_cli.add_run_parser(sub)

    g = sub.add_parser(
        "generate",
        help="print a random experiment spec (TOML) drawn from a seed",
        description="Draw a random experiment over the whole spec language (docs/spec.md, "
        '"Random experiments") and print it as TOML. Seeds 0-99 are for development, '
        "1000-1099 for reported results.",
    )
    g.add_argument("--seed", type=int, required=True, help="the same seed gives the same spec")
    g.add_argument("--tasks", default="3-10", help="number of tasks, N or MIN-MAX (default 3-10)")
    g.set_defaults(handler=cmd_generate)
    return p


def cmd_generate(args: argparse.Namespace) -> int:
    from gavagai.teacher.generate import random_spec_toml

    try:
        lo, _, hi = args.tasks.partition("-")
        tasks = (int(lo), int(hi or lo))
        if args.seed < 0:
            raise ValueError
        text = random_spec_toml(args.seed, tasks=tasks)
    except ValueError:
        raise InputError(
            None,
            "--tasks/--seed",
            f"expected a seed >= 0 and N or MIN-MAX within 1-10, got "
            f"--seed {args.seed} --tasks {args.tasks!r}",
        ) from None
    sys.stdout.write(text)
    return 0


def check_outputs(paths: list[Path | None], force: bool) -> None:
    """Refuse to overwrite a user's files unless asked to."""
    for path in paths:
        if path is not None and path.exists() and not force:
            raise InputError(path, None, "exists; pass --force to overwrite it")


def write_text_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def cmd_replay(args: argparse.Namespace) -> int:
    import numpy as np

    from gavagai.body.env import make_environment
    from gavagai.body.render import VideoSettings, render_frames, write_video
    from gavagai.body.run import replay
    from gavagai.evaluation.tracking import tracking_markdown, tracking_report
    from gavagai.teacher.pathfile import load_path

    md_path = args.report.with_suffix(".md") if args.report else None
    check_outputs([args.video, args.report, md_path], args.force)
    t, xy = load_path(args.path)
    env = make_environment(args.rate)
    for i, p in enumerate(xy):
        if not env.physics.reachable(p):
            raise InputError(
                args.path,
                f"sample {i + 1} (x, y)",
                f"point ({p[0]:g}, {p[1]:g}) is out of the arm's reach",
            )
    if not env.physics.reachable(np.asarray(args.object)):
        raise InputError(None, "--object", f"{tuple(args.object)} is off the table")
    run = replay(t, xy, np.asarray(args.object), env=env)
    report = tracking_report({args.path.name: run})
    frames = None
    if args.video:
        settings = VideoSettings(args.width, args.height, args.fps)
        frames = render_frames(run, settings, ghosts=[xy], title=f"replay {args.path.name}")
    # Everything computed: only now write, each file atomically.
    if frames is not None:
        write_video(frames, args.video, args.fps)
    if args.report:
        write_text_atomic(args.report, json.dumps(report, indent=2))
        write_text_atomic(md_path, "# Tracking report\n\n" + tracking_markdown(report))
    o = report["runs"][args.path.name]
    print(
        f"replayed {args.path} ({o['duration_s']:.2f} s): position error RMS "
        f"{o['position_rms_mm']:.4f} mm, max {o['position_max_mm']:.4f} mm after "
        f"{report['settle_s']} s; velocity error RMS {o['velocity_rms']:.4f} units/s"
    )
    for out in (args.video, args.report, md_path):
        if out:
            print(f"wrote {out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    try:
        args = _parser().parse_args(argv)
        handler = {"replay": cmd_replay}.get(args.command) or args.handler
        return handler(args)
    except (InputError, OutOfReach) as exc:
        print(f"gavagai: error: {exc}", file=sys.stderr)
        return 2
    except RenderingUnavailable as exc:
        print(f"gavagai: error: {exc}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
