"""Why pushes and reaches stay below: how far apart two such tasks' movements end.

For every pair of tasks of one goal-directed kind (two pushes, or two reaches) in a
random experiment, this measures how far apart their demonstrations end, in the
units the default learner's split by end points uses (:func:`end_separation`:
the distance between the two tasks' mean end points over the larger RMS spread of
either task's ends), in each task's true framing, keeping the larger of the two.
It then asks whether the default learner kept the two apart (their demonstrations'
most common groups differ) or merged them.

Policy similarity compares directions (appendix VI-A), and two pushes along one
heading, or two reaches from the same starts to nearby targets, move alike; what
sets them apart is where they end. The learner splits a group by end points only
where the parts lie :data:`~gavagai.learning.context_regroup.ContextRegrouping`
``end_separation`` (5) spreads apart. The figure shows where the merged pairs lie
on that scale.

Prints one JSON line per pair and a summary line; ``--plot FILE`` draws the figure
(``--from OUTPUT`` redraws it from a saved output, with ``--seeds`` for the title).
Run: ``python benchmarks/goal_pairs.py --seeds 1000-1099 --workers 2 --plot P``
(about 10 minutes here; it learns with the default learner only, without
reproductions).
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import sys
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

#: Response kinds whose movements converge on a goal (where they end is the task).
GOAL_KINDS = ("push", "reach")
#: Separations drawn at this value and beyond (reaches to two fixed points end
#: exactly on them: spreads near 0, separations of 1e5-1e7).
CAP = 1000.0


def _ends(demos, framing: str) -> np.ndarray:
    from gavagai.perception.framings import get_framing

    f = get_framing(framing)
    return np.array([f.states(d.hand, d.object0, d.start)[-1, :2] for d in demos])


def _majority(labels: np.ndarray) -> int:
    kept = labels[labels >= 0]
    return Counter(kept.tolist()).most_common(1)[0][0] if len(kept) else -1


def pairs_of(seed: int) -> list[dict]:
    """Every same-kind pair of goal-directed tasks of random experiment ``seed``."""
    os.environ.setdefault("GAVAGAI_WORKERS", "1")
    from gavagai import experiment as ex
    from gavagai.learning.context_regroup import end_separation
    from gavagai.teacher import random_spec

    spec = random_spec(seed)
    goal = [t for t in spec.tasks if t.response.kind in GOAL_KINDS]
    if len(goal) < 2:
        return []
    data = ex.collect(spec)
    waves, gestures = ex.speech_episode(spec), ex.gesture_prototype_episode(spec)
    learner = ex.learn(spec, data.demos, data.tests, "default", waves, gestures).learner
    demos = ex.demonstrations(data.demos)
    task = np.array([ep.task for ep in data.demos])
    labels = np.asarray(learner.labels_)
    rows = []
    for a, b in itertools.combinations(goal, 2):
        if a.response.kind != b.response.kind:
            continue
        ia, ib = np.flatnonzero(task == a.name), np.flatnonzero(task == b.name)
        both = [demos[i] for i in np.concatenate([ia, ib])]
        second = np.arange(len(both)) >= len(ia)
        seps = {f: end_separation(_ends(both, f), second) for f in {a.framing, b.framing}}
        rows.append(
            {
                "seed": seed,
                "kind": a.response.kind,
                "tasks": [a.name, b.name],
                "framings": [a.framing, b.framing],
                "separation": round(max(seps.values()), 3),
                "merged": _majority(labels[ia]) == _majority(labels[ib]) >= 0,
            }
        )
    return rows


def summary(rows: list[dict], threshold: float) -> dict:
    out = {"pairs": len(rows), "threshold": threshold}
    for merged in (True, False):
        sel = [r for r in rows if r["merged"] == merged]
        below = sum(r["separation"] < threshold for r in sel)
        out["merged" if merged else "kept_apart"] = {"pairs": len(sel), "below_threshold": below}
    return out


def plot(rows: list[dict], threshold: float, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rng = np.random.default_rng(0)  # jitter only
    fig, ax = plt.subplots(figsize=(6.6, 3.0), layout="constrained")
    for kind, colour in zip(GOAL_KINDS, ("tab:orange", "tab:blue"), strict=True):
        for merged, y in ((False, 1.0), (True, 0.0)):
            sel = [r for r in rows if r["kind"] == kind and r["merged"] == merged]
            x = np.clip([r["separation"] for r in sel], 0.1, CAP)
            ax.scatter(x, y + rng.uniform(-0.25, 0.25, len(x)), s=14, alpha=0.7, c=colour,
                       label=f"{kind}es" if not merged else None)  # fmt: skip
    ax.axvline(threshold, ls="--", c="0.3", lw=1)
    ax.text(threshold * 1.08, 0.5, f"split by ends\nneeds {threshold:g}", va="center", fontsize=8)
    ax.set_xscale("log")
    ax.set_xticks([0.1, 1, 10, 100, CAP], ["0.1", "1", "10", "100", f"≥ {CAP:g}"])
    ticks = []
    for merged, name in ((True, "merged"), (False, "kept apart")):
        sel = [r for r in rows if r["merged"] == merged]
        below = sum(r["separation"] < threshold for r in sel)
        ticks.append(f"{name}\n{len(sel)} pairs,\n{below} below {threshold:g}")
    ax.set_yticks([0, 1], ticks, fontsize=8)
    ax.set_xlabel("end separation of the two tasks' demonstrations (mean gap / RMS spread)")
    ax.set_title(title, fontsize=9)
    ax.legend(loc="lower right", fontsize=8)
    fig.savefig(path, dpi=150)


def main(argv=None) -> None:
    from gavagai.cli.sweep import parse_seeds
    from gavagai.learning.context_regroup import ContextRegrouping

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", default="1000-1099")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--plot", type=Path)
    p.add_argument("--from", dest="saved", type=Path, help="redraw from this script's output")
    args = p.parse_args(argv)
    rows = []
    if args.saved:
        rows = [r for r in map(json.loads, args.saved.read_text().splitlines()) if "seed" in r]
    else:
        with ProcessPoolExecutor(args.workers) as pool:
            for part in pool.map(pairs_of, parse_seeds(args.seeds)):
                for r in part:
                    print(json.dumps(r), flush=True)
                rows += part
    threshold = ContextRegrouping().end_separation
    print(json.dumps({"summary": summary(rows, threshold), "seeds": args.seeds}), flush=True)
    if args.plot:
        title = f"Pairs of pushes and of reaches, random experiments {args.seeds} (default learner)"
        plot(rows, threshold, args.plot, title)


if __name__ == "__main__":
    main()
