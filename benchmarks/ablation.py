"""Ablation of the default learner: each change alone, on the same demonstrations.

The default learner differs from the paper's in seven parts (``docs/learners.md``):
perception (prototypes and widths from the demonstrations' own sounds and
gestures), the similarity's symmetrisation (max instead of min) and its gap
(``max_gap``), the grouping (agglomerative with a gap test instead of Algorithm 1;
it alone can see goals, contact and where pushes send the object, keep cohesive
parts apart, adopt a left-out demonstration and move a stray one, six more
changes), the regrouping by the context (split and join groups by their contexts
and end points; it works on any grouping's groups), the selector (shrinkage
discriminant instead of per-dimension Gaussians) and the policy recipe.
Each change is applied alone to the paper learner (``paper+X``) and removed alone
from the default (``default-X``); every configuration learns from the same
replayed demonstrations and reproduces the same tests of each run.

Prints one JSON line per (spec, seed, configuration), then one per (set,
configuration) with the means; ``--markdown FILE`` writes the table for
``docs/learners.md``. Runs specs in parallel (``--workers``), each run's
configurations serially in one process (the replays are shared).

Run: ``python benchmarks/ablation.py [--exp1 0-9] [--exp2 0-9] [--random 1000-1019]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import multiprocessing as mp
from collections import defaultdict
from pathlib import Path

import numpy as np

from gavagai.cli.sweep import parse_seeds
from gavagai.experiment import (
    collect,
    evaluate_learner,
    gesture_prototype_episode,
    learn,
    reproduce_tests,
)
from gavagai.learning.context_regroup import ContextRegrouping
from gavagai.learning.grouping import DefaultGrouping, PaperGrouping
from gavagai.learning.learner import Learner
from gavagai.learning.policy import PolicyRecipe
from gavagai.learning.presets import (
    LEARNERS,
    default_perceive,
    paper_perceive,
    register_learner,
)
from gavagai.learning.selection import DiscriminantSelector, GaussianSelector
from gavagai.learning.similarity import Similarity
from gavagai.teacher.demos import speech_episode
from gavagai.teacher.generate import random_spec
from gavagai.teacher.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]

#: The paper learner's parts and the default's, by change.
PAPER = {
    "perception": False,
    "max_symmetrisation": False,
    "gap": False,
    "grouping": False,
    "goals": False,
    "contact": False,
    "effects": False,
    "cohesion": False,
    "regroup": False,
    "adopt": False,
    "reassign": False,
    "selector": False,
    "policy": False,
}
DEFAULT = dict.fromkeys(PAPER, True)
#: Changes that exist only with the default grouping (applied with it; adoption
#: and reassignment need its pair similarities).
INSIDE_GROUPING = ("goals", "contact", "effects", "cohesion", "adopt", "reassign")


def configurations() -> dict[str, dict[str, bool]]:
    out = {"paper": PAPER, "default": DEFAULT}
    for change in PAPER:
        if change not in INSIDE_GROUPING:
            on = {**PAPER, change: True}
            if change == "grouping":  # the default grouping as the default uses it
                on |= {c: DEFAULT[c] for c in INSIDE_GROUPING}
            out[f"paper+{change}"] = on
        out[f"default-{change}"] = {**DEFAULT, change: False}
    # The fewest changes the paper's own results need (docs/learners.md): the policy
    # with one context-side change, then with both.
    for extra in (("selector",), ("perception",), ("selector", "perception")):
        parts = {**PAPER, "policy": True} | dict.fromkeys(extra, True)
        out["paper+policy+" + "+".join(extra)] = parts
    # A candidate change, measured on development seeds before any use.
    for ratio in (2, 4, 8):
        out[f"default+track_separation_{ratio}"] = {**DEFAULT, "track_separation": ratio}
    return out


def build(parts: dict[str, bool]):
    """A learner factory for ``parts`` (the registry's factory signature)."""

    def make(framings, random_state=None) -> Learner:
        return Learner(
            framings,
            similarity=Similarity(
                "max" if parts["max_symmetrisation"] else "min", 0.5 if parts["gap"] else None
            ),
            grouping=DefaultGrouping(
                track_separation=parts.get("track_separation"),
                **({} if parts["cohesion"] else {"cohesion": None}),  # on: its default
            )
            if parts["grouping"]
            else PaperGrouping(),
            selector=DiscriminantSelector() if parts["selector"] else GaussianSelector(),
            policy=PolicyRecipe() if parts["policy"] else PolicyRecipe.paper(20, 2),
            goals=parts["goals"],
            contact=parts["contact"],
            regroup=ContextRegrouping() if parts["regroup"] else None,
            adopt=parts["adopt"] and parts["grouping"],
            reassign=parts["reassign"] and parts["grouping"],
            effects=parts["effects"] and parts["grouping"],
            random_state=random_state,
        )

    return make


def register_all() -> None:
    for name, parts in configurations().items():
        key = f"ablation:{name}"
        if key not in LEARNERS:
            perceive = default_perceive if parts["perception"] else paper_perceive
            register_learner(key, name, perceive)(build(parts))


register_all()  # at import: worker processes import this module too


def spec_for(kind: str, seed: int):
    if kind == "random":
        return random_spec(seed)
    return dataclasses.replace(load_spec(ROOT / "experiments" / f"{kind}.toml"), seed=seed)


def run_one(job: tuple[str, int, tuple[str, ...] | None]) -> list[dict]:
    kind, seed, only = job
    spec = spec_for(kind, seed)
    data = collect(spec)
    waves, gest = speech_episode(spec), gesture_prototype_episode(spec)
    rows = []
    for name in only or configurations():
        r = learn(spec, data.demos, data.tests, f"ablation:{name}", waves, gest)
        ev = evaluate_learner(spec, data.demos, data.tests, r)
        reps = reproduce_tests(spec, data.demos, data.tests, r, data.env)
        per_task = ev.grouping["per_task"]
        ok = [(x.test.task, bool(x.success["success"])) for x in reps]
        rows.append(
            {
                "set": "random-dev" if kind == "random" and seed < 1000 else kind,
                "seed": seed,
                "config": name,
                "ari": ev.grouping["ari"],
                "tasks_recovered": float(np.mean(list(per_task.values()))),
                "per_task_recovered": per_task,
                "per_task_selection": ev.selection_per_task,
                "per_task_reproduction": {
                    t: float(np.mean([s for task, s in ok if task == t])) for t in per_task
                },
                "selection": ev.selection_accuracy,
                "reproduction": float(np.mean([bool(x.success["success"]) for x in reps])),
                "n_reproductions_ok": int(sum(bool(x.success["success"]) for x in reps)),
                "n_reproductions": len(reps),
            }
        )
    return rows


METRICS = ("ari", "tasks_recovered", "selection", "reproduction")


def summarise(rows: list[dict]) -> list[dict]:
    acc = defaultdict(list)
    for r in rows:
        acc[(r["set"], r["config"])].append(r)
    out = []
    for (kind, config), rs in acc.items():
        out.append(
            {"set": kind, "config": config, "n_runs": len(rs)}
            | {m: float(np.mean([r[m] for r in rs if r[m] is not None])) for m in METRICS}
        )
    return out


def markdown(summary: list[dict]) -> str:
    sets = sorted(dict.fromkeys(s["set"] for s in summary))
    configs = list(configurations())
    cell = {(s["set"], s["config"]): s for s in summary}
    head = "| configuration | " + " | ".join(f"{k}: ARI / tasks / sel / repro" for k in sets)
    lines = [head + " |", "|---|" + "---|" * len(sets)]
    for c in configs:
        vals = []
        for k in sets:
            s = cell.get((k, c))
            vals.append("-" if s is None else " / ".join(f"{s[m]:.2f}" for m in METRICS))
        lines.append(f"| {c} | " + " | ".join(vals) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--exp1", default="0-9")
    ap.add_argument("--exp2", default="0-9")
    ap.add_argument("--random", default="1000-1019")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--markdown", type=Path)
    ap.add_argument("--jsonl", type=Path, help="also append every row to this file")
    ap.add_argument("--configs", help="comma-separated configuration names (default: all)")
    ap.add_argument("--from-jsonl", type=Path, nargs="+", help="only summarise rows written before")
    args = ap.parse_args()
    if args.from_jsonl:
        rows = [json.loads(line) for f in args.from_jsonl for line in f.open()]
        return report(rows, args.markdown)
    only = tuple(args.configs.split(",")) if args.configs else None
    unknown = set(only or ()) - set(configurations())
    if unknown:
        ap.error(f"unknown configurations {sorted(unknown)}; known: {list(configurations())}")
    sets = [k for k in ("exp1", "exp2", "random") if getattr(args, k)]
    jobs = [(k, s, only) for k in sets for s in parse_seeds(getattr(args, k))]
    rows = []
    ctx = mp.get_context("forkserver")
    with ctx.Pool(args.workers) as pool:
        for out in pool.imap(run_one, jobs):
            for r in out:
                print(json.dumps(r), flush=True)
                if args.jsonl:
                    with args.jsonl.open("a") as f:
                        f.write(json.dumps(r) + "\n")
            rows += out
    report(rows, args.markdown)


def report(rows: list[dict], markdown_path: Path | None) -> None:
    summary = summarise(rows)
    for s in summary:
        print(json.dumps({"summary": s}))
    if markdown_path:
        markdown_path.write_text(markdown(summary))


if __name__ == "__main__":
    main()
