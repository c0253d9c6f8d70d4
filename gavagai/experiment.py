"""An experiment end to end: teacher -> body -> perception -> learning -> reproduction.

:func:`run_experiment` is what ``gavagai run`` calls. Each stage is a function
of arrays from the previous one, so a stage can be rerun or replaced alone.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from gavagai.body.env import make_environment
from gavagai.body.run import BodyRun, replay
from gavagai.learning.learner import GESTURE_PROTOTYPES, SPEECH_PROTOTYPES, Demonstration, Learner
from gavagai.perception.context import ContextEncoder
from gavagai.teacher.demos import Episode, speech_episode
from gavagai.teacher.spec import ExperimentSpec


def perceive_demonstrations(episodes: list[Episode], env) -> dict[str, BodyRun]:
    """Replay every demonstration through the body; store what the body did.

    Episodes that already hold perceived arrays (a dataset replayed before) are
    left as they are. Returns the replays made now (for the tracking report).
    """
    runs = {}
    for ep in episodes:
        if ep.role != "demo" or "hand" in ep.perceived:
            continue
        run = replay(ep.path_t, ep.path_xy, ep.object, env=env, object_contact=ep.object_contact)
        ep.perceived = {
            "t": run.times,
            "hand": run.hand,
            "velocity": run.hand_velocity,
            "object": run.object,
        }
        runs[ep.id] = run
    return runs


def demonstrations(episodes: list[Episode]) -> list[Demonstration]:
    """The learner's view of perceived demonstrations (no task label)."""
    out = []
    for ep in episodes:
        p = ep.perceived
        out.append(
            Demonstration(
                hand=p["hand"],
                velocity=p["velocity"],
                object0=np.asarray(ep.object, float),
                start=np.asarray(ep.start, float),
                duration=float(p["t"][-1] - p["t"][0]),
                object_moved=float(np.linalg.norm(p["object"][-1] - p["object"][0])),
            )
        )
    return out


@dataclass
class LearnerResult:
    variant: str
    encoder: ContextEncoder
    learner: Learner
    demo_contexts: np.ndarray
    test_contexts: np.ndarray
    selected: np.ndarray
    timing_s: dict = field(default_factory=dict)


def learn(
    spec: ExperimentSpec,
    demos: list[Episode],
    tests: list[Episode],
    variant: str,
    speech_waves: list[np.ndarray],
    gesture_episode: list[np.ndarray] | None,
    **learner_kwargs,
) -> LearnerResult:
    """Perception of the context, then the learner, then group selection for the tests.

    The paper learner fits its prototypes on the independent episodes
    (``speech_waves``, ``gesture_episode``). The default learner fits them on what
    it perceived in the demonstrations (their sounds and the gestures made; never
    their labels, never the tests), with kernel widths from those perceptions and
    "no gesture" seen as a hand that did not move (:func:`default_encoder`).
    """
    t0 = time.perf_counter()
    if variant == "paper":
        enc = ContextEncoder(
            SPEECH_PROTOTYPES[variant], GESTURE_PROTOTYPES[variant], spec.framings, spec.seed
        )
        needs_gesture = any(ep.gesture is not None for ep in demos + tests)
        enc.fit(speech_waves, demos[0].sample_rate, gesture_episode if needs_gesture else None)
    else:
        enc = default_encoder(spec.framings, spec.seed).fit(
            [ep.audio for ep in demos],
            demos[0].sample_rate,
            [ep.gesture for ep in demos if ep.gesture is not None],
        )
    cd, ct = enc.transform(demos), enc.transform(tests)
    t1 = time.perf_counter()
    learner = Learner(spec.framings, variant, random_state=spec.seed, **learner_kwargs)
    learner.fit(cd, demonstrations(demos))
    t2 = time.perf_counter()
    selected = learner.select(ct)
    return LearnerResult(
        variant,
        enc,
        learner,
        cd,
        ct,
        selected,
        {"perception": t1 - t0, "learning": t2 - t1},
    )


