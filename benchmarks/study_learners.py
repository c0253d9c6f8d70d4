"""Stage-by-stage comparison of the paper's and the default learner (JSON lines).

Measures, on the same demonstrations, what each of the default's changes buys:

- selection accuracy on the true groups for each selector and speech projection
  (experiment 1, seeds 0-5): the paper's per-dimension Gaussians with 3 speech
  prototypes, the same with 16, the default's shrinkage discriminant with 3 and 16;
- reproduction success with the paper's policy construction and the default's, on
  the default learner's groups (experiments 1 and 2-beyond, seed 0).

Run: ``python benchmarks/study_learners.py`` (about 5 minutes on 2 cores).
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np

from gavagai.experiment import (
    gesture_prototype_episode,
    learn,
    make_env,
    perceive_demonstrations,
    reproduce_tests,
)
from gavagai.learning.selection import DiscriminantSelector, GaussianSelector
from gavagai.perception.context import ContextEncoder
from gavagai.teacher.demos import make_episodes, speech_episode
from gavagai.teacher.spec import load_spec


def selection_study(path: str, seeds=range(6)) -> None:
    base = load_spec(path)
    acc: dict[str, list[float]] = {}
    for seed in seeds:
        spec = dataclasses.replace(base, seed=seed)
        demos, tests = make_episodes(spec)
        index = {t: i for i, t in enumerate(spec.task_names)}
        y = np.array([index[d.task] for d in demos])
        yt = np.array([index[t.task] for t in tests])
        waves, gest = speech_episode(spec), gesture_prototype_episode(spec)
        for k in (3, 16):
            enc = ContextEncoder(k, 3, spec.framings, seed).fit(waves, 22050, gest)
            cd, ct = enc.transform(demos), enc.transform(tests)
            for name, sel in (
                ("gaussian", GaussianSelector()),
                ("discriminant", DiscriminantSelector()),
            ):
                acc.setdefault(f"{name}/{k}", []).append(
                    float((sel.fit(cd, y).predict(ct) == yt).mean())
                )
    for key, values in acc.items():
        selector, k = key.split("/")
        print(
            json.dumps(
                {
                    "study": "selection_on_true_groups",
                    "spec": base.name,
                    "selector": selector,
                    "speech_prototypes": int(k),
                    "mean": round(float(np.mean(values)), 3),
                    "per_seed": values,
                }
            )
        )


def policy_study(path: str, seed: int = 0) -> None:
    spec = dataclasses.replace(load_spec(path), seed=seed)
    demos, tests = make_episodes(spec)
    env = make_env(spec)
    perceive_demonstrations(demos, env)
    waves, gest = speech_episode(spec), gesture_prototype_episode(spec)
    for policy in ("paper", "default"):
        result = learn(spec, demos, tests, "default", waves, gest, policy=policy)
        reps = reproduce_tests(spec, demos, tests, result, env)
        ok = [bool(r.success["success"]) for r in reps]
        per_task = {
            t: f"{sum(o for o, r in zip(ok, reps, strict=False) if r.test.task == t)}/"
            f"{sum(r.test.task == t for r in reps)}"
            for t in spec.task_names
        }
        print(
            json.dumps(
                {
                    "study": "policy_on_default_groups",
                    "spec": spec.name,
                    "seed": seed,
                    "policy": policy,
                    "success": f"{sum(ok)}/{len(ok)}",
                    "per_task": per_task,
                }
            )
        )


if __name__ == "__main__":
    selection_study("experiments/exp1.toml")
    for p in ("experiments/exp1.toml", "experiments/exp2_beyond.toml"):
        policy_study(p)
