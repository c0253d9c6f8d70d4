"""Learn and Test, run in the background one at a time, with progress.

A request starts a job and returns its id at once; the page polls the job. One
worker thread runs the jobs in order, with its own body, so a long learning run
never blocks the teacher's demonstrations and two jobs never race. Learn runs the
default learner and the paper's on the same demonstrations (through
:func:`gavagai.experiment.learn`, exactly as ``gavagai run`` does); Test
reproduces a new context with the last learned model and renders the H.264 video.
"""

from __future__ import annotations

import itertools
import threading
import time
import traceback
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gavagai.errors import InputError
from gavagai.studio.teach import CONTROL_RATE_HZ

#: The learner's candidate framings in the studio: the paper's f_r, f_o and f_s.
FRAMINGS = ("robot", "object", "start")
#: Seeds the learners and the paper learner's independent episodes.
SEED = 0
LEARNERS = ("default", "paper")


@dataclass(frozen=True)
class StudioSettings:
    """What :func:`gavagai.experiment.learn` reads of a spec, for a lesson."""

    framings: tuple[str, ...] = FRAMINGS
    seed: int = SEED
    control_rate_hz: float = CONTROL_RATE_HZ
    speech_voices: str = "one"


@dataclass
class Job:
    id: str
    kind: str
    state: str = "queued"  # queued, running, done, failed
    progress: float = 0.0
    message: str = ""
    result: dict | None = None
    error: str | None = None
    started: float = field(default_factory=time.time)

    def view(self) -> dict:
        return {
            "job": self.id,
            "kind": self.kind,
            "state": self.state,
            "progress": round(self.progress, 3),
            "message": self.message,
            "result": self.result,
            "error": self.error,
        }


@dataclass
class Model:
    """What Learn made: one result per learner, and the lesson version it learned."""

    version: int
    demos: list
    results: dict
    groups: dict


class Jobs:
    """The job queue: one worker, jobs kept for the page to read."""

    def __init__(self) -> None:
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="studio-job")
        self._jobs: dict[str, Job] = {}
        self._ids = itertools.count()
        self._lock = threading.Lock()
        self.model: Model | None = None
        #: Names this server run (its start, in ms): job ids carry it, so a page that
        #: polls a job of a server since restarted gets "no such job", not another
        #: job; the page also sees from it that the server restarted.
        self.run = f"{time.time_ns() // 1_000_000 % 16**8:08x}"

    def submit(self, kind: str, work: Callable[[Job], dict]) -> Job:
        with self._lock:
            job = Job(f"j{self.run}-{next(self._ids):04d}", kind)
            self._jobs[job.id] = job
        self._pool.submit(self._run, job, work)
        return job

    def _run(self, job: Job, work: Callable[[Job], dict]) -> None:
        job.state = "running"
        try:
            job.result = work(job)
            job.progress, job.state = 1.0, "done"
        except InputError as exc:
            job.error, job.state = str(exc), "failed"
        except Exception as exc:  # a bug of ours: the page shows it, the log the traceback
            traceback.print_exc()
            job.error, job.state = f"internal error: {exc!r}", "failed"

    def get(self, job_id: str) -> Job | None:
        with self._lock:
            return self._jobs.get(job_id)

    def active(self) -> list[dict]:
        """The jobs queued or running, oldest first (a reloaded page follows them)."""
        with self._lock:
            return [j.view() for j in self._jobs.values() if j.state in ("queued", "running")]

    def shutdown(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)


# --------------------------------------------------------------------------- learning
def _independent_episodes(
    demos, picked: set[str]
) -> tuple[list[np.ndarray], list[np.ndarray] | None]:
    """The paper learner's independent speech and gesture episodes (as ``gavagai run``):
    gestures of LASA shapes the teacher did not pick."""
    from gavagai.teacher import speech
    from gavagai.teacher.demos import make_gesture, rng_for
    from gavagai.teacher.lasa import lasa_shapes

    waves = speech.independent_episode(rng_for(SEED, "speech_episode"), 4, speech.Speaker())
    if not any(ep.gesture is not None for ep in demos):
        return waves, None
    others = [s for s in lasa_shapes() if s not in picked][:10]
    rng = rng_for(SEED, "gesture_episode")
    return waves, [make_gesture(s, rng) for s in others for _ in range(3)]


def _channel(name: str) -> str:
    return name.split(".")[0].split("@")[0]


#: Learn's refusal when no learner found a group.
NO_GROUP = (
    "the learners found no group: they group demonstrations that are more alike than "
    "the lesson's others, so show two tasks or more, each at least twice"
)


