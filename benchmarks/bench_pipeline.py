"""A whole run, stage by stage: where ``gavagai run`` spends its time and memory.

Runs each spec end to end (without video, and with it given ``--video``) in a fresh
process and prints one JSON line per stage: seconds and share of the run. The stages
are the report's own ``timing_s`` fields (learning and reproduction per learner),
split further where the report lumps them: the teacher's episodes, the body's
replays, the speech and gesture episodes, the report, the dataset, and the figures
and videos (drawn by worker processes, waiting for them included). A last line per
run gives the wall time and the peak resident memory of the run's own process (the
figure workers, children of a forkserver, are not counted in it).

With ``--against DIR`` (another checkout of gavagai, e.g. the main branch) the same
runs are made with that tree first, in the same session, and every line carries
the ratio to it: the machine is shared, so compare ratios, not seconds.

With ``--workers 1 2`` each run is made once per worker count (``GAVAGAI_WORKERS``,
interleaved) and every line carries ``workers`` and its ratio to the first count:
the replay and reproduction stages run in worker processes (gavagai.body.batch).
The load average at the start of each run is printed with it.

``--video-memory`` measures instead the peak resident memory of making one 500-frame
video (640x480), in this tree and the baseline's.

Run: ``python benchmarks/bench_pipeline.py [--specs a.toml b.toml] [--video]
[--against /work/main] [--repeat 2] [--workers 1 2] [--video-memory]``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SPECS = ("experiments/exp2_beyond.toml", "experiments/exp1.toml")


def _timed(timing: dict, key: str, fn):
    """``fn`` wrapped so that its wall time adds up under ``timing[key]``."""

    def wrapper(*args, **kwargs):
        t = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            timing[key] = timing.get(key, 0.0) + time.perf_counter() - t

    return wrapper


def _instrument(timing: dict) -> None:
    """Time the sub-stages that the report's ``timing_s`` does not separate."""
    from gavagai import experiment
    from gavagai.evaluation import report
    from gavagai.teacher import dataset, demos

    demos.make_episodes = _timed(timing, "teacher", demos.make_episodes)
    for name, key in (
        ("perceive_demonstrations", "replay"),
        ("speech_episode", "speech_episode"),
        ("gesture_prototype_episode", "gesture_episode"),
    ):
        setattr(experiment, name, _timed(timing, key, getattr(experiment, name)))
    dataset.save_dataset = _timed(timing, "dataset", dataset.save_dataset)
    # Not write_figures / write_videos: with worker processes they only queue the
    # drawing; the report's figures_and_videos times the whole block, waiting included.
    for name, key in (("build_report", "build_report"), ("write_report", "write_report")):
        setattr(report, name, _timed(timing, key, getattr(report, name)))


def _headline(report: dict) -> dict:
    """Each learner's ARI, tasks recovered, framings, selection and reproduction."""
    out = {}
    for name, r in report["learners"].items():
        g = r["grouping"]
        out[name] = {"ari": g["ari"], "tasks_recovered": g["tasks_recovered"],
                     "n_tasks": g["n_tasks"], "n_groups": g["n_groups"],
                     "framings": r["framing_accuracy"], "selection": r["selection_accuracy"],
                     "reproduction": r["reproduction"].get("success_rate")}  # fmt: skip
    return out


def child(spec_path: str, video: bool) -> None:
    """One run in this process; prints one JSON object with its stages."""
    import gavagai  # first: selects the GL backend before mujoco loads
    from gavagai.experiment import run_experiment
    from gavagai.teacher.spec import load_spec

    timing: dict[str, float] = {}
    _instrument(timing)
    spec = load_spec(Path(spec_path))
    with tempfile.TemporaryDirectory(prefix="bench_pipeline.") as tmp:
        t = time.perf_counter()
        report = run_experiment(spec, Path(tmp) / "out", video=video, show_progress=False)
        wall = time.perf_counter() - t
    timed = report["timing_s"]
    stages = {k: v for k, v in timed.items() if "." in k}  # per learner
    # The report's figures-and-videos block holds the evaluation and build_report too.
    stages["figures_and_videos"] = timed["figures_and_videos"] - timing.get("build_report", 0.0)
    stages.update({k: round(v, 3) for k, v in timing.items()})
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(
        json.dumps(
            {
                "wall_s": round(wall, 3),
                "stages": stages,
                "report_timing_s": report["timing_s"],
                "peak_rss_mib": round(rss, 1),
                "gavagai": gavagai.__file__,
                "learners": _headline(report),
            }
        )
    )


