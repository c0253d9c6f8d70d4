"""Valid-but-extreme specs, run end to end: each completes or is refused cleanly, in < 3 GiB.

Issue 8's matrix. A spec with every response kind (``KINDS``) is changed one field at
a time to the ends of its documented range (``docs/spec.md``) or of what the loader
accepts where the range is open (the largest radius the reach check lets through,
the slowest speed the 300 s demonstration cap lets through, the most demonstrations
the 7200 s body cap lets through: found by bisection on ``load_spec``), plus the
issue's own cases (the largest seed, an unknown voice, far-out figures, videos at
the size and rate caps). Each case runs as ``gavagai run`` in a subprocess, and
this prints one JSON line per case:

- ``rc``, ``wall_s``, ``stderr_lines``, ``traceback`` (in stderr), ``last_line``;
- ``peak_rss_gib``: the largest resident set of any one process of the run (the
  kernel's ``ru_maxrss`` from ``wait4``: Python and its ffmpeg child);
- ``peak_tree_gib``: the largest sum of resident sets over the run's process tree,
  sampled every 0.1 s from ``/proc`` (Python and ffmpeg at the same time);
- from ``report.json`` when there is one: MuJoCo warnings (replays and
  reproductions), body failures, tasks recovered and reproductions per learner;
  with videos, their number and the longest one's frame count;
- ``clean``: the expected outcome (``ok``: exit 0, no traceback, no MuJoCo warning;
  ``refused``: exit 2, one line, no traceback, no output folder) and peak < 3 GiB.

Run: ``python benchmarks/bench_extremes.py [--only SUBSTRING ...] [--skip-heavy]
[--list] > extremes.jsonl``; ``--table extremes.jsonl ...`` prints those lines as the
Markdown table of ``docs/results.md``. The heavy cases (runs at the body-time and
video-memory caps) take several minutes each on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LIMIT_GIB = 3.0

#: Every response kind, each with its own trigger; two demonstrations and one test
#: per task (the smallest valid run), small videos.
KINDS = """\
name = "kinds"
seed = 1
framings = ["robot", "object", "start", "start-origin"]
demos_per_task = 2
tests_per_task = 1
control_rate_hz = 20
video = { width = 160, height = 160, fps = 10 }

[defaults]
object = { x = [-1.0, 1.0], y = [0.5, 1.5] }
start = { x = [-0.25, 0.25], y = [-1.0, -0.75] }

[[tasks]]
name = "circle"
speech = "flower"
response = { kind = "circle", center = "object", radius = 0.5, laps = 1, speed = 1.0 }
framing = "object"

[[tasks]]
name = "square"
speech = "point"
response = { kind = "square", side = 0.5, corner = "bottom-left", at = "object", laps = 1 }
framing = "object"

[[tasks]]
name = "triangle"
speech = "triangle"
response = { kind = "triangle", side = 0.8, corner = "center", at = [-1.0, 0.0], laps = 1 }
framing = "robot"

[[tasks]]
name = "stroke"
gesture = "WShape"
response = { kind = "lasa", shape = "LShape", size = 1.0, rotation = 0.0 }
framing = "start"

[[tasks]]
name = "push"
gesture = "PShape"
response = { kind = "push", distance = 1.0 }
framing = "object"

