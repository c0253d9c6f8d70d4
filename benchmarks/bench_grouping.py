"""Benchmark of policy similarity and grouping: speed and quality, as JSON lines.

Run ``python3 benchmarks/bench_grouping.py`` (about a minute on 2 cores). Each line
is one JSON object:

* ``similarity_time`` / ``grouping_time``: seconds for N = 20, 28, 50 (F = 5), 100.
* ``quality``: paper vs default grouping on synthetic experiment-1-like and
  experiment-2-like demonstrations over seeds 0-9 (ARI, tasks recovered exactly,
  framings right on recovered groups; for experiment 2 also what became of task 7
  and ``paper_outcome_frac``, the share of seeds with the paper's own result:
  tasks 1-6 grouped exactly and task 7 left ungrouped).
* ``ablation``: the readings of Algorithm 1 that do not work, and the default's
  sensitivity to ``theta`` and ``alpha``.
* ``scaling_8_per_task`` / ``scaling_16_per_task``: the same with more
  demonstrations per task (fewer seeds).

The demonstrations are kinematic only (no physics), shaped after sections IV.A and
IV.B of Cederborg & Oudeyer (2013): 4 demonstrations per task at 20 Hz, sizes
+-10%, speeds 0.6-1.4 units/s with a raised-cosine start and stop and 0.3 s of rest
at both ends, a smooth path-noise field of 0.03 units along the arc length and
0.002 units of sensor noise; the hand starts near (0, -1.4) and first reaches the
figure (entering it near the point closest to the start, +-1/6 of a lap).
"""

from __future__ import annotations

import json
import time

import numpy as np
from sklearn.metrics import adjusted_rand_score

from gavagai.learning.grouping import DefaultGrouping, PaperGrouping, tasks_recovered
from gavagai.learning.similarity import similarity_tensor

DT = 0.05  # 20 Hz


# ----------------------------------------------------------------------------------
# Synthetic demonstrations
# ----------------------------------------------------------------------------------
def _trace(points, rng, speed, noise, rest=0.3, ramp=0.4, corr=0.3):
    """Sample a polyline at 20 Hz with a human-like speed profile and path noise."""
    pts = np.asarray(points, float)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    length = s[-1]
    duration = length / speed + ramp
    t = np.arange(0.0, duration + DT / 2, DT)
    prof = speed * (1 + 0.1 * np.sin(2 * np.pi * 0.3 * t + rng.uniform(0, 2 * np.pi)))
    r = np.clip(np.minimum(t, duration - t) / ramp, 0.0, 1.0)
    prof = prof * 0.5 * (1 - np.cos(np.pi * r))
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (prof[1:] + prof[:-1]) * DT)])
    n_rest = int(rest / DT)
    sv = np.concatenate([np.zeros(n_rest), cum / cum[-1] * length, np.full(n_rest, length)])
    xy = np.column_stack([np.interp(sv, s, pts[:, 0]), np.interp(sv, s, pts[:, 1])])
    # Path noise as a smooth random field of arc length: no motion while at rest.
    grid = np.arange(-3 * corr, length + 3 * corr + 0.01, 0.02)
    white = rng.standard_normal((len(grid), 2))
    half = int(3 * corr / 0.02)
    kernel = np.exp(-0.5 * (np.arange(-half, half + 1) * 0.02 / corr) ** 2)
    kernel /= np.sqrt(np.sum(kernel**2))
    field = noise * np.column_stack([np.convolve(white[:, i], kernel, mode="same") for i in (0, 1)])
    return xy + np.column_stack([np.interp(sv, grid, field[:, i]) for i in (0, 1)])


def _demo(path, start, rng, noise=0.03):
    speed = rng.uniform(0.6, 1.4)
    xy = _trace(np.vstack([start, path]), rng, speed, noise)
    xy = xy + 0.002 * rng.standard_normal(xy.shape)
    return xy, np.gradient(xy, DT, axis=0)


def _circle(center, radius, start, rng, laps, n=60):
    """Counter-clockwise circle entered near the point closest to the start."""
    d = np.asarray(start) - center
    phase = np.arctan2(d[1], d[0]) + rng.uniform(-np.pi / 3, np.pi / 3)
    a = phase + np.linspace(0, 2 * np.pi * laps, int(n * laps) + 1)
    return np.asarray(center) + radius * np.column_stack([np.cos(a), np.sin(a)])