def _children_hwm(stop: threading.Event, peak: dict) -> None:
    """Poll this process's children (the ffmpeg encoder) for their peak resident memory.

    ``RUSAGE_CHILDREN`` would not do: it counts the forked child's size before it
    execs ffmpeg, i.e. this process's memory at that moment.
    """
    me = os.getpid()
    while not stop.wait(0.1):
        for tid in os.listdir(f"/proc/{me}/task"):
            with open(f"/proc/{me}/task/{tid}/children") as fh:
                pids = fh.read().split()
            for pid in pids:
                try:
                    with open(f"/proc/{pid}/status") as fh:
                        hwm = [ln for ln in fh if ln.startswith("VmHWM:")]
                except OSError:
                    continue
                if hwm:
                    peak[pid] = max(peak.get(pid, 0), int(hwm[0].split()[1]) // 1024)


def video_child(seconds: float, width: int, height: int, fps: int) -> None:
    """Peak resident memory of making one long video (a replayed circle) in this process."""
    import numpy as np

    import gavagai  # first: selects the GL backend before mujoco loads
    from gavagai.body.render import VideoSettings, render_video
    from gavagai.body.run import replay

    t = np.linspace(0, seconds, int(seconds * 100) + 1)
    xy = np.c_[0.8 * np.cos(np.pi * t / 3), 0.5 + 0.8 * np.sin(np.pi * t / 3)]
    run = replay(t, xy, [1.5, 1.5])
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    stop, encoder = threading.Event(), {}
    poll = threading.Thread(target=_children_hwm, args=(stop, encoder), daemon=True)
    poll.start()
    with tempfile.TemporaryDirectory(prefix="bench_pipeline.") as tmp:
        wall = time.perf_counter()
        render_video(run, Path(tmp) / "v.mp4", VideoSettings(width, height, fps), ghosts=[xy])
        wall = time.perf_counter() - wall
    stop.set()
    poll.join()
    row = {
        "stage": "video_memory",
        "frames": round(run.duration * fps),
        "size": f"{width}x{height}",
    }
    row["wall_s"] = round(wall, 2)
    row["rss_before_video_mib"] = round(before)
    row["peak_rss_mib"] = round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
    row["encoder_peak_rss_mib"] = max(encoder.values(), default=None)
    print(json.dumps({**row, "gavagai": gavagai.__file__}))


def _video_memory(trees: list[Path], size: list[str], seconds: float = 20.0) -> None:
    for tree in trees:
        env = {**os.environ, "PYTHONPATH": str(tree)}
        cmd = [sys.executable, __file__, "--video-child", str(seconds), *size]
        out = subprocess.run(cmd, cwd=tree, env=env, check=True, capture_output=True, text=True)
        row = json.loads(out.stdout.strip().splitlines()[-1])
        print(json.dumps({"tree": "this" if tree == ROOT else "baseline", **row}), flush=True)


def _run_child(tree: Path, spec: str, video: bool, workers: int | None = None) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    if workers is not None:
        env["GAVAGAI_WORKERS"] = str(workers)
    cmd = [sys.executable, __file__, "--child", spec] + (["--video"] if video else [])
    load = os.getloadavg()[0]
    out = subprocess.run(cmd, cwd=tree, env=env, check=True, capture_output=True, text=True)
    return {**json.loads(out.stdout.strip().splitlines()[-1]), "load_avg_1min": round(load, 2)}


def _lines(result: dict, base: dict | None, spec: str, video: bool, tree: str) -> list[dict]:
    total = result["wall_s"]
    rows = []
    for stage, s in sorted(result["stages"].items(), key=lambda kv: -kv[1]):
        row = {"spec": spec, "video": video, "tree": tree, "stage": stage, "s": round(s, 3)}
        row["share"] = round(s / total, 3)
        if base is not None and base["stages"].get(stage):
            row["ratio_to_baseline"] = round(s / base["stages"][stage], 3)
        rows.append(row)
    row = {"spec": spec, "video": video, "tree": tree, "stage": "run", "s": total}
    row["peak_rss_mib"] = result["peak_rss_mib"]
    row["load_avg_1min"] = result.get("load_avg_1min")
    if base is not None:
        row["ratio_to_baseline"] = round(total / base["wall_s"], 3)
        row["peak_rss_ratio"] = round(result["peak_rss_mib"] / base["peak_rss_mib"], 3)
    rows.append(row)
    return rows


def _best(runs: list[dict]) -> dict:
    """The fastest of repeated runs (the one least disturbed by other load)."""
    return min(runs, key=lambda r: r["wall_s"])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--child", help=argparse.SUPPRESS)
    p.add_argument("--specs", nargs="+", default=list(SPECS))
    p.add_argument("--video", action="store_true", help="also run each spec with videos")
    p.add_argument("--against", type=Path, help="a baseline checkout, run first")
    p.add_argument("--repeat", type=int, default=1, help="runs per tree; the fastest is kept")
    p.add_argument("--workers", type=int, nargs="+", help="GAVAGAI_WORKERS values to compare")
    p.add_argument(
        "--video-memory",
        action="store_true",
        help="only: peak memory of one 20 s video at 640x480, 25 fps (500 frames)",
    )
    p.add_argument("--video-child", type=float, help=argparse.SUPPRESS)
    p.add_argument("--width", type=int, default=640, help="--video-memory's frame width")
    p.add_argument("--height", type=int, default=480, help="--video-memory's frame height")
    p.add_argument("--fps", type=int, default=25, help="--video-memory's frame rate")
    args = p.parse_args()
    if args.child:
        child(args.child, args.video)
        return
    if args.video_child:
        video_child(args.video_child, args.width, args.height, args.fps)
        return
    trees = ([args.against] if args.against else []) + [ROOT]
    if args.video_memory:
        size = ["--width", str(args.width), "--height", str(args.height), "--fps", str(args.fps)]
        _video_memory(trees, size)
        return
    for tree in trees:
        _run_child(tree, args.specs[0], False)  # warm numba's caches; not measured
    if args.workers:
        _compare_workers(args.specs, args.workers, args.repeat)
    else:
        _compare_trees(args, trees)


def _compare_trees(args, trees: list[Path]) -> None:
    """Each spec run by every tree (baseline first); ratios to the baseline."""
    for spec in args.specs:
        for video in (False, True) if args.video else (False,):
            runs: dict[Path, list[dict]] = {tree: [] for tree in trees}
            for _ in range(args.repeat):  # interleaved, so that both see the same load
                for tree in trees:
                    runs[tree].append(_run_child(tree, spec, video))
            base = _best(runs[args.against]) if args.against else None
            if base is not None:
                for row in _lines(base, None, spec, video, "baseline"):
                    print(json.dumps(row), flush=True)
            for row in _lines(_best(runs[ROOT]), base, spec, video, "this"):
                print(json.dumps(row), flush=True)


def _compare_workers(specs: list[str], counts: list[int], repeat: int) -> None:
    """This tree's runs at each worker count; ratios to the first count."""
    for spec in specs:
        runs: dict[int, list[dict]] = {w: [] for w in counts}
        for _ in range(repeat):  # interleaved, so that every count sees the same load
            for w in counts:
                runs[w].append(_run_child(ROOT, spec, False, w))
        base = _best(runs[counts[0]])
        for w in counts:
            ref = None if w == counts[0] else base
            for row in _lines(_best(runs[w]), ref, spec, False, "this"):
                if "ratio_to_baseline" in row:
                    row[f"ratio_to_{counts[0]}_worker"] = row.pop("ratio_to_baseline")
                    row.pop("peak_rss_ratio", None)
                print(json.dumps({"workers": w, **row}), flush=True)


if __name__ == "__main__":
    main()
