"""The teacher: demonstrations and test contexts drawn from an experiment spec.

For every task the teacher draws ``demos_per_task`` demonstration contexts and
``tests_per_task`` test contexts from the task's regions, says its word (or
stays silent, and the room's noise is recorded), makes its gesture (if any), and
for a demonstration guides the learner's hand along a human-like response path.
Demonstrations and tests are each shuffled so that no order gives the tasks away.

Every random choice comes from the experiment's seed through
``numpy.random.SeedSequence``: one child stream per (role, task, index), so
changing one task's spec does not change another task's episodes.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import numpy as np

from gavagai.errors import InputError
from gavagai.teacher import responses, speech
from gavagai.teacher.spec import ExperimentSpec, Task

if TYPE_CHECKING:
    from gavagai.body.run import BodyRun

#: Streams of the seed sequence (the spawn key of each child).
_ROLE_KEY = {"demo": 0, "test": 1, "speech_episode": 2, "gesture_episode": 3, "shuffle": 4}


@dataclass(frozen=True, eq=False)
class Percept:
    """What the body did while replaying one demonstration: the learner learns from this.

    ``t`` (T,) seconds; ``hand``, ``velocity`` (T, 2) the hand's position and
    velocity and ``object`` (T, 2) the object's position, paper units. Frozen: a
    replay is a fact, and the learner, the report and the dataset read the same one.
    Stored in a dataset's path file as ``perceived_<field>``, in field order.
    """

    t: np.ndarray
    hand: np.ndarray
    velocity: np.ndarray
    object: np.ndarray

    @classmethod
    def of_run(cls, run: BodyRun) -> Percept:
        """The percept of a body run (:class:`gavagai.body.run.BodyRun`)."""
        return cls(t=run.times, hand=run.hand, velocity=run.hand_velocity, object=run.object)

    @staticmethod
    def names() -> tuple[str, ...]:
        """The field names, in the order the dataset stores them."""
        return tuple(f.name for f in fields(Percept))

    def arrays(self) -> dict[str, np.ndarray]:
        """The arrays as a dataset's path file names them (``perceived_t``, ...)."""
        return {f"perceived_{k}": getattr(self, k) for k in self.names()}


@dataclass
class Episode:
    """One demonstration or test context as the teacher set it up.

    ``task`` is the ground truth, kept for the evaluation only: no learning code
    reads it. ``path_t``/``path_xy`` is the teacher's intended hand path (None for
    tests); what the body actually did is added by perception (``perceived``, None
    until the demonstration has been replayed).
    """

    id: str
    role: str
    task: str
    object: np.ndarray
    start: np.ndarray
    audio: np.ndarray
    sample_rate: int
    gesture: np.ndarray | None = None
    path_t: np.ndarray | None = None
    path_xy: np.ndarray | None = None
    object_contact: bool = False
    perceived: Percept | None = None


def rng_for(seed: int, role: str, *key: int) -> np.random.Generator:
    """The generator of one stream of the experiment's seed."""
    return np.random.default_rng(np.random.SeedSequence([seed, _ROLE_KEY[role], *key]))