[[tasks]]
name = "reach"
start = { center = [0.0, 0.0], radius = [2.0, 2.6], angle = [-60.0, 240.0] }
response = { kind = "reach", target = "origin" }
framing = "start-origin"
"""


@dataclass
class Case:
    name: str
    text: str
    expect: str  # "ok" or "refused"
    video: bool = False
    heavy: bool = False
    note: str = ""
    args: list[str] = field(default_factory=list)


def sub(text: str, *pairs: tuple[str, str]) -> str:
    """``text`` with each ``old`` replaced once by ``new`` (each must be there)."""
    for old, new in pairs:
        assert old in text, old
        text = text.replace(old, new, 1)
    return text


def _loads(text: str, video: bool = False) -> bool:
    """Whether ``gavagai run`` accepts the spec (with ``video``: its videos too)."""
    from gavagai.errors import InputError
    from gavagai.teacher.resources import check_video_memory
    from gavagai.teacher.spec import load_spec

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "spec.toml"
        path.write_text(text)
        try:
            spec = load_spec(path)
            if video:
                check_video_memory(spec)
        except InputError:
            return False
    return True


def edge(
    make: Callable[[float], str],
    ok: float,
    bad: float,
    integer: bool = False,
    video: bool = False,
) -> float:
    """The value nearest ``bad`` that is still accepted (bisection from ``ok``)."""
    assert _loads(make(ok), video) and not _loads(make(bad), video), (ok, bad)
    for _ in range(40):
        mid = (ok + bad) // 2 if integer else (ok + bad) / 2
        if mid in (ok, bad):
            break
        ok, bad = (mid, bad) if _loads(make(mid), video) else (ok, mid)
        if not integer and abs(bad - ok) <= 1e-3 * abs(ok):
            break
    return ok


CIRCLE = "radius = 0.5, laps = 1, speed = 1.0 }"
SMALL, DEFAULT = "width = 160, height = 160, fps = 10", "width = 480, height = 480, fps = 20"


def fixed_cases() -> list[Case]:
    """Fields at their documented bounds (and just past them), and the issue's cases."""
    k, circle, small, default = KINDS, CIRCLE, SMALL, DEFAULT
    return [
        Case("base", k, "ok"),
        Case("seed_max", sub(k, ("seed = 1", "seed = 9223372036854775807")), "ok"),
        Case("seed_0", sub(k, ("seed = 1", "seed = 0")), "ok"),
        Case("control_rate_1", sub(k, ("control_rate_hz = 20", "control_rate_hz = 1")), "ok"),
        Case("control_rate_1000", sub(k, ("control_rate_hz = 20", "control_rate_hz = 1000")), "ok"),
        Case("tests_0", sub(k, ("tests_per_task = 1", "tests_per_task = 0")), "ok"),
        Case(
            "voice_unknown",
            sub(k, ('speech = "flower"', 'speech = { text = "flower", voice = "klingon" }')),
            "refused",
        ),
        Case(
            "voice_variant",
            sub(k, ('speech = "flower"', 'speech = { text = "fleur", voice = "fr+m3" }')),
            "ok",
        ),
        Case("laps_min", sub(k, (circle, "radius = 0.5, laps = 0.01, speed = 1.0 }")), "ok"),
        Case("laps_cap", sub(k, (circle, "radius = 0.5, laps = 20, speed = 1.0 }")), "ok"),
        Case(
            "laps_cap_video_480",
            sub(k, (circle, "radius = 0.5, laps = 20, speed = 1.0 }"), (small, default)),
            "ok",
            video=True,
            heavy=True,
            note="accepted since frames stream to the encoder (the 2 GiB cap was on frames held)",
        ),
        Case(
            "laps_over_cap", sub(k, (circle, "radius = 0.5, laps = 20.5, speed = 1.0 }")), "refused"
        ),
        Case("speed_max", sub(k, (circle, "radius = 0.5, laps = 1, speed = 1.5 }")), "ok"),
        Case(
            "speed_over_max", sub(k, (circle, "radius = 0.5, laps = 1, speed = 1.6 }")), "refused"
        ),
        Case("radius_tiny", sub(k, (circle, "radius = 0.001, laps = 1, speed = 1.0 }")), "ok"),
        Case(
            "sides_tiny",
            sub(k, ("side = 0.5,", "side = 0.001,"), ("side = 0.8,", "side = 0.001,")),
            "ok",
        ),
        Case(
            "lasa_tiny",
            sub(k, ("size = 1.0, rotation = 0.0", "size = 0.001, rotation = 0.0")),
            "ok",
        ),
        Case("lasa_rotation_-360", sub(k, ("rotation = 0.0", "rotation = -360.0")), "ok"),
        Case("lasa_rotation_360", sub(k, ("rotation = 0.0", "rotation = 360.0")), "ok"),
        Case("lasa_rotation_361", sub(k, ("rotation = 0.0", "rotation = 361.0")), "refused"),
        Case("push_tiny", sub(k, ("distance = 1.0", "distance = 0.001")), "ok"),
        Case(
            "ring_full",
            sub(
                k,
                (
                    "radius = [2.0, 2.6], angle = [-60.0, 240.0]",
                    "radius = [2.0, 2.6], angle = [-90.0, 270.0]",
                ),
            ),
            "ok",
            note="a ring of starts 360 degrees wide, the documented maximum",
        ),
        Case(
            "video_min",
            sub(k, ("width = 160, height = 160, fps = 10", "width = 16, height = 16, fps = 1")),
            "ok",
            video=True,
        ),
        Case(
            "video_side_cap_fps_1",
            sub(k, ("width = 160, height = 160, fps = 10", "width = 1920, height = 1920, fps = 1")),
            "ok",
            video=True,
            heavy=True,
        ),
        Case(
            "video_fps_cap",
            sub(k, ("width = 160, height = 160, fps = 10", "width = 160, height = 160, fps = 60")),
            "ok",
            video=True,
        ),
        Case(
            "video_all_caps",
            sub(
                k, ("width = 160, height = 160, fps = 10", "width = 1920, height = 1920, fps = 60")
            ),
            "ok",
            video=True,
            heavy=True,
            note="accepted since frames stream (one 1920x1920 video is about 1.1 GB to make)",
        ),
        Case(
            "video_all_caps_no_video",
            sub(
                k, ("width = 160, height = 160, fps = 10", "width = 1920, height = 1920, fps = 60")
            ),
            "ok",
        ),
        Case("video_over_side", sub(k, ("width = 160,", "width = 1922,")), "refused"),
        Case("video_over_fps", sub(k, ("fps = 10", "fps = 61")), "refused"),
        Case(
            "far_object_box",
            sub(
                k,
                (
                    "object = { x = [-1.0, 1.0], y = [0.5, 1.5] }",
                    "object = { x = [50.0, 60.0], y = [0.5, 1.5] }",
                ),
            ),
            "refused",
        ),
        Case(
            "far_reach_target", sub(k, ('target = "origin"', "target = [100.0, 100.0]")), "refused"
        ),
        Case("far_circle_centre", sub(k, ('center = "object"', "center = [40.0, 0.0]")), "refused"),
        Case("huge_radius", sub(k, (circle, "radius = 1e9, laps = 1, speed = 1.0 }")), "refused"),
    ]


