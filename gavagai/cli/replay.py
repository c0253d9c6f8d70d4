"""``gavagai replay PATH``: kinesthetic replay of a hand path, its tracking report and video."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from gavagai.cli import command, flags
from gavagai.errors import InputError

#: Where the hand sits out of the way when a path file gives no object position.
DEFAULT_OBJECT = (2.75, 2.75)


def register(sub) -> None:
    from gavagai.teacher.pathfile import FORMAT_HELP

    r = command(
        sub,
        "replay",
        cmd_replay,
        help="replay a hand path through the body (kinesthetic teaching)",
        description="Replay a hand path through the arm's controller and report how well it "
        "was tracked.\n\n" + FORMAT_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    r.add_argument("path", type=Path, help="hand path file (.csv or .npz)")
    r.add_argument("--video", type=Path, help="write an H.264 MP4 of the replay here (.mp4)")
    r.add_argument(
        "--report", type=Path, help="write the tracking report here (.json; a .md beside it)"
    )
    r.add_argument(
        "--object",
        type=float,
        nargs=2,
        metavar=("X", "Y"),
        default=DEFAULT_OBJECT,
        help="object position in paper units (default: %(default)s, out of the way)",
    )
    r.add_argument(
        "--rate", type=float, default=20.0, help="policy rate in Hz, 1-1000 (default 20)"
    )
    lo, hi = flags.VIDEO_SIZE
    r.add_argument("--width", type=int, default=480, help=f"even, {lo}-{hi} (default 480)")
    r.add_argument("--height", type=int, default=480, help=f"even, {lo}-{hi} (default 480)")
    r.add_argument("--fps", type=int, default=25, help=f"{flags.VIDEO_FPS} (default 25)")
    r.add_argument("--force", action="store_true", help="overwrite existing output files")


def _check_flags(args) -> Path | None:
    flags.video_settings(args.width, args.height, args.fps)
    md_path = args.report.with_suffix(".md") if args.report else None
    flags.output_file(args.video, "--video", ".mp4", args.force)
    flags.output_file(args.report, "--report", ".json", args.force)
    flags.output_file(md_path, "--report", ".md", args.force)
    return md_path


def _check_reach(env, path: Path, xy, obj) -> None:
    import numpy as np

    bad = np.flatnonzero(~env.physics.reachable_mask(xy))
    if len(bad):
        i = int(bad[0])
        raise InputError(
            path,
            f"sample {i + 1} (x, y)",
            f"point ({xy[i, 0]:g}, {xy[i, 1]:g}) is out of the arm's reach"
            + (f" ({len(bad)} samples are)" if len(bad) > 1 else ""),
        )
    if not env.physics.reachable(np.asarray(obj)):
        raise InputError(None, "--object", f"{tuple(obj)} is off the table")


def cmd_replay(args: argparse.Namespace) -> int:
    from gavagai.body.env import make_environment
    from gavagai.body.render import VideoSettings, iter_frames, write_video
    from gavagai.body.run import replay
    from gavagai.evaluation.tracking import tracking_markdown, tracking_report
    from gavagai.io import write_text_atomic
    from gavagai.teacher.pathfile import load_path

    md_path = _check_flags(args)
    t, xy = load_path(args.path)
    env = make_environment(flags.control_rate(args.rate))
    _check_reach(env, args.path, xy, args.object)
    run = replay(t, xy, args.object, env=env)
    report = tracking_report({args.path.name: run})
    frames = None
    if args.video:
        settings = VideoSettings(args.width, args.height, args.fps)
        frames = iter_frames(run, settings, ghosts=[xy], title=f"replay {args.path.name}")
    # Everything computed (frames are rendered as the video is encoded): only now
    # write, each file atomically.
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
