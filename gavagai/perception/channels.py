"""Context channels: the one registry of what the learner perceives of a context.

A channel turns :class:`Observation` records (what the learner observes of an
episode's context: no task, no intended path) into columns of the context
vector. The :class:`~gavagai.perception.context.ContextEncoder` concatenates
every registered channel that applies, in registration order, and records
which columns each one produced (``channels_``), so that no code finds a
channel by a column-name prefix.

Adding a channel is one class with ``fit(reference)`` / ``transform(observations)``
/ ``names_`` and one ``@CHANNELS.add("name", doc=...)`` on a factory
``(encoder) -> channel or None`` (None: the channel does not apply to this
encoder, e.g. no gesture in the experiment).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from gavagai.perception.audio import mfcc
from gavagai.perception.framings import get_framing
from gavagai.perception.projector import PrototypeProjector, gesture_features


@dataclass(frozen=True)
class Observation:
    """What the learner observes of one episode's context.

    No task label and no intended path, by type: learning code only ever gets
    these (``gavagai.experiment.observe``), so its blindness to labels does not
    rest on convention. ``id`` only seeds per-episode random draws.
    """

    id: str
    object: np.ndarray
    start: np.ndarray
    audio: np.ndarray | None
    sample_rate: int
    gesture: np.ndarray | None = None


def observe(episode) -> Observation:
    """The learner's view of a teacher's episode (anything with these fields)."""
    return Observation(
        episode.id,
        np.asarray(episode.object, float),
        np.asarray(episode.start, float),
        episode.audio,
        int(episode.sample_rate),
        episode.gesture,
    )


@dataclass(frozen=True)
class ChannelEntry:
    name: str
    doc: str
    make: Callable


class ChannelRegistry:
    """Name -> channel factory, in registration order (the column order)."""

    def __init__(self) -> None:
        self._entries: dict[str, ChannelEntry] = {}

    def add(self, name: str, doc: str):
        def register(make: Callable) -> Callable:
            if name in self._entries:
                raise ValueError(f"context channel {name!r} is already registered")
            if not doc:
                raise ValueError("a context channel needs a doc")
            self._entries[name] = ChannelEntry(name, doc, make)
            return make

        return register

    def remove(self, name: str) -> None:
        del self._entries[name]

    def __iter__(self):
        return iter(self._entries.values())

    def __contains__(self, name: str) -> bool:
        return name in self._entries

    def names(self) -> list[str]:
        return list(self._entries)


CHANNELS = ChannelRegistry()


# ------------------------------------------------------------------ positions
class ObjectChannel:
    """The object's position (robot frame): two columns, nothing to fit."""

    def __init__(self) -> None:
        self.names_ = ["object.x", "object.y"]

    def fit(self, reference) -> ObjectChannel:
        return self

    def transform(self, observations: Sequence[Observation]) -> np.ndarray:
        return np.array([o.object for o in observations], float).reshape(-1, 2)


class StartChannel:
    """The hand's start seen in every candidate framing that is not a
    concatenation (the paper's posH_f, "perceived in several systems of
    coordinates"), so that "the hand starts far from (0, 0)" is a plain
    coordinate in a start-to-target framing."""

    def __init__(self, framings: Sequence[str]) -> None:
        self.framings = [f for f in framings if not get_framing(f).concat]
        if "robot" not in self.framings:
            self.framings.insert(0, "robot")
        self.names_ = [f"start@{f}.{c}" for f in self.framings for c in "xy"]

    def fit(self, reference) -> StartChannel:
        return self

    def transform(self, observations: Sequence[Observation]) -> np.ndarray:
        rows = [
            np.concatenate(
                [get_framing(f).states(o.start[None], o.object, o.start)[0] for f in self.framings]
            )
            for o in observations
        ]
        return np.asarray(rows, float).reshape(len(rows), len(self.names_))


# ------------------------------------------------------------------ sequences
class SpeechChannel:
    """The sound heard, through MFCC + DTW to speech prototypes."""

    def __init__(self, projector: PrototypeProjector) -> None:
        self.projector = projector

    def fit(self, reference: dict) -> SpeechChannel:
        self.projector.fit([mfcc(o.audio, o.sample_rate) for o in reference["speech"]])
        self.names_ = [f"speech.{i}" for i in range(len(self.projector.prototypes_))]
        return self

    def transform(self, observations: Sequence[Observation]) -> np.ndarray:
        sounds = [mfcc(o.audio, o.sample_rate) for o in observations]
        return self.projector.transform(sounds).reshape(len(observations), len(self.names_))


class GestureChannel:
    """The gesture through DTW to gesture prototypes; see ``absent``."""

    def __init__(self, projector: PrototypeProjector, absent: str, random_state) -> None:
        if absent not in ("random", "still"):
            raise ValueError(f"absent_gesture must be 'random' or 'still': {absent!r}")
        self.projector = projector
        self.absent = absent
        self.random_state = random_state

    def fit(self, reference: dict) -> GestureChannel:
        paths = [o.gesture for o in reference["gesture"]]
        self.projector.fit([gesture_features(g) for g in paths])
        self.names_ = [f"gesture.{i}" for i in range(len(self.projector.prototypes_))]
        return self

    def transform(self, observations: Sequence[Observation]) -> np.ndarray:
        if self.absent == "still":
            still = np.zeros((1, 2))
            paths = [still if o.gesture is None else o.gesture for o in observations]
            return self.projector.transform([gesture_features(p) for p in paths])
        gest = np.empty((len(observations), len(self.names_)))
        made = [i for i, o in enumerate(observations) if o.gesture is not None]
        if made:
            feats = [gesture_features(observations[i].gesture) for i in made]
            gest[made] = self.projector.transform(feats)
        for i, o in enumerate(observations):
            if o.gesture is None:
                gest[i] = self.no_gesture(o.id)
        return gest

    def no_gesture(self, episode_id: str) -> np.ndarray:
        """A random point of the gesture space when the teacher makes no gesture.

        Drawn uniformly in the unit cube (the kernel's range), as the paper does
        ("a random point in this 3D manifold"); seeded by the encoder's seed and
        the episode id so that it does not depend on episode order.
        """
        key = [int.from_bytes(episode_id.encode(), "little") % (2**32)]
        rng = np.random.default_rng(np.random.SeedSequence([self.random_state or 0, 7, *key]))
        return rng.uniform(0.0, 1.0, len(self.names_))


# ------------------------------------------------------------------ registrations
@CHANNELS.add("object", "where the object is (robot frame)")
def _object(encoder, reference) -> ObjectChannel:
    return ObjectChannel()


@CHANNELS.add("start", "where the hand starts, in every candidate framing")
def _start(encoder, reference) -> StartChannel:
    return StartChannel(encoder.framings)


@CHANNELS.add("speech", "the sound heard: MFCC, DTW to speech prototypes")
def _speech(encoder, reference) -> SpeechChannel:
    return SpeechChannel(encoder.projector(encoder.n_speech_prototypes))


@CHANNELS.add("gesture", "the gesture made: DTW to gesture prototypes (if any gesture)")
def _gesture(encoder, reference) -> GestureChannel | None:
    if not reference["gesture"]:
        return None  # the experiment has no gesture: no gesture columns
    projector = encoder.projector(encoder.n_gesture_prototypes)
    return GestureChannel(projector, encoder.absent_gesture, encoder.random_state)
