"""Learning at scale: time and memory of similarity and grouping up to N = 1000, as JSON lines.

Run ``python3 benchmarks/bench_scale.py`` (about 15 minutes on this shared 2-core
machine), ``--quick`` (N <= 100, under a minute) or ``--sizes 200`` (one size, with
its reference lines: about a minute; ``--repeat 5`` times each reference line's pair
five times, about four minutes); ``--quality`` measures the
default grouping's ARI at 4, 10, 40 and 100 demonstrations per task instead.

Data: experiment-1 tasks of ``benchmarks/bench_grouping.py`` (5 tasks, 3 framings,
about 180 moving points per demonstration), ``N / 5`` demonstrations per task,
seed 0. Each stage runs as the learners run it:

* ``similarity``: ``setting="default"`` is the default learner's measure (``max``,
  ``max_gap=0.5``), ``setting="paper"`` the paper learner's (``min``, no gap);
  one thread (``workers=1``), so that the numbers do not depend on what else the
  machine runs;
* ``grouping``: :class:`DefaultGrouping` on the default measure, :class:`PaperGrouping`
  on the paper measure.

Lines: ``bench="scale"`` per stage and N (``seconds`` wall, ``cpu_seconds``,
untraced; ``peak_mib`` from tracemalloc in a second run: numpy's allocations,
which include the returned tensor); ``bench="reference"`` the times for today's implementations
(:func:`similarity_tensor_reference`, ``PaperGrouping(implementation="reference")``)
at N <= 200 with ``speedup`` and ``max_abs_diff`` against the new ones (one
thread); ``bench="reference_all_cores"`` the similarity's speed-up with both on
every core, as a run uses them (the reference's own default). For the similarity
each new implementation and its reference run back to back ``--repeat`` times:
``seconds`` and ``reference_seconds`` are medians, ``speedup`` the median of the
pairs' ratios (``speedup_runs``);
``bench="growth"`` the exponent ``b`` of ``cpu_seconds ~ N^b`` fitted on the three
largest N; ``bench="memory"`` the tensor at N = 5000 in float64 (``8 F N^2`` bytes)
and in float32 (``4 F N^2``, as the default learner stores it) and the similarity's
tracemalloc peak extrapolated there (fitted as ``c1 N + c2 N^2``; the grouping's
peak at N = 5000 is measured by ``benchmarks/bench_memory.py``);
``bench="rss"`` the process's peak resident memory.

``--run`` measures instead a whole ``gavagai run`` without video, both learners,
of a random spec of 10 tasks x 100 demonstrations (``gavagai generate --seed 5
--tasks 10 --demos 100``: seed 5 is the lowest development seed whose 1000
demonstrations fit the loader's 7200 s bound on simulated movement; ``--seed
1000`` is the lowest reporting seed that fits; about 3 minutes here):
``bench="run"`` with each stage's seconds (the report's ``timing_s``), the goals
of issue 10 (default learner's perception + learning <= 60 s, the paper
learner's <= 120 s, the whole run <= 600 s), the run's peak resident memory, and
each learner's ARI, tasks recovered, selection and reproduction.

``--quality-runs`` measures quality as data grows on the whole pipeline instead of
the synthetic data: ``experiments/exp1.toml`` and ``experiments/exp2_beyond.toml``
at 4, 10, 40 and 100 demonstrations per task (experiment 1 at 90: 100 would
simulate about 7850 s of movement, over the loader's 7200 s bound), spec seeds
0-4, both learners, no video and no figures, on the sweep engine (``--workers``,
Ray above 1; about 10 minutes here with 2). ``bench="quality_run"`` per spec,
demonstrations per task and learner: mean and lowest ARI, tasks recovered per
seed, mean selection and reproduction.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
from sklearn.metrics import adjusted_rand_score

# This checkout first (not an installed copy), then bench_grouping next to this file.
sys.path[:0] = [str(Path(__file__).resolve().parents[1]), str(Path(__file__).resolve().parent)]
from bench_grouping import experiment1, experiment2  # noqa: E402

from gavagai.learning.grouping import DefaultGrouping, PaperGrouping, tasks_recovered  # noqa: E402
from gavagai.learning.similarity import (  # noqa: E402
    similarity_tensor,
    similarity_tensor_reference,
)

SETTINGS = {"default": ("max", 0.5), "paper": ("min", None)}


def emit(record: dict) -> None:
    print(json.dumps(record), flush=True)


def measure(fn):
    """Run ``fn`` once; return its result, wall and CPU seconds.

    Untraced: tracemalloc's hook on every allocation slowed the k-d tree reference
    (many small Python objects) by about 16 % and the kernel by under 4 % (N = 200,
    one thread, this machine), which flattered the speed-up. :func:`traced_peak`
    measures memory in a run of its own.
    """
    c0, t0 = time.process_time(), time.perf_counter()
    out = fn()
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    return out, round(seconds, 3), round(cpu, 3)


def traced_peak(fn) -> float:
    """tracemalloc peak (MiB) of one more run of ``fn``: numpy's allocations."""
    tracemalloc.start()
    try:
        fn()
        return round(tracemalloc.get_traced_memory()[1] / 2**20, 1)
    finally:
        tracemalloc.stop()