def _polygon(vertices, laps, start, rng):
    """Closed polygon with rounded corners (two Chaikin passes), entered near the start."""
    v = np.asarray(vertices, float)
    for _ in range(2):
        nxt = np.roll(v, -1, axis=0)
        v = np.stack([0.75 * v + 0.25 * nxt, 0.25 * v + 0.75 * nxt], axis=1).reshape(-1, 2)
    nv = len(v)
    j = int(np.argmin(np.linalg.norm(v - start, axis=1))) + int(rng.integers(-nv // 6, nv // 6 + 1))
    v = np.roll(v, -j, axis=0)
    return v[np.arange(int(nv * laps) + 1) % nv]


def experiment1(seed: int, per_task: int = 4):
    """Five tasks of section IV.A; framings 0 = robot, 1 = object, 2 = robot+object."""
    rng = np.random.default_rng(seed)
    demos = []
    for task in range(5):
        for _ in range(per_task):
            start = np.array([rng.uniform(-0.25, 0.25), rng.uniform(-1.5, -1.25)])
            size = rng.uniform(0.9, 1.1)
            if task == 0:  # a) "flower": circle counter-clockwise around the object
                obj = np.array([rng.uniform(-1, 1), rng.uniform(1, 2)])
                path = _circle(obj, 0.6 * size, start, rng, 1.5)
            elif task == 1:  # b) "triangle": clockwise, left of the robot
                obj = np.array([rng.uniform(-1, 1), rng.uniform(1, 2)])
                ang = np.pi / 2 - np.arange(3) * 2 * np.pi / 3
                verts = np.array([-1.6, 0.2]) + 0.9 * size * np.column_stack(
                    [np.cos(ang), np.sin(ang)]
                )
                path = _polygon(verts, 2.0, start, rng)
            elif task == 2:  # c) "point": big square clockwise
                obj = np.array([rng.uniform(-1, 1), rng.uniform(1, 2)])
                verts = np.array([0.0, 0.4]) + 1.3 * size * np.array(
                    [[-1, 1], [1, 1], [1, -1], [-1, -1]]
                )
                path = _polygon(verts, 1.25, start, rng)
            elif task == 3:  # d) small square counter-clockwise, bottom-right corner at object
                obj = np.array([rng.uniform(-1, -0.25), rng.uniform(-1.25, -0.5)])
                s = 0.6 * size
                path = _polygon(obj + np.array([[0, 0], [0, s], [-s, s], [-s, 0]]), 2.0, start, rng)
            else:  # e) circle counter-clockwise around (0, 0)
                obj = np.array([rng.uniform(0.25, 2), rng.uniform(-1.25, -0.5)])
                path = _circle(np.zeros(2), 0.9 * size, start, rng, 1.5)
            xy, vel = _demo(path, start, rng)
            demos.append((xy, vel, obj, task))
    states = [
        [d[0] for d in demos],
        [d[0] - d[2] for d in demos],
        [np.hstack([d[0], d[0] - d[2]]) for d in demos],
    ]
    velocities = [[d[1] for d in demos]] * 3
    labels = np.array([d[3] for d in demos])
    return states, velocities, labels, np.array([1, 0, 0, 1, 0])


def experiment2(seed: int, per_task: int = 4):
    """Seven tasks of section IV.B; framings 0 = robot, 1 = object, 2 = hand start."""
    rng = np.random.default_rng(seed)
    demos = []
    for task in range(7):
        base = rng.uniform(0, 2 * np.pi)
        for i in range(per_task):
            start = np.array([rng.uniform(-0.5, 0.5), rng.uniform(-1.5, -1.0)])
            obj = np.array([rng.uniform(-1, 1), rng.uniform(0.5, 1.5)])
            size = rng.uniform(0.9, 1.1)
            if task == 0:  # 1) L from the start position
                path = start + size * np.array([[0, 0], [0, -0.9], [0.6, -0.9]])
            elif task == 1:  # 2) R-like hooked shape
                a = np.linspace(np.pi / 2, -np.pi / 2, 12)
                bump = np.column_stack([0.3 * np.cos(a), 0.6 + 0.3 * np.sin(a)])
                path = start + size * np.vstack([[0, 0], [0, 0.9], bump, [0.5, 0]])
            elif task == 2:  # 3) W
                path = start + size * np.array(
                    [[0, 0], [0.25, -0.7], [0.5, 0], [0.75, -0.7], [1.0, 0]]
                )
            elif task == 3:  # 4) circle around (0, 0)
                path = _circle(np.zeros(2), 0.9 * size, start, rng, 2.0)
            elif task == 4:  # 5) square, lower-left corner at the object
                s = 0.7 * size
                path = _polygon(obj + np.array([[0, 0], [s, 0], [s, s], [0, s]]), 1.25, start, rng)
            elif task == 5:  # 6) push: go to the left of the object, push it right
                path = np.array([obj - np.array([0.3, 0.0]), obj + np.array([0.5 * size, 0.0])])
            else:  # 7) reach (0, 0) from far away, four well-spread directions
                ang = base + i * np.pi / 2 + rng.uniform(-0.25, 0.25)
                start = 2.2 * size * np.array([np.cos(ang), np.sin(ang)])
                path = np.zeros((1, 2))
            xy, vel = _demo(path, start, rng)
            demos.append((xy, vel, obj, start, task))
    states = [[d[0] for d in demos], [d[0] - d[2] for d in demos], [d[0] - d[3] for d in demos]]
    velocities = [[d[1] for d in demos]] * 3
    labels = np.array([d[4] for d in demos])
    return states, velocities, labels, np.array([2, 2, 2, 0, 1, 1, 0])


def five_framings(seed: int, per_task: int):
    """Experiment-1 tasks seen in 5 framings, two of them rotated (velocities too)."""
    states, velocities, labels, _ = experiment1(seed, per_task)
    rot = np.array([[0.0, -1.0], [1.0, 0.0]])
    starts = [s[0] for s in states[0]]
    states = [
        *states,
        [s - s0 for s, s0 in zip(states[0], starts, strict=True)],
        [s @ rot.T for s in states[1]],
    ]
    velocities = [*velocities, velocities[0], [v @ rot.T for v in velocities[0]]]
    return states, velocities, labels


# ----------------------------------------------------------------------------------
# Measurements
# ----------------------------------------------------------------------------------
def emit(record: dict) -> None:
    print(json.dumps(record), flush=True)


def best_time(fn, repeats: int = 3) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def timings() -> None:
    cases = [
        (20, lambda: experiment1(0)[:2]),
        (28, lambda: experiment2(0)[:2]),
        (50, lambda: five_framings(0, 10)[:2]),
        (100, lambda: experiment1(0, per_task=20)[:2]),
    ]
    for n, make in cases:
        states, velocities = make()
        mean_len = float(np.mean([len(s) for s in states[0]]))
        repeats = 1 if n >= 100 else 3
        t_sim = best_time(lambda s=states, v=velocities: similarity_tensor(s, v, "max"), repeats)
        emit(
            {
                "bench": "similarity_time",
                "N": n,
                "F": len(states),
                "mean_T": round(mean_len, 1),
                "seconds": round(t_sim, 3),
            }
        )
        delta = similarity_tensor(states, velocities, "max")
        for name, est in [("paper", PaperGrouping(random_state=0)), ("default", DefaultGrouping())]:
            t = best_time(lambda e=est, d=delta: e.fit(d), repeats)
            emit({"bench": "grouping_time", "method": name, "N": n, "seconds": round(t, 3)})


def _framing_right(labels_true, est, true_framing) -> list[bool]:
    out = []
    for g in range(est.n_groups_):
        members = est.labels_ == g
        tasks = np.unique(labels_true[members])
        if len(tasks) == 1 and np.array_equal(labels_true == tasks[0], members):
            out.append(bool(est.framings_[g] == true_framing[tasks[0]]))
    return out


def quality(datasets: dict, experiment: str, symmetrize: str, methods: dict, kind: str) -> None:
    for name, make in methods.items():
        ari, rec, right, t7_ungrouped, t7_glued, rec_without_t7 = [], [], [], [], [], []
        paper_outcome = []
        for seed, (delta, labels, true_framing) in datasets[(experiment, symmetrize)].items():
            est = make(seed).fit(delta)
            ari.append(adjusted_rand_score(labels, est.labels_))
            rec.append(tasks_recovered(labels, est.labels_))
            right += _framing_right(labels, est, true_framing)
            if experiment == "exp2" and (labels == 6).sum() == 4:
                t7 = labels == 6
                t7_ungrouped.append(bool(np.all(est.labels_[t7] == -1)))
                t7_glued.append(float(np.mean(est.labels_[t7] >= 0)))
                rec_without_t7.append(tasks_recovered(labels[~t7], est.labels_[~t7]))
                # The outcome the paper reports: tasks 1-6 exact, task 7 left out.
                paper_outcome.append(rec[-1] == 6 and t7_ungrouped[-1])
        n_tasks = len(np.unique(labels))
        record = {
            "bench": kind,
            "experiment": experiment,
            "symmetrize": symmetrize,
            "method": name,
            "ari_mean": round(float(np.mean(ari)), 3),
            "tasks_recovered_mean": round(float(np.mean(rec)), 2),
            "n_tasks": n_tasks,
            "all_recovered_frac": round(float(np.mean(np.array(rec) == n_tasks)), 2),
            "framing_right_on_recovered": round(float(np.mean(right)), 3) if right else None,
            "tasks_recovered_per_seed": rec,
        }
        if t7_ungrouped:
            record["paper_outcome_frac"] = round(float(np.mean(paper_outcome)), 2)
            record["task7_all_ungrouped_frac"] = round(float(np.mean(t7_ungrouped)), 2)
            record["task7_demos_grouped_frac"] = round(float(np.mean(t7_glued)), 3)
            record["tasks_1_6_recovered_ignoring_task7_mean"] = round(
                float(np.mean(rec_without_t7)), 2
            )
        emit(record)


def scaling(complexity: dict) -> None:
    """Quality as the number of demonstrations per task grows (fewer seeds)."""
    for experiment, gen, per_task, seeds in [
        ("exp1", experiment1, 8, 5),
        ("exp1", experiment1, 16, 3),
        ("exp2", experiment2, 8, 5),
    ]:
        datasets: dict = {}
        for seed in range(seeds):
            states, velocities, labels, true_framing = gen(seed, per_task=per_task)
            for sym in ("min", "max"):
                delta = similarity_tensor(states, velocities, sym)
                datasets.setdefault((experiment, sym), {})[seed] = (delta, labels, true_framing)
        for sym in ("min", "max"):
            methods = {
                "paper": lambda s: PaperGrouping(random_state=s),
                "default": lambda s: DefaultGrouping(),
                "default_without_gap_test": lambda s: DefaultGrouping(alpha=0.0),
            }
            quality(datasets, experiment, sym, methods, f"scaling_{per_task}_per_task")


def main() -> None:
    t0 = time.perf_counter()
    timings()
    datasets: dict = {}
    for experiment, gen in [("exp1", experiment1), ("exp2", experiment2)]:
        for seed in range(10):
            states, velocities, labels, true_framing = gen(seed)
            for sym in ("min", "max"):
                delta = similarity_tensor(states, velocities, sym)
                datasets.setdefault((experiment, sym), {})[seed] = (delta, labels, true_framing)
    complexity = {"exp1": [0, 1, 2], "exp2": [0, 1, 1]}
    for experiment in ("exp1", "exp2"):
        for sym in ("min", "max"):
            methods = {
                "paper": lambda s: PaperGrouping(random_state=s),
                "default": lambda s: DefaultGrouping(),
                "default+complexity": lambda s, e=experiment: DefaultGrouping(
                    framing_complexity=complexity[e]
                ),
            }
            quality(datasets, experiment, sym, methods, "quality")
    ablations = {
        "paper_printed_update": lambda s: PaperGrouping(random_state=s, update="printed"),
        "paper_without_few_types_step": lambda s: PaperGrouping(random_state=s, prefer_few=False),
        "default_without_gap_test": lambda s: DefaultGrouping(alpha=0.0),
        "default_alpha_0.05": lambda s: DefaultGrouping(alpha=0.05),
        "default_theta_0.4": lambda s: DefaultGrouping(theta=0.4),
        "default_theta_0.6": lambda s: DefaultGrouping(theta=0.6),
    }
    for experiment in ("exp1", "exp2"):
        for sym in ("min", "max"):
            quality(datasets, experiment, sym, ablations, "ablation")
    scaling(complexity)
    emit({"bench": "total_time", "seconds": round(time.perf_counter() - t0, 1)})


if __name__ == "__main__":
    main()
