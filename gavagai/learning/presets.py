"""The learners a run can use, by name: the one registry of learners.

Each entry builds a :class:`~gavagai.learning.learner.Learner` for a spec's
candidate framings, and names the context encoder it perceives with. The paper's
learner is the baseline every report shows; ``docs/learners.md`` lists what the
default changes and the measurement behind each change.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import dataclass

from gavagai.learning.context_regroup import ContextRegrouping
from gavagai.learning.grouping import DefaultGrouping, PaperGrouping
from gavagai.learning.learner import Learner
from gavagai.learning.policy import PolicyRecipe
from gavagai.learning.selection import DiscriminantSelector, GaussianSelector
from gavagai.learning.similarity import Similarity
from gavagai.perception.context import ContextEncoder

#: Speech prototypes per learner: the paper's 3-D projection merges word means
#: within 0.03 of each other; 16 prototypes separate them (reference notes:
#: leave-one-out 1-NN 0.71-0.91 in 3-D, 0.98 in 16-D).
#: The default learner fits them on the demonstrations' own perceptions, and the
#: counts are upper bounds there (fewer sequences: all are prototypes); 16 gesture
#: prototypes give every gesture kind demonstrated its own (experiment 2 has 8
#: gestures, all prototypes: selection of tasks 1-6 0.996 vs 0.904 with the 3
#: independent ones, seeds 0-9, docs/learners.md).
SPEECH_PROTOTYPES = {"paper": 3, "default": 16}
GESTURE_PROTOTYPES = {"paper": 3, "default": 16}
#: The default learner finds its prototypes and widths among at most this many of
#: the demonstrations' utterances (and as many gestures), drawn by the seed: the
#: fit's DTW matrix grows as the square of the count (``benchmarks/
#: perception_subset.py`` measures what the draw costs in selection, docs/learners.md
#: "Perception").
PERCEPTION_MAX_FIT = 256

#: ``perceive(framings, seed, demos, tests, speech_waves, gesture_episode)``: the
#: learner's context encoder, fitted. ``demos`` and ``tests`` are
#: :class:`~gavagai.perception.channels.Observation` records (no task field): it
#: may read the demonstrations' sounds and gestures and the independent episodes,
#: never a test's context (``tests`` only tells whether a channel exists at all,
#: as the paper reads it).
Perceive = Callable[..., ContextEncoder]


@dataclass(frozen=True)
class LearnerPreset:
    name: str
    doc: str
    make: Callable[..., Learner]
    perceive: Perceive

    def params(self) -> dict[str, object]:
        """The parameters a user may set (``--set learner.NAME.X``) and their defaults:
        the factory's keyword-only parameters. Anything else is refused."""
        sig = inspect.signature(self.make).parameters.values()
        return {p.name: p.default for p in sig if p.kind is p.KEYWORD_ONLY}


LEARNERS: dict[str, LearnerPreset] = {}


def register_learner(name: str, doc: str, perceive: Perceive):
    """Decorator: ``@register_learner("mine", "what it changes", perceive)`` on a
    factory ``(framings, random_state=None, *, PARAM=default, ...) -> Learner``.

    The factory's keyword-only parameters are the learner's documented
    parameters; a parameter the factory does not take is refused, never ignored.
    """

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


def default_encoder(framings, seed, max_fit: int | None = PERCEPTION_MAX_FIT) -> ContextEncoder:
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
        max_fit=max_fit,
    )


@register_learner(
    "default",
    "max-symmetrised similarity, robust grouping, discriminant selector, perception "
    "from the demonstrations",
    default_perceive,
)
def default_learner(  # noqa: PLR0913 (keyword-only learner parameters)
    framings,
    random_state=None,
    *,
    n_neighbors: int = 20,
    n_components: int = 2,
    reg: float = 0.05,
    max_gap: float | None = 0.5,
    duration_margin: float = 1.3,
    hold: str = "midpoint",
    timing: str = "nearest-start",
    theta: float = 0.5,
    alpha: float = 0.01,
    goals: bool = True,
    contact: bool = True,
    policy: str = "default",
    track_separation: float | None = None,
    cohesion: float | None = 0.4,
    cohesion_min_part: int = 5,
    regroup: bool = True,
    min_mixing: float = 0.5,
    end_separation: float = 5.0,
    split_min_part: int = 3,
    path_separation: float | None = 4.0,
    adopt: bool = True,
    effects: bool = True,
    reassign: bool = True,
) -> Learner:
    """The default parts (``docs/learners.md``). ``policy="paper"`` swaps in the
    paper's policy recipe on the same groups, to measure that stage alone; see
    :class:`~gavagai.learning.similarity.Similarity`,
    :class:`~gavagai.learning.grouping.DefaultGrouping` and
    :class:`~gavagai.learning.policy.PolicyRecipe` for the others. The distance
    tensor is stored in float32 (each framing computed in float64, then rounded):
    half the memory, and on the development seeds the same groups
    (docs/results.md, "Memory at N = 5000")."""
    if policy not in ("default", "paper"):
        raise ValueError(f"policy must be 'default' or 'paper', got {policy!r}")
    recipe = (
        PolicyRecipe.paper(n_neighbors, n_components)
        if policy == "paper"
        else PolicyRecipe(
            n_neighbors,
            n_components,
            reg,
            duration_margin=duration_margin,
            hold=hold,
            timing=timing,
        )
    )
    return Learner(
        framings,
        similarity=Similarity("max", max_gap, dtype="float32"),
        grouping=DefaultGrouping(
            theta=theta,
            alpha=alpha,
            track_separation=track_separation,
            cohesion=cohesion,
            cohesion_min_part=cohesion_min_part,
        ).check_params(),
        selector=DiscriminantSelector(),
        policy=recipe,
        goals=goals,
        contact=contact,
        regroup=(
            ContextRegrouping(
                min_mixing, end_separation, split_min_part, path_separation
            ).check_params()
            if regroup
            else None
        ),
        adopt=adopt,
        effects=effects,
        reassign=reassign,
        random_state=random_state,
    )


@register_learner("paper", "appendix VI and Algorithm 1 as literally as they work", paper_perceive)
def paper_learner(
    framings, random_state=None, *, n_neighbors: int = 20, n_components: int = 2
) -> Learner:
    """Min-symmetrised similarity without a gap, Algorithm 1, the per-dimension
    Gaussian selector and the paper's policy (``docs/learners.md``)."""
    return Learner(
        framings,
        similarity=Similarity("min", None),
        grouping=PaperGrouping(),
        selector=GaussianSelector(),
        policy=PolicyRecipe.paper(n_neighbors, n_components),
        goals=False,
        random_state=random_state,
    )


def make_learner(name: str, framings, random_state=None, **params) -> Learner:
    """The learner ``name`` with ``params``; an unknown parameter is refused."""
    preset = get_learner(name)
    unknown = sorted(set(params) - set(preset.params()))
    if unknown:
        raise TypeError(
            f"learner {name!r} has no parameter {unknown[0]!r} (it has {sorted(preset.params())})"
        )
    return preset.make(framings, random_state, **params)