def similarity(states, velocities, setting: str, reference: bool = False, workers: int = 1):
    sym, gap = SETTINGS[setting]
    fn = similarity_tensor_reference if reference else similarity_tensor
    return fn(states, velocities, sym, max_gap=gap, workers=workers)


def paired(new, ref, repeat: int) -> tuple:
    """Time ``new`` then ``ref``, ``repeat`` times: ``ref``'s result and each pair's
    ``(wall, cpu, ref wall, ref cpu)``. A pair runs back to back, so that a change
    in the machine's load (it is shared) falls on both of its halves."""
    runs, out = [], None
    for _ in range(repeat):
        _, s, c = measure(new)
        out, rs, rc = measure(ref)
        runs.append((s, c, rs, rc))
    return out, runs


def ratios(runs: list) -> dict:
    """Median times and speed-ups of :func:`paired`'s runs (each ratio within one pair)."""
    med = np.median(np.array(runs), axis=0)
    wall = [r[2] / r[0] for r in runs]
    cpu = [r[3] / r[1] for r in runs]
    return {
        "seconds": round(float(med[0]), 3),
        "reference_seconds": round(float(med[2]), 3),
        "reference_cpu_seconds": round(float(med[3]), 3),
        "speedup": round(float(np.median(wall)), 2),
        "speedup_cpu": round(float(np.median(cpu)), 2),
        "speedup_runs": [round(x, 2) for x in wall],
    }


def all_cores(states, velocities, setting: str, n: int, repeat: int) -> None:
    """Both implementations on every core, as the learner runs them (``workers=-1``;
    the k-d tree reference's default was -1 too, its queries spread over the cores):
    the speed-up a run sees, beside the one-thread line of the same run."""
    _, runs = paired(
        lambda: similarity(states, velocities, setting, workers=-1),
        lambda: similarity(states, velocities, setting, True, workers=-1),
        repeat,
    )
    emit(
        {
            "bench": "reference_all_cores",
            "stage": "similarity",
            "setting": setting,
            "N": n,
            "cores": os.cpu_count(),
            **ratios(runs),
        }
    )


def grouping(delta, setting: str, reference: bool = False):
    if setting == "default":
        return DefaultGrouping().fit(delta)
    impl = "reference" if reference else "fast"
    return PaperGrouping(random_state=0, implementation=impl).fit(delta)


