"""The generalised context: one fixed-length vector per episode.

The learner perceives the object's position, the hand's start, the sound the
microphone heard and (when the experiment has gestures) the gesture, and turns
them into one vector: the object's position; the hand's start seen in every
candidate framing (as the paper's posH_f: "perceived in several systems of
coordinates"), so that a trigger such as "the hand starts far from (0, 0)" is a
plain coordinate in a start-to-target framing; the sound through MFCC + DTW to
speech prototypes; the gesture through DTW to gesture prototypes (fitted on
independent episodes for the paper learner, on the demonstrations' own sounds and
gestures for the default one: ``gavagai.learning.presets.default_encoder``). It is *not*
told which part is linguistic: downstream code sees only a matrix, and the
column names exist for the report's figures.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from gavagai.perception.audio import mfcc
from gavagai.perception.framings import get_framing
from gavagai.perception.projector import PrototypeProjector, gesture_features


class ContextEncoder:
    """Fit prototypes on independent episodes; map episodes to context vectors.

    Parameters
    ----------
    n_speech_prototypes : int
        Dimension of the speech projection (the paper: 3).
    n_gesture_prototypes : int
        Dimension of the gesture projection (the paper: 3).
    framings : sequence of str
        The learner's candidate framings: the hand start is given in each one
        that is not a concatenation (a concatenation repeats its parts).
    random_state : int or None
        Seeds the prototype search and the "no gesture" points.
    absent_gesture : {"random", "still"}
        What an episode without a gesture is perceived as. ``"random"`` (the
        paper's): a random point of the unit cube. ``"still"``: the hand did not
        move, a path with no shape (:func:`gesture_features` of one point), projected
        like any other gesture -- every such episode gets the same features.
    width, quantile, at_most
        Passed to both :class:`PrototypeProjector` (the kernel-width rule and
        whether the prototype counts are upper bounds).
    """

    def __init__(
        self,
        n_speech_prototypes: int = 3,
        n_gesture_prototypes: int = 3,
        framings: Sequence[str] = ("robot",),
        random_state=None,
        absent_gesture: str = "random",
        width: str = "prototype",
        quantile: float = 0.5,
        at_most: bool = False,
    ) -> None:
        self.n_speech_prototypes = n_speech_prototypes
        self.n_gesture_prototypes = n_gesture_prototypes
        self.framings = tuple(framings)
        self.random_state = random_state
        self.absent_gesture = absent_gesture
        self.width = width
        self.quantile = quantile
        self.at_most = at_most

    def _projector(self, n_prototypes: int) -> PrototypeProjector:
        return PrototypeProjector(
            n_prototypes,
            random_state=self.random_state,
            width=self.width,
            quantile=self.quantile,
            at_most=self.at_most,
        )

    def fit(
        self,
        speech_episode: Sequence[np.ndarray],
        sample_rate: int,
        gesture_episode: Sequence[np.ndarray] | None = None,
    ) -> ContextEncoder:
        """Fit the speech prototypes on ``speech_episode`` (waves), the gesture ones on
        ``gesture_episode`` (paths; None or empty: the context has no gesture part)."""
        if self.absent_gesture not in ("random", "still"):
            raise ValueError(f"absent_gesture must be 'random' or 'still': {self.absent_gesture!r}")
        self.speech_ = self._projector(self.n_speech_prototypes)
        self.speech_.fit([mfcc(w, sample_rate) for w in speech_episode])
        self.gesture_ = None
        if gesture_episode:
            self.gesture_ = self._projector(self.n_gesture_prototypes).fit(
                [gesture_features(g) for g in gesture_episode]
            )
        self.start_framings_ = [f for f in self.framings if not get_framing(f).concat]
        if "robot" not in self.start_framings_:
            self.start_framings_.insert(0, "robot")
        names = ["object.x", "object.y"]
        for f in self.start_framings_:
            names += [f"start@{f}.x", f"start@{f}.y"]
        names += [f"speech.{i}" for i in range(len(self.speech_.prototypes_))]
        if self.gesture_ is not None:
            names += [f"gesture.{i}" for i in range(len(self.gesture_.prototypes_))]
        self.names_ = names
        return self

    def transform(self, episodes, sample_rate: int | None = None) -> np.ndarray:
        """Context vectors (n, D) of ``episodes`` (objects with object/start/audio/gesture)."""
        rows = []
        sounds = [mfcc(ep.audio, sample_rate or ep.sample_rate) for ep in episodes]
        speech = self.speech_.transform(sounds)
        gest = None
        if self.gesture_ is not None:
            gest = self._gestures(episodes)
        for i, ep in enumerate(episodes):
            obj, start = np.asarray(ep.object, float), np.asarray(ep.start, float)
            parts = [obj]
            for f in self.start_framings_:
                parts.append(get_framing(f).states(start[None], obj, start)[0])
            parts.append(speech[i])
            if gest is not None:
                parts.append(gest[i])
            rows.append(np.concatenate(parts))
        return np.asarray(rows, float).reshape(len(rows), len(self.names_))  # (0, D) for none

    def _gestures(self, episodes) -> np.ndarray:
        """Gesture features (n, n_gesture_prototypes); see ``absent_gesture``."""
        gest = np.empty((len(episodes), len(self.gesture_.prototypes_)))
        still = np.zeros((1, 2))
        if self.absent_gesture == "still":
            paths = [still if ep.gesture is None else ep.gesture for ep in episodes]
            return self.gesture_.transform([gesture_features(p) for p in paths])
        made = [i for i, ep in enumerate(episodes) if ep.gesture is not None]
        if made:
            gest[made] = self.gesture_.transform(
                [gesture_features(episodes[i].gesture) for i in made]
            )
        for i, ep in enumerate(episodes):
            if ep.gesture is None:
                gest[i] = self.no_gesture(ep.id)
        return gest

    def no_gesture(self, episode_id: str) -> np.ndarray:
        """A random point of the gesture space when the teacher makes no gesture.

        Drawn uniformly in the unit cube (the kernel's range), as the paper does
        ("a random point in this 3D manifold"); seeded by the encoder's seed and
        the episode id so that it does not depend on episode order.
        """
        key = [int.from_bytes(episode_id.encode(), "little") % (2**32)]
        rng = np.random.default_rng(np.random.SeedSequence([self.random_state or 0, 7, *key]))
        return rng.uniform(0.0, 1.0, len(self.gesture_.prototypes_))
