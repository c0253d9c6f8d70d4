"""The learners a run can use, by name: the one registry of learners.

Each entry builds a :class:`~gavagai.learning.learner.Learner` for a spec's
candidate framings, and names the context encoder it perceives with. The paper's
learner is the baseline every report shows; ``docs/learners.md`` lists what the
default changes and the measurement behind each change.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from gavagai.learning.learner import Learner


@dataclass(frozen=True)
class LearnerPreset:
    name: str
    doc: str
    make: Callable[..., Learner]


LEARNERS: dict[str, LearnerPreset] = {}


def register_learner(name: str, doc: str):
    """Decorator: ``@register_learner("mine", "what it changes")`` on a factory
    ``(framings, random_state, **params) -> Learner``."""

    def add(make: Callable[..., Learner]) -> Callable[..., Learner]:
        if name in LEARNERS:
            raise ValueError(f"learner {name!r} is already registered")
        LEARNERS[name] = LearnerPreset(name, doc, make)
        return make

    return add


def get_learner(name: str) -> LearnerPreset:
    try:
        return LEARNERS[name]
    except KeyError:
        raise KeyError(f"unknown learner {name!r}; known: {sorted(LEARNERS)}") from None


@register_learner("default", "max-symmetrised similarity, robust grouping, discriminant selector")
def default_learner(framings, random_state=None, **params) -> Learner:
    return Learner(framings, "default", random_state=random_state, **params)


@register_learner("paper", "appendix VI and Algorithm 1 as literally as they work")
def paper_learner(framings, random_state=None, **params) -> Learner:
    return Learner(framings, "paper", random_state=random_state, **params)