def default_encoder(framings, seed) -> ContextEncoder:
    """The default learner's context encoder, to be fitted on the demonstrations.

    Prototype counts are upper bounds (every perceived sequence is a prototype when
    there are fewer). The kernel width is the largest distance from a perceived
    sequence to its nearest other one (quantile 1 of the nearest-neighbour
    distances): every perception of a kind the learner saw then lies within one
    width of a prototype. Measured on experiment 2, seeds 0-9, the learner's own
    groups, selection of tasks 1-6: quantile 0.5 0.988, 0.75 0.992, 0.9 0.992,
    1.0 0.996 (docs/learners.md, "Perception").
    """
    return ContextEncoder(
        SPEECH_PROTOTYPES["default"],
        GESTURE_PROTOTYPES["default"],
        framings,
        seed,
        absent_gesture="still",
        width="neighbour",
        quantile=1.0,
        at_most=True,
    )


def make_env(spec: ExperimentSpec):
    return make_environment(spec.control_rate_hz)


# --------------------------------------------------------------------------- the run
@dataclass
class Reproduction:
    test: Episode
    group: int
    run: BodyRun
    success: dict


def _majority_tasks(labels: np.ndarray, truth: list[str]) -> dict[int, str | None]:
    """Group -> the true task most of its members show (None on a tie): for scoring only."""
    out = {}
    for g in sorted(set(labels.tolist()) - {-1}):
        members = [truth[i] for i in np.flatnonzero(labels == g)]
        counts = {t: members.count(t) for t in set(members)}
        best = max(counts.values())
        winners = [t for t, c in counts.items() if c == best]
        out[g] = winners[0] if len(winners) == 1 else None
    return out


def evaluate_learner(spec: ExperimentSpec, demos, tests, result: LearnerResult) -> dict:
    """Grouping, framing and selection scores of one learner against the truth."""
    from gavagai.evaluation import metrics

    truth = [ep.task for ep in demos]
    L = result.learner
    grouping = metrics.grouping_scores(truth, L.labels_)
    true_framings = {t.name: t.framing for t in spec.tasks}
    framing = metrics.framing_accuracy(grouping["group_of_task"], L.group_framings_, true_framings)
    majority = _majority_tasks(L.labels_, truth)
    chosen = [majority.get(int(g)) for g in result.selected]
    correct = [c == ep.task for c, ep in zip(chosen, tests, strict=True)]
    per_task = {
        t.name: float(
            np.mean([c for c, ep in zip(correct, tests, strict=True) if ep.task == t.name])
        )
        for t in spec.tasks
    }
    return {
        "grouping": grouping,
        "framing_accuracy": framing["accuracy"],
        "framing": framing,
        "selection_accuracy": float(np.mean(correct)),
        "selection_per_task": per_task,
        "group_tasks": {str(g): t for g, t in majority.items()},
        "group_framings": list(L.group_framings_),
    }


def reproduce_tests(
    spec, demos, tests, result: LearnerResult, env, progress=None
) -> list[Reproduction]:
    """Closed-loop reproduction of every test context, judged against its true task."""
    from gavagai.evaluation import metrics
    from gavagai.perception.framings import get_framing
    from gavagai.reproduction.reproduce import reproduce

    out = []
    for ep, g in zip(tests, result.selected, strict=True):
        run = reproduce(result.learner, int(g), ep.start, ep.object, env)
        task = spec.task(ep.task)
        f = get_framing(task.framing)
        same_task = [d for d in demos if d.task == ep.task]
        framed_demos = [f.states(d.perceived["hand"], d.object, d.start)[:, :2] for d in same_task]
        success = metrics.reproduction_success(
            task.response,
            ep.start,
            ep.object,
            run.hand,
            run.object,
            demos=framed_demos,
            framed_hand=f.states(run.hand, ep.object, ep.start)[:, :2],
            rate_hz=spec.control_rate_hz,
            task=ep.task,
        )
        out.append(Reproduction(ep, int(g), run, success))
        if progress is not None:
            progress.update(1)
    return out


