"""What finding the default learner's prototypes among a drawn subset costs in selection.

The default learner fits its speech and gesture prototypes (k-medoids under DTW)
and kernel widths on the demonstrations' own perceptions; the DTW matrix of that
fit grows as the square of the demonstrations (56 s for 1000 utterances on one
core). ``PrototypeProjector(max_fit=M)`` finds them among ``M`` drawn instead.
This runs the default learner on random development specs with many
demonstrations per task (``--tasks``, ``--demos``), once with every perception
(exact) and once per ``--caps`` value, on the same replayed demonstrations, and
prints one JSON line per (seed, cap): selection accuracy on the tests, the
grouping's ARI (unchanged: grouping does not see the context), and the seconds of
perception. Then one line per cap with the means and the selection difference to
exact.

Run: ``python benchmarks/perception_subset.py --seeds 0-9 --caps 64 128 256``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from gavagai.cli.sweep import parse_seeds
from gavagai.experiment import collect, evaluate_learner, gesture_prototype_episode, learn
from gavagai.learning import presets
from gavagai.teacher.demos import speech_episode
from gavagai.teacher.generate import NoValidSpec, random_spec


def perceiver(cap: int | None):
    """The default learner's perception with ``max_fit=cap``."""

    def perceive(framings, seed, demos, tests, speech_waves, gesture_episode):
        return presets.default_encoder(framings, seed, max_fit=cap).fit(
            [ep.audio for ep in demos],
            demos[0].sample_rate,
            [ep.gesture for ep in demos if ep.gesture is not None],
        )

    return perceive


def register(caps) -> None:
    for cap in (None, *caps):
        name = f"subset:{cap}"
        if name not in presets.LEARNERS:
            presets.register_learner(name, f"default, max_fit={cap}", perceiver(cap))(
                presets.default_learner
            )


def run_seed(seed: int, args) -> list[dict]:
    spec = random_spec(seed, tasks=args.tasks, demos_per_task=args.demos)
    spec = dataclasses.replace(spec, tests_per_task=args.tests)
    data = collect(spec)
    waves, gest = speech_episode(spec), gesture_prototype_episode(spec)
    rows = []
    for cap in (None, *args.caps):
        t0 = time.perf_counter()
        r = learn(spec, data.demos, data.tests, f"subset:{cap}", waves, gest)
        ev = evaluate_learner(spec, data.demos, data.tests, r)
        row = {"bench": "perception_subset", "seed": seed, "n": len(data.demos), "cap": cap,
               "selection": ev.selection_accuracy, "ari": ev.grouping["ari"],
               "perception_s": round(r.timing_s["perception"], 2),
               "seconds": round(time.perf_counter() - t0, 2)}  # fmt: skip
        print(json.dumps(row), flush=True)
        rows.append(row)
    return rows


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", default="0-9", help="development seeds (0-99)")
    p.add_argument("--tasks", type=int, default=10)
    p.add_argument("--demos", type=int, default=30, help="demonstrations per task")
    p.add_argument("--tests", type=int, default=10, help="test contexts per task")
    p.add_argument("--caps", type=int, nargs="+", default=[64, 128, 256])
    args = p.parse_args()
    register(args.caps)
    rows = []
    for seed in parse_seeds(args.seeds):
        try:
            rows += run_seed(seed, args)
        except NoValidSpec as exc:  # the generator found no spec of this size
            print(json.dumps({"bench": "perception_subset", "seed": seed, "skipped": str(exc)}))
    exact = {r["seed"]: r["selection"] for r in rows if r["cap"] is None}
    for cap in (None, *args.caps):
        mine = [r for r in rows if r["cap"] == cap]
        diff = [r["selection"] - exact[r["seed"]] for r in mine]
        mean = {k: float(np.mean([r[k] for r in mine])) for k in ("selection", "perception_s")}
        print(json.dumps({"bench": "perception_subset_mean", "cap": cap, "seeds": len(mine),
                          **mean, "selection_minus_exact": float(np.mean(diff)),
                          "worst_minus_exact": float(np.min(diff))}))  # fmt: skip


if __name__ == "__main__":
    main()