def trigger_of(learner, contexts: np.ndarray, names: list[str], g: int) -> dict:
    """Which part of the perceived context calls for group ``g``, by the learner's own
    selector: each channel (object, start, speech, gesture) alone, every other column
    held at the demonstrations' mean. A channel's score is the share of the group's
    demonstrations it selects ``g`` for, minus the share of the others it selects
    ``g`` for: 1 when that channel alone tells the group apart. ``channels`` lists
    those scoring at least 0.75, best first (a silent task with a gesture has two).
    """
    if learner.n_groups_ == 1:  # every context calls for it: no part of one triggers it
        return {"channels": [], "scores": {}, "only": True}
    labels = learner.labels_
    inside = labels == g
    scores = {}
    for ch in dict.fromkeys(_channel(n) for n in names):
        cols = [i for i, n in enumerate(names) if _channel(n) == ch]
        X = np.tile(contexts.mean(0), (len(contexts), 1))
        X[:, cols] = contexts[:, cols]
        hit = learner.select(X) == g
        others = hit[~inside].mean() if (~inside).any() else 0.0
        scores[ch] = round(float(hit[inside].mean() - others), 3)
    channels = sorted((c for c in scores if scores[c] >= 0.75), key=lambda c: -scores[c])
    return {"channels": channels, "scores": scores}


def channel_choices(learner, contexts: np.ndarray, names: list[str], context) -> dict:
    """The group each channel of ``context`` alone selects (object, start, speech,
    gesture), every other column held at the demonstrations' mean, as
    :func:`trigger_of` asks it of the demonstrations: which part of a test's context
    chose its group, and which parts would have chosen another."""
    context = np.asarray(context, float).reshape(-1)
    out = {}
    for ch in dict.fromkeys(_channel(n) for n in names):
        cols = [i for i, n in enumerate(names) if _channel(n) == ch]
        x = contexts.mean(0)
        x[cols] = context[cols]
        out[ch] = int(learner.select(x[None])[0])
    return out


def learn_lesson(job: Job, lesson) -> Model:
    """Both learners on the lesson's demonstrations; the groups as the page shows them.

    A learner that finds no group has none in the result (Test refuses it); Learn
    is refused when neither finds one.
    """
    from gavagai.experiment import learn
    from gavagai.learning.learner import NoGroupFound

    with lesson.lock:  # the demonstrations and their notes of one moment
        version, episodes = lesson.episodes()
        _, records = lesson.snapshot()
    demos = [ep for ep in episodes if ep.role == "demo"]
    if len(demos) < 2:
        raise InputError(None, "lesson", "show at least two demonstrations before Learn")
    picked = {(r.get("studio") or {}).get("gesture", {}).get("shape") for r in records} - {None}
    job.message, job.progress = "independent episodes", 0.05
    waves, gestures = _independent_episodes(demos, picked)
    results, groups = {}, {}
    for i, name in enumerate(LEARNERS):
        job.message, job.progress = f"learning ({name} learner)", 0.1 + 0.45 * i
        try:
            r = learn(StudioSettings(), demos, [], name, waves, gestures)
        except NoGroupFound:  # a fact about the lesson, not a failure
            groups[name] = []
            continue
        results[name] = r
        groups[name] = _group_views(r, demos)
    if not results:
        raise InputError(None, "lesson", NO_GROUP)
    return Model(version, demos, results, groups)


def _group_views(r, demos) -> list[dict]:
    """One learner's groups: members, framing, trigger, duration; the ungrouped last."""
    L = r.learner
    out = [
        {
            "group": g,
            "framing": L.group_framings_[g],
            "members": [demos[k].id for k in np.flatnonzero(L.labels_ == g)],
            "trigger": trigger_of(L, r.demo_contexts, r.encoder.names_, g),
            "duration_s": round(float(L.durations_[g]), 2),
        }
        for g in range(L.n_groups_)
    ]
    ungrouped = [demos[k].id for k in np.flatnonzero(L.labels_ < 0)]
    if ungrouped:
        out.append({"group": -1, "framing": None, "members": ungrouped})
    return out


# --------------------------------------------------------------------------- testing
def test_context(job: Job, model: Model, ep, env, video_dir: Path, learner: str) -> dict:
    """Select a group for the context ``ep`` and reproduce it on the body, with a video."""
    from gavagai.body.render import VideoSettings, render_video
    from gavagai.reproduction.reproduce import reproduce

    r = model.results[learner]
    job.message, job.progress = "selecting a group", 0.05
    context = r.encoder.transform([ep])
    g = int(r.learner.select(context)[0])
    alone = channel_choices(r.learner, r.demo_contexts, r.encoder.names_, context)
    job.message, job.progress = f"reproducing group {g}", 0.15
    run = reproduce(r.learner, g, ep.start, ep.object, env)
    job.message, job.progress = "rendering the video", 0.5
    members = [d for d, lab in zip(model.demos, r.learner.labels_, strict=True) if lab == g]
    name = f"{ep.id}-{learner}.mp4"
    render_video(
        run,
        video_dir / name,
        VideoSettings(480, 480, 20),
        title=f"{ep.id}: group {g} ({r.learner.group_framings_[g]})",
    )
    return {
        "test": ep.id,
        "learner": learner,
        "group": g,
        "framing": r.learner.group_framings_[g],
        "members": [d.id for d in members],
        "channels": alone,
        "hand": np.round(run.hand, 4).tolist(),
        "object_path": np.round(run.object, 4).tolist(),
        "failure": run.failure,
        "duration_s": round(float(run.duration), 3),
        "video": f"/api/videos/{name}",
    }
