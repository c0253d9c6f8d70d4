"""Generality benchmark: both learners on random experiments nobody chose.

Draws ``gavagai generate`` specs for the given seeds (reporting seeds 1000-1049 by
default; development seeds are 0-99 and are the only ones to tune on), runs each
end to end without video (on Ray with ``--workers`` > 1), and prints JSON lines:
one per run, then per learner the mean and 95 % bootstrap interval of ARI, tasks
recovered, framings right, selection and reproduction success (tasks that ask for
the same policy scored as one, docs/metrics.md; ``ari_as_written`` without that),
overall and broken down by response kind, trigger channel and true framing. ``--markdown FILE``
writes the same as tables (for docs/results.md); ``--tasks FILE`` one JSON line per
task and learner (its class, the framing its group got, and its four scores).

Run: ``python benchmarks/bench_generality.py [--seeds 1000-1049] [--workers 2]``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from collections import defaultdict
from pathlib import Path

from gavagai import sweep
from gavagai.cli.sweep import parse_seeds
from gavagai.evaluation.sweep_report import METRICS, interval
from gavagai.teacher.generate import random_spec_toml
from gavagai.teacher.spec import load_spec

#: Per-task metrics (a task is recovered / right / selected / reproduced).
TASK_METRICS = ("recovered", "framing_right", "selection", "reproduction")

#: Per run: the sweep's metrics, then the ARI against the tasks as written (tasks
#: that share a policy are one in ``ari``: docs/metrics.md).
RUN_METRICS = METRICS | {"ari_as_written": lambda s: s["grouping"]["ari_as_written"]}


def _shared(report: dict) -> list:
    """The run's tasks scored as one because they share a policy (same for every learner)."""
    return next(iter(report["learners"].values()))["grouping"]["shared_policies"]


def channel(spec, task) -> str:
    """The channel of a random task's one trigger (the rest is the default context)."""
    if task.speech is not None:
        return "speech"
    if task.gesture is not None:
        return "gesture"
    return "object" if task.object != spec.defaults.object else "start"


def task_rows(spec, report: dict) -> list[dict]:
    rows = []
    for learner, sec in report["learners"].items():
        for t in spec.tasks:
            rep = sec["reproduction"]["per_task"].get(t.name, {})
            rows.append(
                {
                    "spec": spec.name,
                    "task": t.name,
                    "learner": learner,
                    "kind": t.response.kind,
                    "channel": channel(spec, t),
                    "framing": t.framing,
                    "framed_as": sec["framing"]["predicted"].get(t.name),
                    "recovered": float(sec["grouping"]["per_task"][t.name]),
                    "framing_right": float(bool(sec["framing"]["per_task"].get(t.name))),
                    "selection": sec["selection_per_task"].get(t.name),
                    "reproduction": rep.get("rate"),
                }
            )
    return rows


def _breakdown(rows: list[dict]) -> dict:
    out: dict = defaultdict(dict)
    for by in ("kind", "channel", "framing"):
        groups = defaultdict(list)
        for r in rows:
            groups[(r["learner"], by, r[by])].append(r)
        for (learner, by_, value), rs in sorted(groups.items()):
            out[learner][f"{by_}={value}"] = {
                m: interval([r[m] for r in rs]) for m in TASK_METRICS
            } | {"n_tasks": len(rs)}
    return out


def _markdown(overall: dict, breakdown: dict) -> str:
    lines = [
        "| learner | " + " | ".join(RUN_METRICS) + " |",
        "|---|" + "---|" * len(RUN_METRICS),
    ]
    for learner, cells in overall.items():
        vals = " | ".join(f"{c['mean']:.3f} [{c['lo']:.3f}, {c['hi']:.3f}]" for c in cells.values())
        lines.append(f"| {learner} | {vals} |")
    for learner, groups in breakdown.items():
        lines += [
            "",
            f"**{learner} learner, per task**",
            "",
            "| class | tasks | " + " | ".join(TASK_METRICS) + " |",
            "|---|---:|" + "---|" * len(TASK_METRICS),
        ]
        for name, c in groups.items():
            vals = " | ".join(
                "-" if c[m]["mean"] is None else f"{c[m]['mean']:.2f}" for m in TASK_METRICS
            )
            lines.append(f"| {name} | {c['n_tasks']} | {vals} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", default="1000-1049")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--markdown", type=Path)
    ap.add_argument("--tasks", type=Path, help="write one JSON line per task and learner here")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        jobs = []
        for s in parse_seeds(args.seeds):
            p = Path(tmp) / f"random_{s}.toml"
            p.write_text(random_spec_toml(s))
            # The spec's own seed, as `gavagai generate --seed N | gavagai run` uses it
            # (a sweep seed replaces it; before 2026-12-16 every spec ran with seed 0).
            jobs += sweep.expand([p], [s], [])
        specs = {j.spec_name: load_spec(j.spec_path) for j in jobs}
        if args.workers > 1:
            sweep.connect_ray(None, args.workers)
        outcomes = sweep.run_ray(jobs, args.workers) if args.workers > 1 else sweep.run_serial(jobs)
        # In seed order, not in the order the workers finished: the bootstrap
        # intervals depend on the order of the values, and must not on the workers.
        position = {j.spec_name: i for i, j in enumerate(jobs)}
        outcomes = sorted(outcomes, key=lambda o: position[o.job.spec_name])
        runs, rows = {}, []
        for o in outcomes:
            if o.report is None:
                print(json.dumps({"spec": o.job.spec_name, "error": o.error.splitlines()[-1]}))
                continue
            runs[o.job.spec_name] = o.report
            rows += task_rows(specs[o.job.spec_name], o.report)
            print(
                json.dumps(
                    {
                        "spec": o.job.spec_name,
                        **{
                            n: {m: get(sec) for m, get in RUN_METRICS.items()}
                            for n, sec in o.report["learners"].items()
                        },
                        "shared_policies": _shared(o.report),
                    }
                ),
                flush=True,
            )
        sweep.disconnect_ray()
    learners = sorted({n for r in runs.values() for n in r["learners"]})
    overall = {
        n: {
            m: interval([get(r["learners"][n]) for r in runs.values()])
            for m, get in RUN_METRICS.items()
        }
        for n in learners
    }
    n_shared = sum(bool(_shared(r)) for r in runs.values())
    breakdown = _breakdown(rows)
    print(json.dumps({"overall": overall, "n_runs": len(runs), "n_runs_shared": n_shared}))
    print(json.dumps({"breakdown": breakdown}))
    if args.markdown:
        args.markdown.write_text(_markdown(overall, breakdown))
    if args.tasks:
        args.tasks.write_text("".join(json.dumps(r) + "\n" for r in rows))


if __name__ == "__main__":
    main()