def edge_cases() -> list[Case]:
    """Open-ended ranges at the edge of what is accepted (found by bisection, ~5 s)."""
    k, circle = KINDS, CIRCLE
    out: list[Case] = []
    r_max = edge(lambda r: sub(k, (circle, f"radius = {r!r}, laps = 1, speed = 1.0 }}")), 0.5, 10.0)
    out.append(
        Case(
            "radius_at_reach_edge",
            sub(k, (circle, f"radius = {r_max!r}, laps = 1, speed = 1.0 }}")),
            "ok",
            note=f"radius {r_max:.4g}: the largest the reach check accepts",
        )
    )
    s_min = edge(lambda s: sub(k, (circle, f"radius = 0.5, laps = 1, speed = {s!r} }}")), 1.0, 1e-4)
    out.append(
        Case(
            "speed_at_duration_cap",
            sub(k, (circle, f"radius = 0.5, laps = 1, speed = {s_min!r} }}")),
            "ok",
            note=f"speed {s_min:.4g}: a demonstration of about 300 s, the cap",
        )
    )
    d_max = int(
        edge(
            lambda d: sub(k, ("demos_per_task = 2", f"demos_per_task = {int(d)}")),
            2,
            100000,
            integer=True,
        )
    )
    out.append(
        Case(
            "demos_at_body_cap",
            sub(k, ("demos_per_task = 2", f"demos_per_task = {d_max}")),
            "ok",
            heavy=True,
            note=f"demos_per_task {d_max}: the most the 7200 s body cap accepts",
        )
    )
    out.append(
        Case(
            "demos_over_body_cap",
            sub(k, ("demos_per_task = 2", f"demos_per_task = {d_max + 1}")),
            "refused",
        )
    )
    t_max = int(
        edge(
            lambda t: sub(k, ("tests_per_task = 1", f"tests_per_task = {int(t)}")),
            1,
            100000,
            integer=True,
        )
    )
    out.append(
        Case(
            "tests_at_body_cap",
            sub(k, ("tests_per_task = 1", f"tests_per_task = {t_max}")),
            "ok",
            heavy=True,
            note=f"tests_per_task {t_max}: the most the 7200 s body cap accepts",
        )
    )
    # No edge for the video length: frames stream to the encoder, so a video's
    # memory does not grow with its length and 20 laps at 480x480 are accepted
    # (the fixed case laps_cap_video_480).
    return out


