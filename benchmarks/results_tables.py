"""``docs/results.md``'s sweep tables, from a finished ``gavagai sweep`` folder.

The means, 95 % intervals and paired differences are the sweep's own
(``stats.json``, as ``gavagai sweep`` computed them); the per-task counts (seeds in
which a task was recovered exactly, or got its true framing) and the run times are
read from each run's ``report.json``. Nothing is typed by hand:
rerun this on the sweep folder and paste its output.

Run: ``python benchmarks/results_tables.py renders/results50 [--plots docs/img/results]``
(``--plots`` also copies the sweep's strip plots there and links them).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
from collections import defaultdict
from pathlib import Path

METRICS = (
    ("ari", "ARI", False),
    ("tasks_recovered", "tasks recovered", True),
    ("framing_accuracy", "framing", True),
    ("selection_accuracy", "selection", True),
    ("reproduction_success", "reproduction", True),
)


def ci(c: dict, pct: bool) -> str:
    """``mean [lo, hi]``: rates in %, one decimal; ARI with three."""
    if c["mean"] is None:
        return "-"
    f = (lambda x: f"{100 * x:.1f}") if pct else (lambda x: f"{x:.3f}")
    return f"{f(c['mean'])} [{f(c['lo'])}, {f(c['hi'])}]"


def load_runs(folder: Path) -> dict[str, list[dict]]:
    """spec -> the reports of its finished runs (setting ``base`` only)."""
    runs: dict[str, list[dict]] = defaultdict(list)
    for line in (folder / "sweep.jsonl").read_text().splitlines():
        row = json.loads(line)
        if row["status"] != "ok":
            continue
        spec, setting, _ = row["key"].split("/")
        if setting != "base":
            continue
        report = json.loads((folder / row["key"] / "report.json").read_text())
        runs[spec].append({"report": report, "run_s": report["timing_s"]["total"]})
    return runs


def first_seeds(spec: str, runs: list[dict], n: int) -> list[str]:
    """Plain means over seeds 0 to n-1 (to compare with an older n-seed table)."""
    from gavagai.evaluation.sweep_report import METRICS as GET

    runs = [r for r in runs if r["report"]["seed"] < n]
    head = " | ".join(label for _, label, _ in METRICS)
    lines = [
        f"Means over seeds 0-{n - 1} only ({len(runs)} runs), for comparison with {n}-seed tables:",
        "",
        f"| learner | {head} |",
        "|---|" + "---|" * len(METRICS),
    ]
    for name in runs[0]["report"]["learners"]:
        vals = []
        for m, _, pct in METRICS:
            v = [GET[m](r["report"]["learners"][name]) for r in runs]
            v = [x for x in v if x is not None]
            mean = sum(v) / len(v) if v else None
            vals.append("-" if mean is None else f"{100 * mean:.1f}" if pct else f"{mean:.3f}")
        lines.append(f"| {name} | " + " | ".join(vals) + " |")
    return [*lines, ""]


def spec_section(spec: str, stats: dict, runs: list[dict]) -> list[str]:
    learners = list(runs[0]["report"]["learners"])
    n = len(runs)
    head = " | ".join(label for _, label, _ in METRICS)
    lines = [
        f"### {spec}: {n} seeds",
        "",
        "Mean and 95 % bootstrap interval over seeds (rates in %, ARI as is).",
        "",
        f"| learner | seeds | {head} |",
        "|---|---:|" + "---|" * len(METRICS),
    ]
    for name in learners:
        cell = stats["summary"][f"{spec}|base|{name}"]
        vals = " | ".join(ci(cell[m], pct) for m, _, pct in METRICS)
        lines.append(f"| {name} | {cell['ari']['n']} | {vals} |")
    for key, cell in stats["paired"].items():
        s, _, pair = key.split("|")
        if s == spec:
            vals = " | ".join(ci(cell[m], pct) for m, _, pct in METRICS)
            lines.append(
                f"| **{pair.replace('-', ' - ')}** (paired) | {cell['ari']['n']} | {vals} |"
            )
    lines.append("")
    all_rec = {
        name: sum(
            r["report"]["learners"][name]["grouping"]["tasks_recovered"]
            == r["report"]["learners"][name]["grouping"]["n_tasks"]
            for r in runs
        )
        for name in learners
    }
    lines.append(
        "All tasks recovered: "
        + ", ".join(f"{name} in {k} of {n} seeds" for name, k in all_rec.items())
        + "."
    )
    times = [r["run_s"] for r in runs if r["run_s"] is not None]
    if times:
        lines.append(
            "Wall time per run (`timing_s.total`; both learners; 2 workers on 2 cores shared "
            "with other jobs): "
            f"median {statistics.median(times):.0f} s, max {max(times):.0f} s."
        )
    tasks = sorted(runs[0]["report"]["learners"][learners[0]]["grouping"]["per_task"])
    cols = []
    for name in learners:
        cols += [f"{name} recovered", f"{name} framing", f"{name} reproduction %"]
    lines += [
        "",
        "Per task: seeds in which it was recovered exactly and got its true framing "
        "(of " + str(n) + "; `report.json` `grouping.per_task`, `framing.per_task`), and its "
        "reproduction success (mean over seeds, from `stats.json`).",
        "",
        "| task | " + " | ".join(cols) + " |",
        "|---|" + "---:|" * len(cols),
    ]
    for task in tasks:
        row = []
        for name in learners:
            secs = [r["report"]["learners"][name] for r in runs]
            rec = sum(bool(s["grouping"]["per_task"].get(task)) for s in secs)
            fr = sum(bool(s["framing"]["per_task"].get(task)) for s in secs)
            rep = stats["per_task"][f"{spec}|base|{name}"].get(task)
            row += [str(rec), str(fr), "-" if rep is None else f"{100 * rep:.0f}"]
        lines.append(f"| {task} | " + " | ".join(row) + " |")
    return [*lines, ""]


def left_out(spec: str, runs: list[dict], tasks: set[str]) -> list[str]:
    """Selection and reproduction over the tests of every task but ``tasks``.

    Experiment 2's goal is stated for tasks 1-6, task 7 left out as in the paper:
    its tests count as wrong in the tables above whenever no group holds it.
    """
    learners = list(runs[0]["report"]["learners"])
    parts = []
    for name in learners:
        sel, rep = [], []
        for r in runs:
            sec = r["report"]["learners"][name]
            rates = [v for t, v in sec["selection_per_task"].items() if t not in tasks]
            per = [v for t, v in sec["reproduction"]["per_task"].items() if t not in tasks]
            sel.append(statistics.fmean(rates))
            rep.append(sum(v["n_success"] for v in per) / max(sum(v["n"] for v in per), 1))
        parts.append(
            f"{name} selection {100 * statistics.fmean(sel):.1f} %, "
            f"reproduction {100 * statistics.fmean(rep):.1f} %"
        )
    return [
        f"Without {', '.join(sorted(tasks))} (means over the {len(runs)} seeds of the other "
        f"tasks' tests, from each `report.json`): " + "; ".join(parts) + ".",
        "",
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path, help="the sweep's --out folder")
    ap.add_argument("--plots", type=Path, help="copy plots/*.png here and link them")
    ap.add_argument("--first", type=int, help="also plain means over seeds 0 to FIRST-1")
    ap.add_argument("--doc", type=Path, default=Path("docs/results.md"), help="links relative to")
    ap.add_argument(
        "--leave-out",
        action="append",
        default=[],
        metavar="SPEC:TASK",
        help="also selection and reproduction without TASK's tests (repeatable)",
    )
    args = ap.parse_args()
    leave: dict[str, set[str]] = defaultdict(set)
    for item in args.leave_out:
        spec, sep, task = item.partition(":")
        if not sep or not task:
            raise SystemExit(f"--leave-out: expected SPEC:TASK, got {item!r}")
        leave[spec].add(task)
    stats = json.loads((args.folder / "stats.json").read_text())
    runs = load_runs(args.folder)
    lines: list[str] = []
    for spec in sorted(runs):
        counted = {k.split("|")[0]: c["ari"]["n"] for k, c in stats["summary"].items()}
        if counted.get(spec) != len(runs[spec]):
            raise SystemExit(
                f"{spec}: stats.json counts {counted.get(spec)} runs, the folder holds "
                f"{len(runs[spec])}: summarise the sweep again (benchmarks/finish_sweep.py)"
            )
        lines += spec_section(spec, stats, runs[spec])
        if spec in leave:
            lines += left_out(spec, runs[spec], leave[spec])
        if args.first:
            lines += first_seeds(spec, runs[spec], args.first)
    if args.plots is not None:
        args.plots.mkdir(parents=True, exist_ok=True)
        lines += ["### Plots", ""]
        for png in sorted((args.folder / "plots").glob("*.png")):
            shutil.copyfile(png, args.plots / png.name)
            rel = os.path.relpath(args.plots / png.name, args.doc.parent)
            lines += [f"![{png.stem}]({Path(rel).as_posix()})", ""]
    print("\n".join(lines).rstrip() + "\n")


if __name__ == "__main__":
    main()