def run_size(n: int, ref_up_to: int, rows: list, repeat: int = 1) -> None:
    states, velocities, labels, _ = experiment1(0, per_task=n // 5)
    for setting in SETTINGS:
        delta, s, c = measure(lambda st=setting: similarity(states, velocities, st))
        p = traced_peak(lambda st=setting: similarity(states, velocities, st))
        rows.append(("similarity", setting, n, c, p))
        emit(
            {
                "bench": "scale",
                "stage": "similarity",
                "setting": setting,
                "N": n,
                "F": len(states),
                "seconds": s,
                "cpu_seconds": c,
                "peak_mib": p,
            }
        )
        est, gs, gc = measure(lambda d=delta, st=setting: grouping(d, st))
        gp = traced_peak(lambda d=delta, st=setting: grouping(d, st))
        rows.append(("grouping", setting, n, gc, gp))
        emit(
            {
                "bench": "scale",
                "stage": "grouping",
                "setting": setting,
                "N": n,
                "seconds": gs,
                "cpu_seconds": gc,
                "peak_mib": gp,
                "ari": round(adjusted_rand_score(labels, est.labels_), 3),
                "tasks_recovered": tasks_recovered(labels, est.labels_),
                "n_groups": est.n_groups_,
            }
        )
        if n > ref_up_to:
            continue
        ref, runs = paired(
            lambda st=setting: similarity(states, velocities, st),
            lambda st=setting: similarity(states, velocities, st, True),
            repeat,
        )
        emit(
            {
                "bench": "reference",
                "stage": "similarity",
                "setting": setting,
                "N": n,
                **ratios(runs),
                "max_abs_diff": float(np.max(np.abs(ref - delta))),
            }
        )
        all_cores(states, velocities, setting, n, repeat)
        if setting == "paper":
            rest, rs, rc = measure(lambda d=delta: grouping(d, "paper", True))
            emit(
                {
                    "bench": "reference",
                    "stage": "grouping",
                    "setting": setting,
                    "N": n,
                    "seconds": rs,
                    "cpu_seconds": rc,
                    "speedup": round(rs / gs, 2),
                    "same_labels": bool(np.array_equal(rest.labels_, est.labels_)),
                    "max_abs_membership_diff": float(
                        np.max(np.abs(rest.memberships_ - est.memberships_))
                    ),
                }
            )


def growth(rows: list, n_framings: int) -> None:
    for stage in ("similarity", "grouping"):
        for setting in SETTINGS:
            pts = [(n, s) for st, se, n, s, _ in rows if st == stage and se == setting]
            pts = pts[-3:]  # the three largest sizes, where fixed costs no longer count
            if len(pts) < 2:
                continue
            x, y = np.log([p[0] for p in pts]), np.log([max(p[1], 1e-6) for p in pts])
            emit(
                {
                    "bench": "growth",
                    "stage": stage,
                    "setting": setting,
                    "N": [p[0] for p in pts],
                    "exponent": round(float(np.polyfit(x, y, 1)[0]), 2),
                }
            )
    # Peak = tensor (8 F N^2 bytes) + what grows with the number of points (the
    # concatenated points and headings): fitted as c1 N + c2 N^2 on the measured sizes.
    sims = [(n, p) for st, se, n, _, p in rows if st == "similarity" and se == "default"]
    ns = np.array([n for n, _ in sims], float)
    coef = np.linalg.lstsq(np.column_stack([ns, ns**2]), [p for _, p in sims], rcond=None)[0]
    emit(
        {
            "bench": "memory",
            "what": "similarity at N = 5000",
            "F": n_framings,
            "tensor_gib": round(8 * n_framings * 5000**2 / 2**30, 3),
            "tensor_gib_float32": round(4 * n_framings * 5000**2 / 2**30, 3),
            "peak_gib_fitted": round(float(coef @ [5000, 5000**2]) / 2**10, 3),
            "fitted_on_N": [int(n) for n in ns],
        }
    )


def quality(seeds: range, sizes: tuple) -> None:
    """Default grouping (learner's measure) as demonstrations per task grow."""
    for name, gen in (("exp1", experiment1), ("exp2", experiment2)):
        for per_task in sizes:
            ari, rec, n_tasks = [], [], 0
            for seed in seeds:
                states, velocities, labels, _ = gen(seed, per_task=per_task)
                est = grouping(similarity(states, velocities, "default"), "default")
                ari.append(adjusted_rand_score(labels, est.labels_))
                rec.append(tasks_recovered(labels, est.labels_))
                n_tasks = len(np.unique(labels))
            emit(
                {
                    "bench": "quality",
                    "experiment": name,
                    "per_task": per_task,
                    "seeds": list(seeds),
                    "ari_mean": round(float(np.mean(ari)), 3),
                    "ari_min": round(float(np.min(ari)), 3),
                    "ari_per_seed": [round(a, 3) for a in ari],
                    "tasks_recovered_per_seed": rec,
                    "n_tasks": n_tasks,
                }
            )


def whole_run(seed: int = 5, tasks: int = 10, demos: int = 100) -> None:
    """A whole run of a random spec of ``tasks`` x ``demos`` (see the module docstring)."""
    import tempfile

    from bench_pipeline import _run_child

    from gavagai.teacher.generate import random_spec_toml

    root = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory(prefix="bench_scale.") as tmp:
        path = Path(tmp) / f"random_{seed}.toml"
        path.write_text(random_spec_toml(seed, tasks=tasks, demos_per_task=demos))
        result = _run_child(root, str(path), False)
    t = result["report_timing_s"]
    learn = {n: t[f"{n}.perception"] + t[f"{n}.learning"] for n in ("default", "paper")}
    emit({"bench": "run", "seed": seed, "n": tasks * demos, "timing_s": t,
          "learn_s": {n: round(v, 2) for n, v in learn.items()},
          "goals_met": {"default_learn_le_60s": learn["default"] <= 60,
                        "paper_learn_le_120s": learn["paper"] <= 120,
                        "run_le_600s": result["wall_s"] <= 600},
          "wall_s": result["wall_s"], "peak_rss_mib": result["peak_rss_mib"],
          "learners": result["learners"], "load_avg_1min": result["load_avg_1min"]})  # fmt: skip


QUALITY_RUNS = {"exp1": (4, 10, 40, 90), "exp2_beyond": (4, 10, 40, 100)}


def quality_runs(seeds: list[int], workers: int) -> None:
    """Both learners, whole runs, as demonstrations per task grow (module docstring)."""
    from gavagai import sweep

    root = Path(__file__).resolve().parents[1]
    jobs = []
    for name, sizes in QUALITY_RUNS.items():
        setting = "spec.demos_per_task=" + ",".join(map(str, sizes))
        jobs += sweep.expand([root / "experiments" / f"{name}.toml"], seeds, [setting])
    if workers > 1:
        sweep.connect_ray(None, workers)
    outcomes = list(sweep.run_ray(jobs, workers) if workers > 1 else sweep.run_serial(jobs))
    sweep.disconnect_ray()
    cells: dict = {}
    for o in sorted(outcomes, key=lambda o: (o.job.spec_name, o.job.setting, o.job.seed)):
        if o.report is None:
            emit({"bench": "quality_run", "spec": o.job.spec_name, "seed": o.job.seed,
                  "setting": o.job.setting, "error": o.error.splitlines()[-1]})  # fmt: skip
            continue
        per_task = dict(o.job.setting)["spec.demos_per_task"]
        for learner, sec in o.report["learners"].items():
            cells.setdefault((o.job.spec_name, per_task, learner), []).append((o.job.seed, sec))
    for (spec, per_task, learner), runs in sorted(cells.items()):
        ari = [sec["grouping"]["ari"] for _, sec in runs]
        emit(
            {
                "bench": "quality_run",
                "spec": spec,
                "per_task": per_task,
                "learner": learner,
                "seeds": [seed for seed, _ in runs],
                "ari_mean": round(float(np.mean(ari)), 3),
                "ari_min": round(float(np.min(ari)), 3),
                "tasks_recovered_per_seed": [sec["grouping"]["tasks_recovered"] for _, sec in runs],
                "n_tasks": runs[0][1]["grouping"]["n_tasks"],
                "selection_mean": round(
                    float(np.mean([s["selection_accuracy"] for _, s in runs])), 3
                ),
                "reproduction_mean": round(
                    float(np.mean([s["reproduction"]["success_rate"] for _, s in runs])), 3
                ),
            }
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="N = 20, 50, 100 only")
    parser.add_argument(
        "--sizes", help="these N only, comma-separated (references at N <= 200): --sizes 200"
    )
    parser.add_argument(
        "--repeat",
        type=int,
        default=1,
        help="time each reference and its new implementation this many times, back to back",
    )
    parser.add_argument("--quality", action="store_true", help="ARI against demos per task")
    parser.add_argument("--run", action="store_true", help="a whole run, N = 1000, both learners")
    parser.add_argument(
        "--quality-runs",
        action="store_true",
        help="whole runs of exp1 and exp2_beyond as data grows",
    )
    parser.add_argument("--workers", type=int, default=2, help="--quality-runs' runs at once")
    parser.add_argument(
        "--seed", type=int, default=5, help="--run's spec seed (5: development; 1000: reporting)"
    )
    args = parser.parse_args()
    if args.repeat < 1:
        parser.error(f"--repeat: must be at least 1, got {args.repeat}")
    if args.run:
        return whole_run(args.seed)
    if args.quality_runs:
        return quality_runs(list(range(5)), args.workers)
    # Compile the numba kernels outside the timings.
    s, v, _, _ = experiment1(0, per_task=2)
    for setting in SETTINGS:
        grouping(similarity(s, v, setting), setting)
    if args.quality:
        quality(range(5), (4, 10) if args.quick else (4, 10, 40, 100))
    else:
        sizes, ref_up_to = ((20, 50, 100), 100) if args.quick else ((20, 100, 200, 500, 1000), 200)
        if args.sizes:
            sizes, ref_up_to = tuple(int(n) for n in args.sizes.split(",")), 200
        rows: list = []
        for n in sizes:
            run_size(n, ref_up_to, rows, args.repeat)
        growth(rows, len(s))
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**10
    emit({"bench": "rss", "peak_resident_mib": round(rss, 1)})


if __name__ == "__main__":
    main()