def run_experiment(
    spec: ExperimentSpec,
    out_dir,
    *,
    video: bool = True,
    show_progress: bool = True,
    dataset=None,
) -> dict:
    """Everything for one spec: dataset, both learners, reproductions, report, figures, videos.

    Output is built in a hidden sibling folder and moved into ``out_dir`` only
    when complete, so an interrupted run leaves no half-written report. With
    ``dataset`` (a folder in the format of :mod:`gavagai.teacher.dataset`), the
    demonstrations and tests are read from it instead of made by the teacher;
    demonstrations not yet replayed through the body are replayed.
    """
    import os
    import shutil
    import tempfile
    from pathlib import Path

    from tqdm import tqdm

    from gavagai.evaluation import report as report_mod
    from gavagai.evaluation.tracking import tracking_report
    from gavagai.teacher.dataset import save_dataset
    from gavagai.teacher.demos import make_episodes

    out_dir = Path(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(dir=out_dir.parent, prefix=f".{out_dir.name}."))
    timing = {}
    try:
        t0 = time.perf_counter()
        if dataset is None:
            demos, tests = make_episodes(spec)
        else:
            from gavagai.teacher.dataset import load_dataset

            episodes = load_dataset(dataset)
            demos = [ep for ep in episodes if ep.role == "demo"]
            tests = [ep for ep in episodes if ep.role == "test"]
            _check_dataset_tasks(spec, episodes, dataset)
        env = make_env(spec)
        n_steps = len(demos) + len(tests) + (len(tests) if video else 0)
        bar = tqdm(
            total=n_steps, desc=spec.name, unit="run", disable=not show_progress, leave=False
        )
        replays = {}
        for ep in demos:
            replays.update(perceive_demonstrations([ep], env))
            bar.update(1)
        timing["teacher_and_replay"] = time.perf_counter() - t0
        save_dataset(demos + tests, work / "dataset")

        t1 = time.perf_counter()
        waves = speech_episode(spec)
        gest_episode = gesture_prototype_episode(spec)
        results = {
            v: learn(spec, demos, tests, v, waves, gest_episode) for v in ("default", "paper")
        }
        timing["perception_and_learning"] = time.perf_counter() - t1
        for v, r in results.items():
            for k, s in r.timing_s.items():
                timing[f"{v}.{k}"] = s
        main = results[spec.learner]
        other = results["paper" if spec.learner == "default" else "default"]

        t2 = time.perf_counter()
        reps = reproduce_tests(spec, demos, tests, main, env, bar)
        timing["reproduction"] = time.perf_counter() - t2
        # The other learner reproduces the same tests too (no videos), so that the
        # report compares reproduction success on the same contexts.
        t2 = time.perf_counter()
        reps_other = reproduce_tests(spec, demos, tests, other, env)
        timing[f"reproduction.{other.variant}"] = time.perf_counter() - t2

        evals = {v: evaluate_learner(spec, demos, tests, r) for v, r in results.items()}
        tracking_replay = tracking_report(replays)
        tracking_repro = tracking_report({rep.test.id: rep.run for rep in reps})

        t3 = time.perf_counter()
        report = report_mod.build_report(
            spec,
            demos,
            tests,
            main,
            other,
            evals,
            reps,
            tracking_replay,
            tracking_repro,
            timing,
            reps_other,
        )
        report["figures"] = report_mod.write_figures(
            work / "figures", spec, demos, tests, main, other, reps, reps_other
        )
        if video:
            report_mod.write_videos(work / "videos", spec, reps, main, bar)
        timing["figures_and_videos"] = time.perf_counter() - t3
        timing["total"] = time.perf_counter() - t0
        report["timing_s"] = {k: round(v, 3) for k, v in timing.items()}
        report_mod.write_report(work, report)
        bar.close()
        # Swap the finished output in.
        if out_dir.exists():
            old = Path(tempfile.mkdtemp(dir=out_dir.parent, prefix=f".{out_dir.name}.old."))
            os.replace(out_dir, old / "x")
            os.replace(work, out_dir)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(work, out_dir)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    return report


def gesture_prototype_episode(spec: ExperimentSpec) -> list[np.ndarray] | None:
    """Gestures of LASA shapes no task uses, for the gesture prototypes (None if no gestures)."""
    used = {t.gesture for t in spec.tasks if t.gesture}
    if not used:
        return None
    from gavagai.teacher.demos import make_gesture, rng_for
    from gavagai.teacher.lasa import lasa_shapes

    others = [s for s in lasa_shapes() if s not in used][:10]
    rng = rng_for(spec.seed, "gesture_episode")
    return [make_gesture(s, rng) for s in others for _ in range(3)]


def _check_dataset_tasks(spec: ExperimentSpec, episodes: list[Episode], source) -> None:
    """The evaluation needs every episode's true task to be one of the spec's."""
    from gavagai.errors import InputError

    names = set(spec.task_names)
    for i, ep in enumerate(episodes):
        if ep.task not in names:
            raise InputError(
                source,
                f"records[{i}].task",
                f"{ep.task!r} is not a task of {spec.name} ({sorted(names)})",
            )
    if not any(ep.role == "test" for ep in episodes):
        raise InputError(source, "records", "no test episode (role 'test') to reproduce")
