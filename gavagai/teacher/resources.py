"""How long and how big a run of a spec is, before it starts: caps and estimates.

A spec the loader accepts must run in bounded memory, so the loader refuses what
would not (``laps = 1e6`` reached 7.6 GB, a 4096x4096 video 14 GB, ``fps =
100000`` 9 GB before this check). The estimates use the costs measured on this
project's 2-core machine (``benchmarks/bench_spec_costs.py``; numbers in
``docs/spec.md``, "Resource bounds"):

- the teacher's path: about 80 kB of memory per second of movement; the body's
  replay of it: 345 kB (tracking log and joint angles at 500 Hz, kept for the
  tracking report);
- a video: frames are streamed to the encoder (:func:`gavagai.body.render.write_video`),
  so its memory does not grow with its length: about 160 MB + 34 bytes per pixel of
  a frame in the rendering process and 60 MB + 210 bytes per pixel in the encoder
  (ffmpeg's x264, on 2 cores), measured at 640x480 and 1920x1080
  (``benchmarks/bench_pipeline.py --video-memory``); 28 ms + 0.33 us per pixel to
  render a frame.
  Each worker process (:mod:`gavagai.parallel`) makes one video at a time, and a
  run uses no more workers than :data:`MAX_VIDEO_BYTES` holds videos.
"""

from __future__ import annotations

import math

from gavagai.errors import InputError

__all__ = [
    "MAX_BODY_SECONDS",
    "MAX_DEMO_SECONDS",
    "MAX_LAPS",
    "MAX_VIDEO_BYTES",
    "MAX_VIDEO_FPS",
    "MAX_VIDEO_SIDE",
    "check_resources",
    "check_video_memory",
    "demo_seconds",
    "estimate_run_seconds",
    "video_bytes",
    "video_workers",
]

#: Laps of a closed figure: 20 laps of the default circle are a 60 s demonstration.
MAX_LAPS = 20.0
#: Longest estimated demonstration (s): 5 minutes of drawing, 100 MB of body logs.
MAX_DEMO_SECONDS = 300.0
#: Simulated seconds of movement in a run (every demonstration's replay and both
#: learners' reproductions): 7200 s keeps the body's logs near 2.5 GB (345 kB/s).
MAX_BODY_SECONDS = 7200.0
#: Video frame sides (pixels) and rate: full-HD and 60 frames per second.
MAX_VIDEO_SIDE = 1920
MAX_VIDEO_FPS = 60
#: Memory of the videos being made at once (one per worker process): 2 GiB.
MAX_VIDEO_BYTES = 2 * 1024**3

_BODY_BYTES_PER_S = 345e3
# One video while it is made, renderer and encoder together (640x480: 171 + 122 MB,
# 1920x1080: 231 + 489 MB, any length; before frames were streamed, 2.3 x 3 bytes
# per pixel of every frame on top).
_VIDEO_FIXED_BYTES = 220e6
_VIDEO_BYTES_PER_PIXEL = 245.0
_RAMPS_S = 1.5  # the start and stop ramps, at most 0.75 s each
# Wall time per estimated second (demo_seconds) and per episode, from exp1 seed 0
# (20 demonstrations, 20 tests, 291 estimated seconds of each) with the numba
# controller, this 2-core machine otherwise quiet (report.json timing_s):
# `gavagai run experiments/exp1.toml --no-video`: teacher and replay 1.95 s,
# perception and learning 2.1 s, reproduction 3.5 + 1.9 s, figures 12.2 s (40
# episodes), 21.7 s in all; with videos (480x480, 20 fps, about 5,800 frames)
# figures and videos 158 s, so 25 ms a frame at 480x480, split between a fixed and
# a per-pixel part as render_frames measured it (47 ms at 240x240, 104 ms at 480x480
# under load). Similarity of one pair, both learners: about 1.8e-4 s at N = 1000
# (benchmarks/bench_scale.py: 36 s + 92 s of similarity, 47 s + 5 s of grouping).
_REPLAY_WALL_PER_S = 0.0067
_LEARN_FIXED_S = 2.0
_LEARN_PER_PAIR_S = 1.8e-4
_REPRO_WALL_PER_S = 0.0092
_FIGURES_PER_EPISODE_S = 0.31
_FRAME_WALL_S = 0.0068
_PIXEL_WALL_S = 8.0e-8


def demo_seconds(task) -> float:
    """An upper estimate of one demonstration's duration (s).

    Path length (the kind's :meth:`~gavagai.teacher.kinds.Response.path_length`)
    over the slowest mean speed the teacher draws (0.8 x ``speed``), slower still
    where the turns force it (centripetal acceleration <= 6 units/s^2) or the kind's
    timing does (:meth:`~gavagai.teacher.kinds.Response.max_mean_speed`), plus the
    start and stop ramps.
    """
    r = task.response
    length, turn = r.path_length(task)  # the kind's upper estimate
    v = min(0.8 * r.speed, math.sqrt(6.0 * turn), r.max_mean_speed(length))
    return length / v + _RAMPS_S