def _tree_rss(root: int) -> int:
    """Sum of resident sets (bytes) of ``root`` and its descendants, from /proc."""
    children: dict[int, list[int]] = {}
    rss: dict[int, int] = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
            fields = stat[stat.rindex(")") + 2 :].split()
            pid, ppid = int(d.name), int(fields[1])
            rss[pid] = int(fields[21]) * os.sysconf("SC_PAGE_SIZE")
        except (OSError, ValueError, IndexError):
            continue
        children.setdefault(ppid, []).append(pid)
    total, todo = 0, [root]
    while todo:
        p = todo.pop()
        total += rss.get(p, 0)
        todo += children.get(p, [])
    return total


def run_case(case: Case, tmp: Path) -> dict:
    """Run one case as ``gavagai run`` and measure it."""
    spec = tmp / case.name / "spec.toml"
    spec.parent.mkdir(parents=True)
    spec.write_text(case.text)
    out = tmp / case.name / "out"
    cmd = [sys.executable, "-m", "gavagai.cli", "run", str(spec), "--out", str(out), "--quiet"]
    cmd += ([] if case.video else ["--no-video"]) + case.args
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    t0 = time.perf_counter()
    err_path = tmp / case.name / "stderr.txt"
    with open(err_path, "w") as err:
        proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=err)
    peak_tree = 0
    stop = threading.Event()

    def sample() -> None:
        nonlocal peak_tree
        while not stop.is_set():
            peak_tree = max(peak_tree, _tree_rss(proc.pid))
            stop.wait(0.1)

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    _, status, usage = os.wait4(proc.pid, 0)
    stop.set()
    sampler.join()
    proc.returncode = os.waitstatus_to_exitcode(status)
    wall = time.perf_counter() - t0
    stderr = err_path.read_text(errors="replace")
    lines = stderr.splitlines()
    row = {
        "case": case.name,
        "expect": case.expect,
        "video": case.video,
        "rc": proc.returncode,
        "wall_s": round(wall, 1),
        "stderr_lines": len(lines),
        "traceback": "Traceback" in stderr,
        "last_line": lines[-1][:300] if lines else "",
        "peak_rss_gib": round(usage.ru_maxrss * 1024 / 2**30, 3),
        "peak_tree_gib": round(peak_tree / 2**30, 3),
    }
    report = out / "report.json"
    if report.is_file():
        r = json.loads(report.read_text())
        row["replay_mujoco_warnings"] = r["replay_mujoco_warnings"]
        row["learners"] = {
            name: {
                "mujoco_warnings": s["body"]["mujoco_warnings"],
                "body_failures": len(s["body"]["failures"]),
                "tasks_recovered": s["grouping"]["tasks_recovered"],
                "reproductions": s["reproduction"]["n"],
                "reproduction_success": s["reproduction"]["success_rate"],
            }
            for name, s in r["learners"].items()
        }
        videos = sorted((out / "videos").glob("*.mp4")) if case.video else []
        row["videos"] = len(videos)
        if videos:  # the memory a video needs grows with its length: the longest one's
            from imageio_ffmpeg import count_frames_and_secs

            row["longest_video_frames"] = max(count_frames_and_secs(v)[0] for v in videos)
    warnings = row.get("replay_mujoco_warnings", 0) + sum(
        s["mujoco_warnings"] for s in row.get("learners", {}).values()
    )
    if case.expect == "ok":
        ok = row["rc"] == 0 and not row["traceback"] and warnings == 0
    else:
        ok = row["rc"] == 2 and len(lines) == 1 and not row["traceback"] and not out.exists()
    row["clean"] = bool(ok and row["peak_tree_gib"] < LIMIT_GIB)
    if case.note:
        row["note"] = case.note
    return row


