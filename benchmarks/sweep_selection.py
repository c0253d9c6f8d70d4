"""Selection and reproduction per seed, with some tasks left out of the means (JSON lines).

``gavagai sweep`` counts every task; experiment 2's task 7 cannot be grouped with
the paper's framings, so the issue's goals are over tasks 1-6. This runs
``run_experiment`` (no video, both learners) for each seed and prints, per
learner, selection and reproduction over all tests and over the tests of the tasks
not named in ``--exclude``, then the means.

Run from the repository root (about 1 minute a seed on 2 cores)::

    PYTHONPATH=. python benchmarks/sweep_selection.py experiments/exp2.toml 0-9 OUT \
        --exclude 7-reach
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

from gavagai.experiment import run_experiment
from gavagai.teacher.spec import load_spec

KEYS = ("ari", "tasks", "sel_all", "sel_kept", "rep_all", "rep_kept")


def summary(r: dict, exclude: set[str]) -> dict:
    """One learner's figures from its part of the report."""
    keep = [x for x in r["reproduction"]["runs"] if x["task"] not in exclude]
    return {
        "ari": round(r["grouping"]["ari"], 3),
        "tasks": r["grouping"]["tasks_recovered"],
        "sel_all": round(r["selection_accuracy"], 3),
        "sel_kept": round(float(np.mean([x["group_task"] == x["task"] for x in keep])), 3),
        "rep_all": round(r["reproduction"]["success_rate"], 3),
        "rep_kept": round(float(np.mean([bool(x["success"]) for x in keep])), 3),
        "sel_per_task": {k: round(v, 2) for k, v in r["selection_per_task"].items()},
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("spec")
    ap.add_argument("seeds", help="e.g. 0-9")
    ap.add_argument("out", type=Path)
    ap.add_argument("--exclude", nargs="*", default=[])
    args = ap.parse_args()
    spec = load_spec(args.spec)
    a, b = map(int, args.seeds.split("-"))
    rows = []
    for seed in range(a, b + 1):
        s = dataclasses.replace(spec, seed=seed)
        rep = run_experiment(s, args.out / f"seed_{seed}", video=False, show_progress=False)
        other = "paper" if s.learner == "default" else "default"
        row = {"seed": seed, s.learner: summary(rep, set(args.exclude))}
        row[other] = summary(rep[other], set(args.exclude))
        rows.append(row)
        print(json.dumps(row), flush=True)
    for name in ("default", "paper"):
        means = {k: round(float(np.mean([r[name][k] for r in rows])), 4) for k in KEYS}
        print(json.dumps({"learner": name, "mean": means}), flush=True)


if __name__ == "__main__":
    main()