def make_gesture(shape: str, rng: np.random.Generator) -> np.ndarray:
    """A gesture: one LASA stroke of ``shape``, slightly rotated, scaled and time-warped."""
    from gavagai.teacher.lasa import load_lasa

    demos = load_lasa(shape)
    _t, pos = demos[rng.integers(len(demos))]
    a = np.deg2rad(rng.normal(0.0, 6.0))
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    p = (pos - pos.mean(0)) @ rot.T * rng.uniform(0.85, 1.15)
    # Time warp: resample at a monotone but uneven clock.
    n = len(p)
    u = np.linspace(0, 1, n)
    warp = u + rng.uniform(-0.08, 0.08) * np.sin(np.pi * u)
    idx = np.interp(warp, u, np.arange(n))
    out = np.stack([np.interp(idx, np.arange(n), p[:, i]) for i in range(2)], 1)
    return out[:: max(1, n // 200)]


def teacher_speaker(spec: ExperimentSpec) -> speech.Speaker:
    return speech.Speaker(many_voices=spec.speech_voices == "many")


def _episode(
    spec: ExperimentSpec, task: Task, role: str, t_idx: int, i: int, speaker: speech.Speaker
) -> Episode:
    rng = rng_for(spec.seed, role, t_idx, i)
    obj = task.object.sample(rng)
    start = task.start.sample(rng)
    word = None if task.speech is None else task.speech.to_word()
    # A microphone delivers 16-bit samples: quantise here so that a dataset
    # written as 16-bit PCM and read back is exactly what the learner heard.
    try:
        audio = speech.utterance(word, speaker, rng)
    except InputError as exc:
        if exc.field != "wave":
            raise
        # A task without a word of its own says the defaults' (the same object).
        own = task.speech is not spec.defaults.speech
        raise InputError(
            spec.source,
            f"tasks[{t_idx}].speech" if own else "defaults.speech",
            f"eSpeak NG says nothing for {task.speech.text!r} (voice {task.speech.voice})",
        ) from None
    audio = (np.round(np.clip(audio, -1, 1) * 32767) / 32767).astype(np.float32)
    gesture = make_gesture(task.gesture, rng) if task.gesture else None
    ep = Episode(
        id="",
        role=role,
        task=task.name,
        object=obj,
        start=start,
        audio=audio,
        sample_rate=speech.SAMPLE_RATE,
        gesture=gesture,
        object_contact=task.response.touches_object,
    )
    if role == "demo":
        t, xy = responses.response_path(task.response, start, obj, rng, rate_hz=100.0)
        ep.path_t, ep.path_xy = _whole_periods(t, xy, spec.control_rate_hz)
    return ep


def _whole_periods(t: np.ndarray, xy: np.ndarray, rate_hz: float):
    """The path held at rest until its end falls on a control period, where needed.

    The body replays a path at the control rate and stops at the last whole period,
    so at low rates (1 Hz) it would drop up to a second of movement and end away
    from the path's end. When the dropped tail would leave the hand more than 0.02
    units (1 mm, the movement ``response_path`` itself treats as none) off the
    end, the last position is repeated up to the next whole period.
    """
    h = 1.0 / rate_hz
    n = int(np.floor(t[-1] / h + 1e-9))
    at_end = np.array([np.interp(n * h, t, xy[:, i]) for i in range(2)])
    if np.linalg.norm(at_end - xy[-1]) <= 0.02:
        return t, xy
    dt = t[1] - t[0]
    extra = np.arange(1, int(np.ceil(((n + 1) * h - t[-1]) / dt - 1e-9)) + 1) * dt + t[-1]
    return np.concatenate([t, extra]), np.concatenate([xy, np.tile(xy[-1], (len(extra), 1))])


def make_episodes(spec: ExperimentSpec) -> tuple[list[Episode], list[Episode]]:
    """Shuffled demonstrations and shuffled tests of ``spec`` (ids ``d000``, ``t000``...)."""
    speaker = teacher_speaker(spec)
    out = {}
    for role, n in (("demo", spec.demos_per_task), ("test", spec.tests_per_task)):
        eps = [
            _episode(spec, task, role, t_idx, i, speaker)
            for t_idx, task in enumerate(spec.tasks)
            for i in range(n)
        ]
        order = rng_for(spec.seed, "shuffle", _ROLE_KEY[role]).permutation(len(eps))
        eps = [eps[j] for j in order]
        for k, ep in enumerate(eps):
            ep.id = f"{role[0]}{k:03d}"
        out[role] = eps
    return out["demo"], out["test"]


def speech_episode(spec: ExperimentSpec) -> list[np.ndarray]:
    """The independent speech episode (other words) the speech prototypes are fitted on."""
    return speech.independent_episode(
        rng_for(spec.seed, "speech_episode"), 4, teacher_speaker(spec)
    )