def table(paths: list[Path]) -> str:
    """The JSON lines of earlier runs (several files: later lines win) as a Markdown table."""
    rows: dict[str, dict] = {}
    for path in paths:
        for line in path.read_text().splitlines():
            row = json.loads(line)
            if "case" in row:
                rows[row["case"]] = row
    order = [c.name for c in fixed_cases() + edge_cases()]
    out = [
        "| case | expected | video | exit | wall s | peak GiB (one process / tree) "
        "| MuJoCo warnings | body failures | clean | refusal or note |",
        "|---|---|---|---:|---:|---|---:|---:|---|---|",
    ]
    for name in sorted(rows, key=lambda n: order.index(n) if n in order else len(order)):
        r = rows[name]
        learners = r.get("learners", {}).values()
        warn = r.get("replay_mujoco_warnings", 0) + sum(s["mujoco_warnings"] for s in learners)
        fails = sum(s["body_failures"] for s in learners)
        text = r["last_line"] if r["rc"] != 0 else r.get("note", "")
        parts = [text.split(": ", 3)[-1] if r["rc"] == 2 else text]  # the field and why
        if "longest_video_frames" in r:
            parts.append(f"{r['videos']} videos, the longest {r['longest_video_frames']} frames")
        if r["rc"] == 0 and r["stderr_lines"]:
            parts.append(f"{r['stderr_lines']} lines on stderr, the last: {r['last_line']}")
        text = "; ".join(p for p in parts if p)
        out.append(
            f"| {name} | {r['expect']} | {'yes' if r['video'] else 'no'} | {r['rc']} "
            f"| {r['wall_s']:.0f} | {r['peak_rss_gib']:.2f} / {r['peak_tree_gib']:.2f} "
            f"| {warn} | {fails} | {'yes' if r['clean'] else '**no**'} | {text} |"
        )
    return "\n".join(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--table", type=Path, nargs="+", help="print earlier JSON lines as Markdown")
    ap.add_argument("--only", nargs="*", default=[], help="run the cases whose name holds one")
    ap.add_argument("--skip-heavy", action="store_true", help="leave out the runs at the caps")
    ap.add_argument("--list", action="store_true", help="list the cases, run nothing")
    args = ap.parse_args()
    if args.table:
        print(table(args.table))
        return 0
    todo = [
        c
        for c in fixed_cases() + edge_cases()
        if (not args.only or any(s in c.name for s in args.only))
        and not (args.skip_heavy and c.heavy)
    ]
    if args.list:
        for c in todo:
            print(
                json.dumps(
                    {
                        "case": c.name,
                        "expect": c.expect,
                        "heavy": c.heavy,
                        "video": c.video,
                        "note": c.note,
                    }
                )
            )
        return 0
    bad = 0
    with tempfile.TemporaryDirectory(prefix="bench-extremes-") as tmp:
        for c in todo:
            row = run_case(c, Path(tmp))
            bad += not row["clean"]
            print(json.dumps(row), flush=True)
    print(json.dumps({"cases": len(todo), "not_clean": bad}))
    return int(bad > 0)


if __name__ == "__main__":
    sys.exit(main())
