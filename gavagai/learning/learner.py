"""The learner: similarity -> grouping -> framing -> context model -> policies.

Two learners share every stage they can and differ where the paper's method
fails as printed (see ``docs/learners.md``):

- ``"paper"``: appendix VI as literally as it can work: min-symmetrised policy
  distance, Algorithm 1 (:class:`~gavagai.learning.grouping.PaperGrouping`),
  per-dimension Gaussian relevance score.
- ``"default"``: max-symmetrised distance, :class:`DefaultGrouping` (robust,
  leaves what resembles nothing ungrouped, principled framing tie-break), and
  the :class:`DiscriminantSelector` that is not outvoted by irrelevant dimensions.

Neither ever sees task labels or true framings: :meth:`Learner.fit` takes
context vectors and what the body did, nothing else.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gavagai.learning.grouping import DefaultGrouping, PaperGrouping
from gavagai.learning.ilogmr import ILOGMR
from gavagai.learning.selection import DiscriminantSelector, GaussianSelector
from gavagai.learning.similarity import similarity_tensor
from gavagai.perception.framings import get_framing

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

#: An object moved this far (paper units) by a demonstration means the teacher's
#: hand touched it: the group's reproductions then lower the hand to the object.
CONTACT_DISPLACEMENT = 0.05


@dataclass
class Demonstration:
    """What the learner has of one demonstration: context and what the body did.

    ``hand``/``velocity`` (T, 2) robot frame, paper units; ``object0``/``start``
    the context positions the framings are built on; ``duration`` in seconds;
    ``object_moved`` how far the object travelled during the demonstration.
    """

    hand: np.ndarray
    velocity: np.ndarray
    object0: np.ndarray
    start: np.ndarray
    duration: float
    object_moved: float = 0.0


class GroupPolicy:
    """ILO-GMR policy of one group in its framing: hand position -> hand velocity.

    With ``return_to_data`` (the default learner), a hand that has left the
    demonstrated states, where ILO-GMR can only extrapolate, is led back to
    the nearest demonstrated state. It happens at every start of an object- or
    start-framed task whose context puts the start somewhere no demonstration
    began: the paper's reproductions of such tasks drift (measured in
    ``docs/learners.md``). Within the "tube" of the demonstrations (their spread:
    see :func:`_tube_radius`) the
    policy is ILO-GMR plus a weak spring (``spring``, 1/s), across the direction
    of motion, towards the middle of the nearest demonstrated states; it stops
    the slow outward or inward drift of closed figures (corners overshot lap
    after lap; the paper's triangle drifting inwards); beyond the tube the command
    blends, over two more tube radii, into a move towards the nearest
    demonstrated state at the demonstrations' median speed.
    """

    spring = 3.0
    spring_neighbors = 8

    def __init__(
        self,
        regressor: ILOGMR,
        framing: str,
        states: Sequence[np.ndarray] | None = None,
        velocities: Sequence[np.ndarray] | None = None,
    ) -> None:
        self.regressor = regressor
        self.framing = get_framing(framing)
        self.return_to_data = states is not None
        if self.return_to_data:
            from scipy.spatial import cKDTree

            X = np.concatenate(states)
            self._tree = cKDTree(X)
            self._X = X
            self.tube_ = _tube_radius(states)
            speeds = np.linalg.norm(np.concatenate(velocities), axis=1)
            self.speed_ = float(np.median(speeds[speeds > 0.05 * speeds.max()]))

    def velocity(self, hand: np.ndarray, obj: np.ndarray, start: np.ndarray) -> np.ndarray:
        s = self.framing.states(np.asarray(hand, float)[None], obj, start)
        v = self.regressor.predict(s)[0]
        if self.return_to_data:
            dist, idx = self._tree.query(s[0], k=self.spring_neighbors)
            d = float(dist[0])
            nearest = (self._X[idx[0]] - s[0])[:2]
            # Spring towards the middle of the nearby demonstrations, across the
            # direction of motion only (along it, ILO-GMR alone sets the pace).
            centre = (self._X[idx].mean(0) - s[0])[:2]
            speed = np.linalg.norm(v)
            if speed > 1e-9:
                t = v / speed
                centre = centre - (centre @ t) * t
            w = float(np.clip((d - self.tube_) / (2 * self.tube_), 0.0, 1.0))
            # Back to the data at the demonstrations' speed, slowing down as it gets
            # close (a proportional approach: no overshoot and hunting).
            back = min(self.speed_, self.spring * d) * nearest / max(d, 1e-12)
            v = (1 - w) * (v + self.spring * centre) + w * back
        return self.framing.velocity_to_robot(v, obj, start)


def _moving_span(velocity: np.ndarray, fraction: float = 0.1, keep_end: bool = True) -> slice:
    """The samples from the first time the hand moves (to the last, or to the end).

    A demonstration starts at rest; those samples teach the policy "stay still
    here", which at a reproduction's start (always at rest) holds the hand back.
    Leading samples slower than ``fraction`` of the demonstration's top speed are
    left out of the default learner's policy data. The final rest is kept
    (``keep_end``): it is what teaches a reach or a push where to stop (without
    it the hand overshoots the last demonstrated point and hunts around it).
    """
    speed = np.linalg.norm(velocity, axis=1)
    moving = np.flatnonzero(speed >= fraction * speed.max()) if speed.max() > 0 else []
    if len(moving) < 2:
        return slice(None)
    return slice(int(moving[0]), None if keep_end else int(moving[-1]) + 1)


def _tube_radius(states: Sequence[np.ndarray]) -> float:
    """How far apart the demonstrations lie: the 90th percentile of the distance
    from a demonstration's points to the nearest point of another one.

    A high percentile, not the median: demonstrations of a closed figure nearly
    coincide on the figure (median 0.01 units) but fan out on the approach from
    different starts, and the policy must not override ILO-GMR anywhere the
    demonstrations went.
    """
    from scipy.spatial import cKDTree

    if len(states) < 2:
        return 0.1
    d = []
    for i, s in enumerate(states):
        others = np.concatenate([x for j, x in enumerate(states) if j != i])
        d.append(cKDTree(others).query(s)[0])
    # Floor: the hand's own size (0.1 units); tighter than that is no tube.
    return float(max(np.percentile(np.concatenate(d), 90), 0.05))


#: Moments at which a demonstration's track is sampled for the framing choice.
TRACK_SAMPLES = 50


def framed_track(states: np.ndarray, velocity: np.ndarray, n: int = TRACK_SAMPLES) -> np.ndarray:
    """States at ``n`` equally spaced moments from the first motion to the end: (n, d).

    Normalised time puts demonstrations of different durations side by side;
    it starts at the first motion (:func:`_moving_span`) so that the rest before
    it does not count as part of the movement.
    """
    s = np.asarray(states, float)[_moving_span(velocity)]
    t = np.linspace(0.0, 1.0, len(s))
    u = np.linspace(0.0, 1.0, n)
    return np.stack([np.interp(u, t, s[:, c]) for c in range(s.shape[1])], axis=1)


class Learner:
    """Unsupervised multi-task imitation learner (scikit-learn style).

    Parameters
    ----------
    framings : sequence of str
        Candidate framings (the learner's hypotheses, not the truth).
    variant : {"default", "paper"}
    n_neighbors, n_components : int
        ILO-GMR's local database size and mixture size.
    reg : float
        The default learner's ILO-GMR ridge (standardised units). Sparse
        neighbourhoods (four demonstrations, nearly collinear near the start)
        make the local regression slopes explode with the near-zero ridge the
        paper learner keeps; 0.05 keeps predictions at a test start within the
        neighbours' velocities (``docs/learners.md``).
    max_gap : float or None
        The default learner's similarity counts a point whose nearest point in the
        other demonstration is farther than this (paper units) as unexplained
        (chance level) instead of comparing directions with a far-away point:
        without a distance limit a straight push looks like any straight segment
        anywhere (reference notes; here: experiment 2's reaches and pushes merge
        in the start-origin framing).
    duration_margin : float
        The default learner's reproductions last this many times the group's
        median demonstration duration (the paper: the typical duration). A
        reproduction starts from rest and leaves the start more gently than the
        teacher did, so a reach or push cut at exactly the typical duration is
        cut before it arrives; extra time at the end is spent at rest (open
        figures) or on part of another lap (closed ones).
    policy : {"default", "paper"} or None
        How the groups' ILO-GMR policies are built (None: as ``variant``):
        "paper" uses every sample, the near-zero ridge, no return to data and
        the typical duration; "default" the choices documented above. For
        measuring one stage's effect on the same groups.
    grouping : estimator or None
        Replaces the variant's grouping (an object with ``fit(Delta)``,
        ``labels_``, ``n_groups_``, ``framings_``): for ablations.
    goals : bool
        The default grouping's framing choice accounts for where each group's
        movements go and converge (their framed tracks, see
        :class:`~gavagai.learning.grouping.DefaultGrouping`) as well as for their
        directions; ``False`` only to measure what that does. The paper
        learner's grouping has no such step (it is not used there).
    random_state : int or None
    """

    def __init__(  # noqa: PLR0913 (estimator parameters)
        self,
        framings: Sequence[str],
        variant: str = "default",
        n_neighbors: int = 20,
        n_components: int = 2,
        reg: float = 0.05,
        grouping=None,
        max_gap: float | None = 0.5,
        duration_margin: float = 1.3,
        policy: str | None = None,
        goals: bool = True,
        random_state=None,
    ) -> None:
        if variant not in ("default", "paper"):
            raise ValueError(f"unknown learner {variant!r}: expected 'default' or 'paper'")
        self.framings = tuple(framings)
        self.variant = variant
        self.n_neighbors = n_neighbors
        self.n_components = n_components
        self.reg = reg
        self.grouping = grouping
        self.max_gap = max_gap
        self.duration_margin = duration_margin
        self.policy = policy
        self.goals = goals
        self.random_state = random_state

    # -- learning -----------------------------------------------------------
    def _framed(self, demos: Sequence[Demonstration]):
        states, vels = [], []
        for name in self.framings:
            f = get_framing(name)
            states.append([f.states(d.hand, d.object0, d.start) for d in demos])
            vels.append([f.velocities(d.velocity, d.object0, d.start) for d in demos])
        return states, vels

    def fit(self, contexts: np.ndarray, demos: Sequence[Demonstration]) -> Learner:
        for name in self.framings:
            get_framing(name)  # an unknown framing raises KeyError before any work
        contexts = np.asarray(contexts, float)
        if len(contexts) != len(demos):
            raise ValueError("one context vector per demonstration")
        states, vels = self._framed(demos)
        paper = self.variant == "paper"
        if paper:
            self.delta_ = similarity_tensor(states, vels, "min")
        else:
            self.delta_ = similarity_tensor(states, vels, "max", max_gap=self.max_gap)
        if self.grouping is not None:
            import copy

            grouping = copy.deepcopy(self.grouping)
        elif paper:
            grouping = PaperGrouping(random_state=self.random_state)
        else:
            grouping = DefaultGrouping(
                framing_complexity=[get_framing(f).complexity for f in self.framings]
            )
        if isinstance(grouping, DefaultGrouping) and self.goals and not paper:
            v = vels[0]  # the same speeds in every framing (rotations keep them)
            tracks = [np.stack([framed_track(x, v[i]) for i, x in enumerate(s)]) for s in states]
            grouping.fit(self.delta_, tracks=tracks)
        else:
            grouping.fit(self.delta_)
        self.grouping_ = grouping
        self.labels_ = np.asarray(grouping.labels_)
        self.n_groups_ = int(grouping.n_groups_)
        self.group_framings_ = [self.framings[int(i)] for i in grouping.framings_]
        self.memberships_ = getattr(grouping, "memberships_", None)
        if self.n_groups_ == 0:
            raise RuntimeError("the grouping found no group of similar demonstrations")
        self.selector_ = (GaussianSelector() if paper else DiscriminantSelector()).fit(
            contexts, self.labels_
        )
        paper_policy = (self.policy or self.variant) == "paper"
        self.policies_, self.durations_, self.contact_ = [], [], []
        for g in range(self.n_groups_):
            members = np.flatnonzero(self.labels_ == g)
            fi = self.framings.index(self.group_framings_[g])
            keep = {m: slice(None) if paper_policy else _moving_span(vels[fi][m]) for m in members}
            X = np.concatenate([states[fi][m][keep[m]] for m in members])
            Y = np.concatenate([vels[fi][m][keep[m]] for m in members])
            reg = ILOGMR(
                n_neighbors=self.n_neighbors,
                n_components=self.n_components,
                reg=1e-5 if paper_policy else self.reg,
                scaling="isotropic",
                random_state=self.random_state,
            ).fit(X, Y)
            if paper_policy:
                policy = GroupPolicy(reg, self.group_framings_[g])
            else:
                member_states = [states[fi][m][keep[m]] for m in members]
                member_vels = [vels[fi][m][keep[m]] for m in members]
                policy = GroupPolicy(reg, self.group_framings_[g], member_states, member_vels)
            self.policies_.append(policy)
            median = float(np.median([demos[m].duration for m in members]))
            self.durations_.append(median * (1.0 if paper_policy else self.duration_margin))
            self.contact_.append(
                bool(np.median([demos[m].object_moved for m in members]) > CONTACT_DISPLACEMENT)
            )
        return self

    # -- reproduction -----------------------------------------------------------
    def select(self, contexts: np.ndarray) -> np.ndarray:
        """The group each context calls for."""
        return self.selector_.predict(np.atleast_2d(contexts))