def _body_seconds(spec) -> tuple[float, float]:
    longest = max(demo_seconds(t) for t in spec.tasks)
    demos = sum(spec.demos_per_task * demo_seconds(t) for t in spec.tasks)
    tests = 2 * sum(spec.tests_per_task * demo_seconds(t) for t in spec.tasks)  # two learners
    return longest, demos + tests


def estimate_run_seconds(spec, video: bool) -> float:
    """Estimated wall time (s) of ``gavagai run`` on ``spec``, from measured stage costs.

    For a warning at the start of long runs; the constants are this machine's
    (2 cores, shared), so read it as an order of magnitude.
    """
    n = spec.demos_per_task * len(spec.tasks)
    demos = sum(spec.demos_per_task * demo_seconds(t) for t in spec.tasks)
    tests = sum(spec.tests_per_task * demo_seconds(t) for t in spec.tasks)
    total = demos * _REPLAY_WALL_PER_S + _LEARN_FIXED_S + _LEARN_PER_PAIR_S * n * n
    total += 2 * tests * _REPRO_WALL_PER_S
    total += (n + spec.tests_per_task * len(spec.tasks)) * _FIGURES_PER_EPISODE_S
    if video:
        per_frame = _FRAME_WALL_S + _PIXEL_WALL_S * spec.video.width * spec.video.height
        total += tests * spec.video.fps * per_frame
    return float(total)


def check_resources(spec, source) -> None:
    """Refuse a spec whose run would not fit the documented caps, with the estimate.

    Raises
    ------
    InputError
        Naming the field (``tasks[2].response.laps``, ``video.fps``,
        ``demos_per_task``, ...) and the estimate that broke the cap.
    """
    for i, task in enumerate(spec.tasks):
        laps = getattr(task.response, "laps", None)
        if laps is not None and laps > MAX_LAPS:
            raise InputError(
                source, f"tasks[{i}].response.laps", f"must be <= {MAX_LAPS:g}, got {laps:g}"
            )
        d = demo_seconds(task)
        if d > MAX_DEMO_SECONDS:
            raise InputError(
                source,
                f"tasks[{i}].response",
                f"a demonstration would last about {d:.0f} s; at most {MAX_DEMO_SECONDS:g} s "
                "(a larger speed or a smaller figure shortens it)",
            )
    body = _body_seconds(spec)[1]
    if body > MAX_BODY_SECONDS:
        raise InputError(
            source,
            "demos_per_task" if spec.demos_per_task >= spec.tests_per_task else "tests_per_task",
            f"the run would simulate about {body:.0f} s of movement "
            f"({body * _BODY_BYTES_PER_S / 1e9:.1f} GB of body logs); at most "
            f"{MAX_BODY_SECONDS:g} s: fewer demonstrations or tests per task",
        )
    video = spec.video
    for key in ("width", "height"):
        if getattr(video, key) > MAX_VIDEO_SIDE:
            raise InputError(
                source, f"video.{key}", f"must be <= {MAX_VIDEO_SIDE}, got {getattr(video, key)}"
            )
    if video.fps > MAX_VIDEO_FPS:
        raise InputError(source, "video.fps", f"must be <= {MAX_VIDEO_FPS}, got {video.fps}")


def video_bytes(width: int, height: int) -> float:
    """Estimated memory (bytes) of one video while it is made, whatever its length."""
    return _VIDEO_FIXED_BYTES + _VIDEO_BYTES_PER_PIXEL * width * height


def video_workers(video) -> int:
    """How many videos of ``video``'s frame size fit :data:`MAX_VIDEO_BYTES` at once
    (at least one): the most worker processes that may make videos together."""
    return max(1, int(MAX_VIDEO_BYTES // video_bytes(video.width, video.height)))


def check_video_memory(spec) -> None:
    """Refuse to make videos when one alone would exceed :data:`MAX_VIDEO_BYTES`.

    Called by ``gavagai run`` when it makes videos (a spec may still run with
    ``--no-video``). Frames are streamed to the encoder, so a video's length does
    not count, only its frame size: within the size caps one video always fits
    (about 1.1 GB at 1920x1920); a run makes at most :func:`video_workers` at once.
    """
    video = spec.video
    need = video_bytes(video.width, video.height)
    if need > MAX_VIDEO_BYTES:
        raise InputError(
            spec.source,
            "video",
            f"a video of {video.width}x{video.height} would need about {need / 1024**3:.1f} "
            f"GiB while it is made; at most {MAX_VIDEO_BYTES / 1024**3:g} GiB: a smaller size",
        )
