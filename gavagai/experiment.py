"""An experiment end to end: teacher -> body -> perception -> learning -> reproduction.

:func:`run_experiment` is what ``gavagai run`` calls. Each stage is a function
of arrays from the previous one, so a stage can be rerun or replaced alone.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from gavagai.body.env import make_environment
from gavagai.body.run import BodyRun
from gavagai.errors import InputError
from gavagai.learning.learner import Demonstration, Learner, NoGroupFound
from gavagai.learning.presets import get_learner, make_learner
from gavagai.perception.channels import observe
from gavagai.perception.context import ContextEncoder
from gavagai.teacher.demos import Episode, Percept, speech_episode
from gavagai.teacher.spec import ExperimentSpec


def perceive_demonstrations(episodes: list[Episode], env) -> dict[str, BodyRun]:
    """Replay every demonstration through the body; store what the body did.

    Episodes that already hold perceived arrays (a dataset replayed before) are
    left as they are. Returns the replays made now (for the tracking report).
    The replays run in worker processes (:func:`gavagai.body.batch.run_all`):
    the same runs as one after the other on ``env``.
    """
    from gavagai.body.batch import Replay, run_all

    todo = [ep for ep in episodes if ep.role == "demo" and ep.perceived is None]
    jobs = [Replay(ep.path_t, ep.path_xy, ep.object, ep.object_contact) for ep in todo]
    runs = {}
    for ep, run in zip(todo, run_all(jobs, env), strict=True):
        ep.perceived = Percept.of_run(run)
        runs[ep.id] = run
    return runs


def demonstrations(episodes: list[Episode]) -> list[Demonstration]:
    """The learner's view of perceived demonstrations (no task label)."""
    out = []
    for ep in episodes:
        p = ep.perceived
        shift = np.asarray(p.object[-1] - p.object[0], float)
        out.append(
            Demonstration(
                hand=p.hand,
                velocity=p.velocity,
                object0=np.asarray(ep.object, float),
                start=np.asarray(ep.start, float),
                duration=float(p.t[-1] - p.t[0]),
                object_moved=float(np.linalg.norm(shift)),
                object_shift=shift,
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

    How a learner perceives is its preset's (:mod:`gavagai.learning.presets`): the
    paper learner fits its prototypes on the independent episodes (``speech_waves``,
    ``gesture_episode``); the default learner on what it perceived in the
    demonstrations (never their labels, never the tests).
    """
    t0 = time.perf_counter()
    preset = get_learner(variant)
    # The learner's side sees Observations only: no task field, by type.
    seen_demos, seen_tests = [observe(ep) for ep in demos], [observe(ep) for ep in tests]
    enc = preset.perceive(
        spec.framings, spec.seed, seen_demos, seen_tests, speech_waves, gesture_episode
    )
    cd, ct = enc.transform(seen_demos), enc.transform(seen_tests)
    t1 = time.perf_counter()
    learner = make_learner(variant, spec.framings, spec.seed, **learner_kwargs)
    learner.fit(cd, demonstrations(demos), channels=list(enc.columns_.values()))
    t2 = time.perf_counter()
    selected = learner.select(ct) if len(tests) else np.zeros(0, int)  # tests_per_task = 0
    return LearnerResult(
        variant,
        enc,
        learner,
        cd,
        ct,
        selected,
        {"perception": t1 - t0, "learning": t2 - t1},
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


@dataclass(frozen=True)
class LearnerEvaluation:
    """One learner's grouping, framings and selections scored against the true tasks.

    ``group_tasks`` maps a group (as a string, the JSON key) to its majority task
    (None: a tie; tasks that share a policy and a group are one, named ``"a = b"``);
    ``group_framings`` is the framing chosen for each group.
    """

    grouping: dict
    framing_accuracy: float
    framing: dict
    selection_accuracy: float | None
    selection_per_task: dict[str, float | None]
    group_tasks: dict[str, str | None]
    group_framings: list[str]


def evaluate_learner(
    spec: ExperimentSpec, demos, tests, result: LearnerResult
) -> LearnerEvaluation:
    """Grouping, framing and selection scores of one learner against the truth."""
    from gavagai.evaluation import metrics

    # Tasks that ask for the same policy (metrics.policy_classes) may share a group
    # or not; selecting a group of the test's policy class is right either way.
    classes = metrics.policy_classes(spec.tasks)
    truth = [ep.task for ep in demos]
    L = result.learner
    grouping = metrics.grouping_scores(truth, L.labels_, classes)
    true_framings = {t.name: t.framing for t in spec.tasks}
    framing = metrics.framing_accuracy(
        grouping["group_of_task"],
        L.group_framings_,
        true_framings,
        metrics.equivalent_framings(spec.tasks),
    )
    scored_as = grouping["scored_as"]
    majority = metrics.majority_tasks(L.labels_, [scored_as[t] for t in truth])
    class_of = {label: classes[t] for t, label in scored_as.items()}
    chosen = [majority.get(int(g)) for g in result.selected]
    correct = [
        c is not None and class_of[c] == classes[ep.task]
        for c, ep in zip(chosen, tests, strict=True)
    ]
    per_task = {
        t.name: _mean([c for c, ep in zip(correct, tests, strict=True) if ep.task == t.name])
        for t in spec.tasks
    }
    return LearnerEvaluation(
        grouping=grouping,
        framing_accuracy=framing["accuracy"],
        framing=framing,
        selection_accuracy=_mean(correct),
        selection_per_task=per_task,
        group_tasks={str(g): t for g, t in majority.items()},
        group_framings=list(L.group_framings_),
    )


def _mean(values: list) -> float | None:
    """The mean, or None where there is nothing to average (``tests_per_task = 0``)."""
    return float(np.mean(values)) if len(values) else None


def _judge(spec, task, ep: Episode, demos, run: BodyRun) -> dict:
    """Task success of one reproduction, judged in the task's true framing."""
    from gavagai.evaluation import metrics
    from gavagai.perception.framings import get_framing

    f = get_framing(task.framing)
    same_task = [d for d in demos if d.task == ep.task]
    framed_demos = [f.states(d.perceived.hand, d.object, d.start)[:, :2] for d in same_task]
    return metrics.reproduction_success(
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


def reproduce_tests(
    spec, demos, tests, result: LearnerResult, env, progress=None
) -> list[Reproduction]:
    """Closed-loop reproduction of every test context, judged against its true task.

    The closed loops run in worker processes, each sent its group's policy by
    value (:func:`gavagai.reproduction.reproduce.reproduction`): the same runs as
    one after the other on ``env``.
    """
    from gavagai.body.batch import run_all
    from gavagai.evaluation import metrics
    from gavagai.reproduction.reproduce import reproduction

    groups = [int(g) for g in result.selected]
    jobs = [
        reproduction(result.learner, g, ep.start, ep.object)
        for ep, g in zip(tests, groups, strict=True)
    ]
    out = []
    for ep, g, run in zip(tests, groups, run_all(jobs, env), strict=True):
        task = spec.task(ep.task)
        if run.failure is not None:
            success = metrics.body_failure(ep.task, task.response.kind, run.failure)
        else:
            success = _judge(spec, task, ep, demos, run)
        out.append(Reproduction(ep, g, run, success))
        if progress is not None:
            progress.update(1)
    return out


def learner_names(spec: ExperimentSpec, names=None) -> tuple[str, ...]:
    """The learners a run uses: those asked for, else the spec's first, then every other."""
    from gavagai.learning.presets import LEARNERS

    if names:
        return tuple(dict.fromkeys(names))
    return (spec.learner, *(n for n in LEARNERS if n != spec.learner))


@dataclass
class Collected:
    """What the teacher (or a dataset) gave and the body did: the learners' input."""

    demos: list[Episode]
    tests: list[Episode]
    replays: dict[str, BodyRun]
    env: object


def collect(spec: ExperimentSpec, dataset=None, progress=None) -> Collected:
    """Demonstrations and tests from the teacher or a dataset, replayed through the body."""
    from gavagai.teacher.demos import make_episodes

    if dataset is None:
        demos, tests = make_episodes(spec)
    else:
        from gavagai.teacher.dataset import load_dataset

        episodes = load_dataset(dataset)
        _check_dataset_tasks(spec, episodes, dataset)
        demos = [ep for ep in episodes if ep.role == "demo"]
        tests = [ep for ep in episodes if ep.role == "test"]
    env = make_env(spec)
    replays = perceive_demonstrations(demos, env)
    if progress is not None:
        progress.update(len(demos))
    return Collected(demos, tests, replays, env)


def run_experiment(
    spec: ExperimentSpec,
    out_dir,
    *,
    learners=None,
    video: bool = True,
    show_progress: bool = True,
    dataset=None,
    learner_params: dict[str, dict] | None = None,
    figures: bool = True,
) -> dict:
    """Everything for one spec: collect, learn, reproduce, write (report, figures, videos).

    Every learner in ``learners`` (names from :mod:`gavagai.learning.presets`; default
    :func:`learner_names`) learns from the same demonstrations and reproduces the
    same tests; the first one's reproductions get videos. Output is built in a work
    folder and swapped into ``out_dir`` only when complete (:mod:`gavagai.io`), so an
    interrupted run leaves no half-written report. With ``dataset`` (a folder in the
    format of :mod:`gavagai.teacher.dataset`), demonstrations and tests are read from
    it instead of made by the teacher; those not yet replayed are replayed.
    ``learner_params`` maps a learner's name to parameters for its factory.
    ``figures=False`` (sweeps, which keep only the report) draws no figures and no
    videos: the report's ``figures`` list is then empty.
    """
    from pathlib import Path

    from tqdm import tqdm

    from gavagai.evaluation import report as report_mod
    from gavagai.io import work_folder
    from gavagai.parallel import warm_up

    names = learner_names(spec, learners)
    timing = {}
    warm_up()  # the worker processes get ready while the teacher makes the episodes
    with work_folder(Path(out_dir), "run") as work:
        t0 = time.perf_counter()
        bar = tqdm(desc=spec.name, unit="run", disable=not show_progress, leave=False)
        data = collect(spec, dataset, bar)
        bar.total = len(data.demos) + len(data.tests) * (len(names) + bool(video and figures))
        bar.refresh()
        timing["teacher_and_replay"] = time.perf_counter() - t0
        params = {n: (learner_params or {}).get(n, {}) for n in names}
        results, reps = _learn_and_reproduce(spec, data, params, timing, bar, dataset)
        draw = ("figures+videos" if video else "figures") if figures else "nothing"
        report = _write(work, spec, data, results, reps, timing, bar, draw)
        timing["total"] = time.perf_counter() - t0
        report["timing_s"] = {k: round(v, 3) for k, v in timing.items()}
        report_mod.write_report(work, report)
        bar.close()
    return report


def _learn_and_reproduce(
    spec, data: Collected, params: dict[str, dict], timing: dict, bar, dataset=None
):
    t1 = time.perf_counter()
    waves = speech_episode(spec)
    gest_episode = gesture_prototype_episode(spec)
    results = {}
    for n, kw in params.items():
        try:
            results[n] = learn(spec, data.demos, data.tests, n, waves, gest_episode, **kw)
        except NoGroupFound:
            raise _no_group(spec, data, n, dataset) from None
    timing["perception_and_learning"] = time.perf_counter() - t1
    for n, r in results.items():
        for k, s in r.timing_s.items():
            timing[f"{n}.{k}"] = s
    reps = {}
    for n, r in results.items():
        t2 = time.perf_counter()
        reps[n] = reproduce_tests(spec, data.demos, data.tests, r, data.env, bar)
        timing[f"{n}.reproduction"] = time.perf_counter() - t2
    return results, reps


def _no_group(spec, data: Collected, name: str, dataset) -> InputError:
    """The refusal of demonstrations in which a learner found no two alike."""
    others = [n for n in learner_names(spec) if n != name]
    hint = f" (`--learner {others[0]}` runs the other learner alone)" if others else ""
    return InputError(
        dataset if dataset is not None else spec.source,
        "demonstrations",
        f"the {name} learner found no group among {len(data.demos)} demonstrations: it "
        "groups those more alike than the rest, so each task needs at least two similar "
        f"ones{hint}",
    )


def _write(work, spec, data: Collected, results, reps, timing, bar, draw: str) -> dict:
    from gavagai.evaluation import report as report_mod
    from gavagai.teacher.dataset import save_dataset

    save_dataset(data.demos + data.tests, work / "dataset")
    t3 = time.perf_counter()
    evals = {n: evaluate_learner(spec, data.demos, data.tests, r) for n, r in results.items()}
    report = report_mod.build_report(
        spec, data.demos, data.tests, results, evals, reps, data.replays
    )
    video = draw == "figures+videos"
    if draw == "nothing":
        report["figures"] = []
        timing["figures_and_videos"] = time.perf_counter() - t3
        return report
    from gavagai.parallel import Pool, worker_count
    from gavagai.teacher.resources import video_workers

    # Figures and videos are drawn by worker processes, each file from the same
    # inputs as a serial run would use (gavagai.parallel): same bytes, less time.
    workers = min(worker_count(), video_workers(spec.video)) if video else worker_count()
    with Pool(workers) as pool, pool.deferring():
        report["figures"] = report_mod.write_figures(
            work / "figures", spec, data.demos, data.tests, results, reps
        )
        if video:
            main = next(iter(results))
            report_mod.write_videos(work / "videos", spec, reps[main], results[main], bar)
    timing["figures_and_videos"] = time.perf_counter() - t3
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
    n_demos = sum(ep.role == "demo" for ep in episodes)
    if n_demos < 2:
        raise InputError(
            source, "records", f"{n_demos} demonstration(s): learning compares at least two"
        )
