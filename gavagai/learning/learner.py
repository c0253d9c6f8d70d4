"""The learner: similarity -> grouping -> framing -> context model -> policies.

A :class:`Learner` is built from parts, one per stage, each an object with its
own parameters: a :class:`~gavagai.learning.similarity.Similarity`, a grouping
estimator (which also chooses each group's framing), a context selector and a
:class:`~gavagai.learning.policy.PolicyRecipe`. The paper's and the default
learner are two presets of parts (:mod:`gavagai.learning.presets`, the one
registry of learners); ``docs/learners.md`` measures what each default part
changes.

No part ever sees task labels or true framings: :meth:`Learner.fit` takes
context vectors and :class:`Demonstration` records, which have no task field.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gavagai.learning.context_regroup import ContextRegrouping
from gavagai.learning.grouping import DefaultGrouping
from gavagai.learning.policy import CONTACT_DISPLACEMENT, PolicyRecipe, moving_span
from gavagai.learning.selection import DiscriminantSelector, standard_scale
from gavagai.learning.similarity import Similarity
from gavagai.perception.framings import get_framing


@dataclass
class Demonstration:
    """What the learner has of one demonstration: context and what the body did.

    ``hand``/``velocity`` (T, 2) robot frame, paper units; ``object0``/``start``
    the context positions the framings are built on; ``duration`` in seconds;
    ``object_moved`` how far the object travelled during the demonstration, and
    ``object_shift`` (2,) its last minus its first position (None: not observed).
    """

    hand: np.ndarray
    velocity: np.ndarray
    object0: np.ndarray
    start: np.ndarray
    duration: float
    object_moved: float = 0.0
    object_shift: np.ndarray | None = None


#: Moments at which a demonstration's track is sampled for the framing choice.
TRACK_SAMPLES = 50


def framed_track(states: np.ndarray, velocity: np.ndarray, n: int = TRACK_SAMPLES) -> np.ndarray:
    """States at ``n`` equally spaced moments from the first motion to the end: (n, d).

    Normalised time puts demonstrations of different durations side by side;
    it starts at the first motion (:func:`moving_span`) so that the rest before
    it does not count as part of the movement.
    """
    s = np.asarray(states, float)[moving_span(velocity)]
    t = np.linspace(0.0, 1.0, len(s))
    u = np.linspace(0.0, 1.0, n)
    return np.stack([np.interp(u, t, s[:, c]) for c in range(s.shape[1])], axis=1)


def _moved(demos: Sequence[Demonstration]) -> np.ndarray:
    """Per demonstration: whether it moved the object (the hand touched it)."""
    return np.array([d.object_moved > CONTACT_DISPLACEMENT for d in demos])


def _group_contact(labels: np.ndarray, moved: np.ndarray) -> np.ndarray:
    """Per group: whether most of its demonstrations moved the object (``moved``: per
    demonstration, :func:`_moved`)."""
    return np.array([moved[labels == g].mean() > 0.5 for g in range(labels.max() + 1)], bool)


class _ContextSpread:
    """Whether a context lies within a group's contexts as far as members lie within theirs.

    Mahalanobis distance to the group's mean under the within-group covariance
    pooled over all groups (standardised columns, Ledoit-Wolf shrinkage, as the
    selector pools it). A member's distance is taken to the mean of the others
    (closed form: ``n / (n - 1)`` times its distance to the group's mean), so a
    new context is compared with what the grouped demonstrations themselves show:
    typical when no farther from the group's mean than the farthest member of any
    group is from the rest of its own (``reach_`` per group; a context is compared
    with their maximum, since the covariance is pooled and a group of four bounds a fifth
    member only about four times in five: development seeds 0-79, 6 experiments
    better with the maximum, 5 with the group's own, none worse). The selector must
    name a group for any context; this says whether the context looks like that group's.
    """

    def __init__(self, contexts: np.ndarray, labels: np.ndarray) -> None:
        from sklearn.covariance import ledoit_wolf

        keep = labels >= 0
        x = contexts[keep]
        self.mean_, self.scale_ = standard_scale(x)
        z, g = (x - self.mean_) / self.scale_, labels[keep]
        self.centres_ = np.array([z[g == k].mean(0) for k in range(labels.max() + 1)])
        resid = z - self.centres_[g]
        self.precision_ = np.linalg.pinv(ledoit_wolf(resid, assume_centered=True)[0])
        self.reach_ = np.zeros(len(self.centres_))
        for k in range(len(self.centres_)):
            n = int(np.sum(g == k))
            if n > 1:  # a lone member shows no spread
                self.reach_[k] = np.max(self._distance(z[g == k], k)) * (n / (n - 1)) ** 2

    def _distance(self, z: np.ndarray, k: int) -> np.ndarray:
        r = np.atleast_2d(z) - self.centres_[k]
        return np.einsum("ij,jk,ik->i", r, self.precision_, r)

    def __call__(self, context: np.ndarray, k: int) -> bool:
        z = (np.asarray(context, float) - self.mean_) / self.scale_
        return bool(self._distance(z, k)[0] <= self.reach_.max())


class NoGroupFound(RuntimeError):
    """The grouping found no two demonstrations alike: a fact about the data (too few
    demonstrations of each task, or all unlike each other), not a bug."""


class Learner:
    """Unsupervised multi-task imitation learner built from parts (scikit-learn style).

    Parameters
    ----------
    framings : sequence of str
        Candidate framings (the learner's hypotheses, not the truth).
    similarity : Similarity or None
        Compares the demonstrations in every framing (None: ``Similarity()``,
        the default learner's max-symmetrised distance with a gap).
    grouping : estimator or None
        ``fit(Delta)`` with ``labels_``, ``n_groups_`` and ``framings_`` (None:
        :class:`DefaultGrouping`). It is copied at each fit; a ``None``
        ``framing_complexity`` or ``random_state`` of it is filled from the
        learner's framings and ``random_state``.
    selector : estimator or None
        ``fit(contexts, labels)`` / ``predict(contexts)`` (None:
        :class:`DiscriminantSelector`).
    policy : PolicyRecipe or None
        How each group's policy is built (None: ``PolicyRecipe()``).
    goals : bool
        A :class:`DefaultGrouping` also sees each demonstration's framed track
        (where its movement goes and converges) when choosing framings;
        ``False`` only to measure what that does.
    effects : bool
        A :class:`DefaultGrouping` also sees where each demonstration moved the
        object (``object_shift``, along each framing's axes): a group that moves
        it keeps only the framings in which the directions of its pushes agree.
    contact : bool
        A :class:`DefaultGrouping` never groups a demonstration that moved the
        object (by more than :data:`CONTACT_DISPLACEMENT`) with one that did not.
    regroup : ContextRegrouping or None
        Splits a group whose movements end in two places and whose contexts
        differ, and joins groups of one framing whose contexts no channel tells
        apart (:mod:`gavagai.learning.context_regroup`); None: off.
    adopt : bool
        A demonstration the grouping left out joins the group that its context
        selects when its movement is also most like that group's (highest mean
        pair similarity, each group in its framing), its context lies within
        that group's as far as grouped demonstrations lie within their own groups
        (:class:`_ContextSpread`: the selector names some group for any context)
        and it moved the object as
        the group does; only among two or more groups, since with one the
        two answers agree whatever they are. Needs a grouping with ``pair_weights_``
        (:class:`DefaultGrouping`). Development seeds 0-79: of 17 demonstrations
        left out, the two agreed for 10 and named the true task each time; the
        7 where they disagreed stay out (docs/learners.md, "Adoption"). Without
        the context check, experiment 2's task 7 reaches (which the paper leaves
        out) joined the groups of tasks 1-6 in seeds 2, 3, 4, 7, 8 of 0-9.
    reassign : bool
        Before adoption, a grouped demonstration moves to another group when
        the same two answers, asked as ``adopt`` asks them, both name that
        group (its movement compared with the other members of its own group,
        never with itself; the selector fitted with it where it is, which
        pulls the context's answer towards the group it leaves). Only members
        of groups of three or more, and never so many of one group that it is
        left a single demonstration (lowest index first); every decision sees
        the same groups. A stray of one task in another's group costs both
        tasks (docs/learners.md, "Reassignment"). Needs ``pair_weights_`` as
        ``adopt`` does.
    random_state : int or None

    Attributes
    ----------
    adopted_ : ndarray of int
        The demonstrations ``adopt`` gave a group (empty when off).
    reassigned_ : ndarray of int
        The demonstrations ``reassign`` moved to another group (empty when off).
    """

    def __init__(  # noqa: PLR0913 (one parameter per part, scikit-learn style)
        self,
        framings: Sequence[str],
        similarity: Similarity | None = None,
        grouping=None,
        selector=None,
        policy: PolicyRecipe | None = None,
        goals: bool = True,
        contact: bool = True,
        regroup: ContextRegrouping | None = None,
        adopt: bool = False,
        effects: bool = False,
        reassign: bool = False,
        random_state=None,
    ) -> None:
        self.framings = tuple(framings)
        self.similarity = similarity
        self.grouping = grouping
        self.selector = selector
        self.policy = policy
        self.goals = goals
        self.contact = contact
        self.regroup = regroup
        self.adopt = adopt
        self.effects = effects
        self.reassign = reassign
        self.random_state = random_state

    # -- learning -----------------------------------------------------------
    def _framed(self, demos: Sequence[Demonstration]):
        states, vels = [], []
        for name in self.framings:
            f = get_framing(name)
            states.append([f.states(d.hand, d.object0, d.start) for d in demos])
            vels.append([f.velocities(d.velocity, d.object0, d.start) for d in demos])
        return states, vels

    def _grouping(self):
        grouping = copy.deepcopy(self.grouping) if self.grouping is not None else DefaultGrouping()
        if getattr(grouping, "framing_complexity", False) is None:
            grouping.framing_complexity = [get_framing(f).complexity for f in self.framings]
        if getattr(grouping, "random_state", False) is None:
            grouping.random_state = self.random_state
        return grouping

    def fit(
        self,
        contexts: np.ndarray,
        demos: Sequence[Demonstration],
        channels: Sequence[slice] | None = None,
    ) -> Learner:
        """Group ``demos``, give each group a framing, a context model and a policy.

        ``channels`` (optional): the column blocks of ``contexts`` that come from one
        sense each (:attr:`ContextEncoder.columns_`), for ``regroup``; None: one block.
        """
        for name in self.framings:
            get_framing(name)  # an unknown framing raises KeyError before any work
        contexts = np.asarray(contexts, float)
        if len(contexts) != len(demos):
            raise ValueError("one context vector per demonstration")
        states, vels = self._framed(demos)
        self.delta_ = (self.similarity or Similarity())(states, vels)
        self.grouping_ = self._fit_grouping(states, vels, demos)
        labels, framings = self._regroup(contexts, states, demos, channels)
        labels = self._reassign(contexts, labels, framings, demos)
        labels = self._adopt(contexts, labels, framings, demos)
        self.labels_ = np.asarray(labels)
        self.n_groups_ = len(framings)
        self.group_framings_ = [self.framings[int(i)] for i in framings]
        self.memberships_ = getattr(self.grouping_, "memberships_", None)
        if self.n_groups_ == 0:
            raise NoGroupFound("the grouping found no group of similar demonstrations")
        self.selector_ = self._new_selector().fit(contexts, self.labels_)
        self._fit_policies(demos, states, vels)
        return self

    def _regroup(self, contexts, states, demos, channels) -> tuple[np.ndarray, np.ndarray]:
        """The grouping's labels and framings, regrouped by context if ``regroup``."""
        labels, framings = np.asarray(self.grouping_.labels_), self.grouping_.framings_
        self.regroup_ = None
        if self.regroup is None:
            return labels, framings
        contact = _group_contact(labels, _moved(demos))
        ends = [np.array([s[-1] for s in states_f]) for states_f in states]
        weights = getattr(self.grouping_, "pair_weights_", None)
        self.regroup_ = copy.deepcopy(self.regroup).fit(
            contexts,
            labels,
            framings,
            contact,
            channels,
            ends,
            states,
            alike=None if weights is None else weights.block,
        )
        return self.regroup_.labels_, self.regroup_.framings_

    def _new_selector(self):
        """A fresh copy of ``selector`` (None: :class:`DiscriminantSelector`)."""
        return copy.deepcopy(self.selector) if self.selector is not None else DiscriminantSelector()

    def _agreed(self, contexts, labels, framings, demos, rows) -> np.ndarray:
        """Per demonstration of ``rows``: the group that its context selects when its
        movement is also most like that group's, its context lies within that
        group's (:class:`_ContextSpread`) and it moved the object as the group
        does; -1 where they disagree (``adopt`` in the class docstring). A member
        of a group is compared with the group's other members only."""
        weights = getattr(self.grouping_, "pair_weights_", None)
        if weights is None:
            raise ValueError(
                "adopt and reassign need a grouping with pair_weights_ (DefaultGrouping)"
            )
        if not len(rows):  # e.g. no group of three to reassign from (two per task)
            return np.full(0, -1)
        chosen = self._new_selector().fit(contexts, labels).predict(contexts[rows])
        members = [np.flatnonzero(labels == g) for g in range(labels.max() + 1)]
        moved = _moved(demos)
        contact = _group_contact(labels, moved)
        typical = _ContextSpread(contexts, labels)
        agreed = np.full(len(rows), -1)
        w = weights.block
        for n, (i, g) in enumerate(zip(rows, chosen, strict=True)):
            like = [w(framings[h], [i], m[m != i])[0].mean() for h, m in enumerate(members)]
            if int(np.argmax(like)) == g and moved[i] == contact[g] and typical(contexts[i], g):
                agreed[n] = g
        return agreed

    def _adopt(self, contexts, labels, framings, demos) -> np.ndarray:
        """Labels with the left-out demonstrations that ``adopt`` places (class docstring)."""
        labels = np.asarray(labels, int).copy()
        lone = np.flatnonzero(labels < 0)
        self.adopted_ = np.zeros(0, int)
        if not self.adopt or not len(lone) or labels.max() < 1:
            return labels  # with one group, neither the context nor the movement chooses
        agreed = self._agreed(contexts, labels, framings, demos, lone)
        labels[lone] = np.where(agreed >= 0, agreed, labels[lone])
        self.adopted_ = lone[agreed >= 0]
        return labels

    def _reassign(self, contexts, labels, framings, demos) -> np.ndarray:
        """Labels with the members that ``reassign`` moves (class docstring)."""
        labels = np.asarray(labels, int).copy()
        self.reassigned_ = np.zeros(0, int)
        if not self.reassign or labels.max() < 1:
            return labels
        sizes = np.bincount(labels[labels >= 0])
        rows = np.flatnonzero((labels >= 0) & (sizes[np.maximum(labels, 0)] >= 3))
        agreed = self._agreed(contexts, labels, framings, demos, rows)
        moves = []
        for i, g in zip(rows, agreed, strict=True):  # index order: deterministic
            h = labels[i]
            if g >= 0 and g != h and sizes[h] > 2:  # never leave a group one member
                sizes[h] -= 1
                moves.append((i, g))
        for i, g in moves:  # after the loop: every decision saw the same groups
            labels[i] = g
        self.reassigned_ = np.array([i for i, _ in moves], int)
        return labels

    def _fit_grouping(self, states, vels, demos):
        grouping = self._grouping()
        if not isinstance(grouping, DefaultGrouping):
            return grouping.fit(self.delta_)
        tracks = moved = None
        if self.goals:
            v = vels[0]  # the same speeds in every framing (rotations keep them)
            tracks = [np.stack([framed_track(x, v[i]) for i, x in enumerate(s)]) for s in states]
        if self.contact:
            moved = _moved(demos)
        return grouping.fit(self.delta_, tracks=tracks, moved=moved, shifts=self._shifts(demos))

    def _shifts(self, demos) -> list[np.ndarray] | None:
        """Per framing, each demonstration's object shift along the framing's axes
        (N, 2), for the effect's direction (``DefaultGrouping.fit``); None when
        ``effects`` is off or no demonstration says where the object went."""
        if not self.effects or all(d.object_shift is None for d in demos):
            return None
        out = []
        for name in self.framings:
            f = get_framing(name)
            rows = [
                np.zeros(2)
                if d.object_shift is None
                else f.velocities(np.asarray(d.object_shift, float)[None], d.object0, d.start)[0]
                for d in demos
            ]
            out.append(np.array(rows)[:, :2])
        return out

    def _fit_policies(self, demos, states, vels) -> None:
        recipe = self.policy or PolicyRecipe()
        self.policies_, self.durations_, self.contact_ = [], [], []
        for g in range(self.n_groups_):
            members = np.flatnonzero(self.labels_ == g)
            fi = self.framings.index(self.group_framings_[g])
            policy, duration = recipe.build(
                [states[fi][m] for m in members],
                [vels[fi][m] for m in members],
                self.group_framings_[g],
                [demos[m].duration for m in members],
                random_state=self.random_state,
            )
            self.policies_.append(policy)
            self.durations_.append(duration)
            moved = np.median([demos[m].object_moved for m in members])
            self.contact_.append(bool(moved > CONTACT_DISPLACEMENT))

    # -- reproduction -----------------------------------------------------------
    def select(self, contexts: np.ndarray) -> np.ndarray:
        """The group each context calls for."""
        return self.selector_.predict(np.atleast_2d(contexts))
