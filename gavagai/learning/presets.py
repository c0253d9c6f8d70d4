"""The learners a run can use, by name: the one registry of learners.

Each entry builds a :class:`~gavagai.learning.learner.Learner` for a spec's
candidate framings, and names the context encoder it perceives with. The paper's
learner is the baseline every report shows; ``docs/learners.md`` lists what the
default changes and the measurement behind each change.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from gavagai.learning.learner import GESTURE_PROTOTYPES, SPEECH_PROTOTYPES, Learner
from gavagai.perception.context import ContextEncoder

#: ``perceive(framings, seed, demos, tests, speech_waves, gesture_episode)``: the
#: learner's context encoder, fitted. It may read the demonstrations' sounds and
#: gestures and the independent episodes, never a task label or a test's context
#: (``tests`` only tells whether a channel exists at all, as the paper reads it).
Perceive = Callable[..., ContextEncoder]


@dataclass(frozen=True)
class LearnerPreset:
    name: str
    doc: str
    make: Callable[..., Learner]
    perceive: Perceive


LEARNERS: dict[str, LearnerPreset] = {}


def register_learner(name: str, doc: str, perceive: Perceive):
    """Decorator: ``@register_learner("mine", "what it changes", perceive)`` on a
    factory ``(framings, random_state, **params) -> Learner``."""

    def add(make: Callable[..., Learner]) -> Callable[..., Learner]:
        if name in LEARNERS:
            raise ValueError(f"learner {name!r} is already registered")
        LEARNERS[name] = LearnerPreset(name, doc, make, perceive)
        return make

    return add


def get_learner(name: str) -> LearnerPreset:
    try:
        return LEARNERS[name]
    except KeyError:
        raise KeyError(f"unknown learner {name!r}; known: {sorted(LEARNERS)}") from None


def paper_perceive(framings, seed, demos, tests, speech_waves, gesture_episode):
    """The paper's 3-D projections, prototypes from the independent episodes."""
    enc = ContextEncoder(SPEECH_PROTOTYPES["paper"], GESTURE_PROTOTYPES["paper"], framings, seed)
    needs_gesture = any(ep.gesture is not None for ep in [*demos, *tests])
    return enc.fit(speech_waves, demos[0].sample_rate, gesture_episode if needs_gesture else None)


def default_perceive(framings, seed, demos, tests, speech_waves, gesture_episode):
    """Prototypes and widths from the demonstrations' own sounds and gestures."""
    return default_encoder(framings, seed).fit(
        [ep.audio for ep in demos],
        demos[0].sample_rate,
        [ep.gesture for ep in demos if ep.gesture is not None],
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


@register_learner(
    "default",
    "max-symmetrised similarity, robust grouping, discriminant selector, perception "
    "from the demonstrations",
    default_perceive,
)
def default_learner(framings, random_state=None, **params) -> Learner:
    return Learner(framings, "default", random_state=random_state, **params)


@register_learner("paper", "appendix VI and Algorithm 1 as literally as they work", paper_perceive)
def paper_learner(framings, random_state=None, **params) -> Learner:
    return Learner(framings, "paper", random_state=random_state, **params)
