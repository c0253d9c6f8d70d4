"""The generalised context: one fixed-length vector per episode.

The vector is the concatenation of the registered context channels
(:mod:`gavagai.perception.channels`): the object's position; the hand's start
seen in every candidate framing (the paper's posH_f); the sound the microphone
heard through MFCC + DTW to speech prototypes; and, when the experiment has
gestures, the gesture through DTW to gesture prototypes (fitted on independent
episodes for the paper learner, on the demonstrations' own sounds and gestures
for the default one: ``gavagai.learning.presets.default_encoder``). The learner
is *not* told which part is linguistic: it sees only a matrix; ``columns_``
and ``names_`` exist for the report's figures.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from gavagai.perception.channels import CHANNELS, Observation, observe
from gavagai.perception.projector import PrototypeProjector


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
    width, quantile, at_most, max_fit
        Passed to both :class:`PrototypeProjector` (the kernel-width rule, whether
        the prototype counts are upper bounds, and how many perceptions at most the
        prototypes are found among).
    """

    def __init__(  # noqa: PLR0913 (estimator parameters, scikit-learn style)
        self,
        n_speech_prototypes: int = 3,
        n_gesture_prototypes: int = 3,
        framings: Sequence[str] = ("robot",),
        random_state=None,
        absent_gesture: str = "random",
        width: str = "prototype",
        quantile: float = 0.5,
        at_most: bool = False,
        max_fit: int | None = None,
    ) -> None:
        self.n_speech_prototypes = n_speech_prototypes
        self.n_gesture_prototypes = n_gesture_prototypes
        self.framings = tuple(framings)
        self.random_state = random_state
        self.absent_gesture = absent_gesture
        self.width = width
        self.quantile = quantile
        self.at_most = at_most
        self.max_fit = max_fit

    def projector(self, n_prototypes: int) -> PrototypeProjector:
        """A prototype projector with this encoder's width rule (for a channel)."""
        return PrototypeProjector(
            n_prototypes,
            random_state=self.random_state,
            width=self.width,
            quantile=self.quantile,
            at_most=self.at_most,
            max_fit=self.max_fit,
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
        none = np.zeros(2)
        reference = {
            "speech": [Observation("", none, none, w, sample_rate) for w in speech_episode],
            "gesture": [Observation("", none, none, None, 0, g) for g in gesture_episode or []],
        }
        self.channels_, self.columns_, names = {}, {}, []
        for entry in CHANNELS:
            channel = entry.make(self, reference)
            if channel is None:
                continue
            self.channels_[entry.name] = channel.fit(reference)
            self.columns_[entry.name] = slice(len(names), len(names) + len(channel.names_))
            names += channel.names_
        self.names_ = names
        return self

    def transform(self, observations: Sequence[Observation]) -> np.ndarray:
        """Context vectors (n, D) of ``observations`` (:class:`Observation`)."""
        observations = [o if isinstance(o, Observation) else observe(o) for o in observations]
        parts = [c.transform(observations) for c in self.channels_.values()]
        out = np.concatenate(parts, axis=1) if parts else np.zeros((len(observations), 0))
        return np.asarray(out, float).reshape(len(observations), len(self.names_))

    @property
    def speech_(self) -> PrototypeProjector:
        """The speech channel's fitted projector."""
        return self.channels_["speech"].projector

    @property
    def gesture_(self) -> PrototypeProjector | None:
        """The gesture channel's fitted projector (None: no gesture in the context)."""
        ch = self.channels_.get("gesture")
        return None if ch is None else ch.projector
