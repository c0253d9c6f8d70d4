"""A group's policy: ILO-GMR in the group's framing, and how it is built.

:class:`PolicyRecipe` is the learner part that turns a group's framed
demonstrations into a :class:`GroupPolicy` and a reproduction duration; its
``paper`` and ``default`` forms differ in the choices ``docs/learners.md``
measures (leading rest left out, ridge, return to the data, duration margin).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gavagai.learning.ilogmr import ILOGMR
from gavagai.perception.framings import get_framing, is_builtin

#: An object moved this far (paper units) by a demonstration means the teacher's
#: hand touched it: the group's reproductions then lower the hand to the object.
CONTACT_DISPLACEMENT = 0.05

#: How a reproduction's length is chosen (:attr:`PolicyRecipe.timing`).
TIMINGS = ("nearest-start", "median")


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
    of motion, towards the middle of the demonstrations: the mean of each
    demonstration's nearest state within the tube (:meth:`_centre`). It stops
    the slow outward or inward drift of closed figures (corners overshot lap
    after lap; the paper's triangle drifting inwards); beyond the tube the command
    blends, over two more tube radii, into a move towards the nearest
    demonstrated state at the demonstrations' median speed.

    The body holds each command for one control period (:meth:`command`). With
    ``hold="midpoint"`` (the default learner) the command is the velocity at the
    middle of the step it will drive, as the explicit midpoint rule integrates
    ``dx/dt = v(x)``; ``hold="start"`` (the paper's reading) takes it where the
    hand is, which is Euler's rule, and a rotating field integrated by Euler
    spirals outwards: at 20 Hz it drew experiment 1's small square 0.08 units too
    large (seed 2, every test failed; ``docs/learners.md``, "Policies").
    """

    spring = 3.0
    #: How :meth:`command` turns the field into one period's command.
    HOLDS = ("start", "midpoint")

    def __init__(
        self,
        regressor: ILOGMR,
        framing: str,
        states: Sequence[np.ndarray] | None = None,
        velocities: Sequence[np.ndarray] | None = None,
        hold: str = "start",
        timing: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        if hold not in self.HOLDS:
            raise ValueError(f"hold must be one of {self.HOLDS}, got {hold!r}")
        self.hold = hold
        #: (framed starts (m, d), durations (m,)) of the members, with the margin
        #: (:attr:`PolicyRecipe.timing`); None: every reproduction lasts the typical.
        self.timing_ = timing
        self.regressor = regressor
        self.framing = get_framing(framing)
        self.return_to_data = states is not None
        if self.return_to_data:
            from scipy.spatial import cKDTree

            X = np.concatenate(states)
            self._tree = cKDTree(X)
            self._X = X
            self._owner = np.repeat(np.arange(len(states)), [len(x) for x in states])
            self.tube_ = _tube_radius(states)
            speeds = np.linalg.norm(np.concatenate(velocities), axis=1)
            self.speed_ = float(np.median(speeds[speeds > 0.05 * speeds.max()]))

    def _centre(self, state: np.ndarray, d: float) -> np.ndarray:
        """From ``state`` to the mean of each demonstration's nearest state within the
        tube (within ``d``, the nearest distance, when that is farther).

        One state per demonstration: the 8 nearest states, as before, all lay on
        the nearest few demonstrations once there were dozens, and a closed
        figure drawn at slightly different sizes was reproduced along the
        outermost ones (exp1's small square at 40 demonstrations per task:
        coverage 0.83, every test failed; docs/learners.md, "Policies").
        """
        ball = np.asarray(self._tree.query_ball_point(state, r=max(self.tube_, d) * (1 + 1e-9)))
        dist = np.linalg.norm(self._X[ball] - state, axis=1)
        order = ball[np.argsort(dist, kind="stable")]
        _, first = np.unique(self._owner[order], return_index=True)
        return (self._X[order[first]].mean(0) - state)[:2]

    @property
    def portable(self) -> bool:
        """Whether another process can rebuild this policy from its pickle: its
        framing travels by name (framings hold local functions, which do not
        pickle), so it must be one every process registers."""
        return is_builtin(self.framing.name)

    def __getstate__(self) -> dict:
        return {**self.__dict__, "framing": self.framing.name}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update({**state, "framing": get_framing(state["framing"])})

    def duration(self, start: np.ndarray, obj: np.ndarray, typical: float) -> float:
        """How long a reproduction from ``start`` with the object at ``obj`` lasts:
        ``typical``, or the member whose framed start is nearest this one's, if longer."""
        if self.timing_ is None:
            return float(typical)
        starts, durations = self.timing_
        s = self.framing.states(np.asarray(start, float)[None], obj, start)[0]
        nearest = int(np.argmin(np.linalg.norm(starts - s, axis=1)))
        return max(float(typical), float(durations[nearest]))

    def command(
        self, hand: np.ndarray, obj: np.ndarray, start: np.ndarray, period: float
    ) -> np.ndarray:
        """The robot-frame velocity to hold for the next ``period`` seconds.

        ``"midpoint"``: :meth:`velocity` half a period ahead along the velocity here
        (two evaluations; the step's error falls from second to third order in
        ``period``). ``"start"``: :meth:`velocity` here.
        """
        v = self.velocity(hand, obj, start)
        if self.hold == "midpoint":
            v = self.velocity(np.asarray(hand, float) + 0.5 * period * v, obj, start)
        return v

    def velocity(self, hand: np.ndarray, obj: np.ndarray, start: np.ndarray) -> np.ndarray:
        """The policy's robot-frame hand velocity with the hand at ``hand``."""
        s = self.framing.states(np.asarray(hand, float)[None], obj, start)
        v = self.regressor.predict(s)[0]
        if self.return_to_data:
            dist, idx = self._tree.query(s[0])
            d = float(dist)
            nearest = (self._X[idx] - s[0])[:2]
            # Spring towards the middle of the nearby demonstrations, across the
            # direction of motion only (along it, ILO-GMR alone sets the pace).
            centre = self._centre(s[0], d)
            speed = np.linalg.norm(v)
            if speed > 1e-9:
                # A centre behind the hand and off the data: the hand has run past
                # where the demonstrations ended, and ILO-GMR's extrapolation crept
                # on there (a LASA stroke, seed 22: 0.1 units past the end). That part
                # of the pull is kept, in proportion to how far off the data the hand
                # is (none on it: at a closed figure's start, which is also its end,
                # the final rest would hold the hand still).
                t = v / speed
                along = centre @ t
                keep = min(d / self.tube_, 1.0) if along < 0 else 0.0
                centre = centre - (1.0 - keep) * along * t
            w = float(np.clip((d - self.tube_) / (2 * self.tube_), 0.0, 1.0))
            # Back to the data at the demonstrations' speed, slowing down as it gets
            # close (a proportional approach: no overshoot and hunting).
            back = min(self.speed_, self.spring * d) * nearest / max(d, 1e-12)
            v = (1 - w) * (v + self.spring * centre) + w * back
        return self.framing.velocity_to_robot(v, obj, start)


def moving_span(velocity: np.ndarray, fraction: float = 0.1, keep_end: bool = True) -> slice:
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


def _nearest_other(states: Sequence[np.ndarray]) -> list[np.ndarray]:
    """Per demonstration, each point's distance to the nearest point of another one.

    Exact, without a tree of all-but-one demonstration for each of them (``m``
    trees of ``(m - 1) T`` points, 0.44 s for a group of 100): the demonstrations
    are halved again and again, and each half queries a tree of the other half, so
    a point meets every other demonstration in one of ``log2 m`` sibling trees
    and each level builds trees of ``m T`` points in all. Same distances, bit for
    bit (tested against the leave-one-out trees).
    """
    from scipy.spatial import cKDTree

    best = [np.full(len(s), np.inf) for s in states]

    def halve(ids: list[int]) -> None:
        if len(ids) < 2:
            return
        left, right = ids[: len(ids) // 2], ids[len(ids) // 2 :]
        for query, other in ((left, right), (right, left)):
            tree = cKDTree(np.concatenate([states[j] for j in other]))
            for i in query:
                np.minimum(best[i], tree.query(states[i])[0], out=best[i])
        halve(left)
        halve(right)

    halve(list(range(len(states))))
    return best


def _tube_radius(states: Sequence[np.ndarray]) -> float:
    """How far apart the demonstrations lie: the 90th percentile of the distance
    from a demonstration's points to the nearest point of another one.

    A high percentile, not the median: demonstrations of a closed figure nearly
    coincide on the figure (median 0.01 units) but fan out on the approach from
    different starts, and the policy must not override ILO-GMR anywhere the
    demonstrations went.
    """
    if len(states) < 2:
        return 0.1
    d = np.concatenate(_nearest_other(states))
    # Floor: the hand's own size (0.1 units); tighter than that is no tube.
    return float(max(np.percentile(d, 90), 0.05))


@dataclass(frozen=True)
class PolicyRecipe:
    """How a group's policy and reproduction duration are built from its members.

    Parameters
    ----------
    n_neighbors, n_components : int
        ILO-GMR's local database size and mixture size.
    reg : float
        ILO-GMR's ridge (standardised units). Sparse neighbourhoods (four
        demonstrations, nearly collinear near the start) make the local
        regression slopes explode with the paper's near-zero ridge; 0.05 keeps
        predictions at a test start within the neighbours' velocities
        (``docs/learners.md``).
    trim_rest : bool
        Leave each demonstration's leading rest out of the policy data
        (:func:`moving_span`), and its final rest too where it ends where it began
        (within the demonstrations' tube of its start: a figure drawn from the hand
        start), since there that rest is at every reproduction's start.
    return_to_data : bool
        A hand that left the demonstrated states is led back to them
        (:class:`GroupPolicy`).
    duration_margin : float
        Reproductions last this many times the group's median demonstration
        duration. A reproduction starts from rest and leaves the start more gently
        than the teacher did, so a reach or push cut at exactly the typical
        duration is cut before it arrives.
    timing : {"nearest-start", "median"}
        ``"nearest-start"``: a reproduction lasts at least as long as the member
        whose start, seen in the group's framing, is nearest its own (times the
        margin; :meth:`GroupPolicy.duration`), never less than the median: a reach
        from far takes longer than one from near, and the median of a group whose
        starts vary cut the far ones before they arrived. ``"median"``: the
        median only (the paper's reading).
    hold : {"midpoint", "start"}
        Where in a control period the policy is asked for the command the body
        holds over it (:meth:`GroupPolicy.command`): at its middle, or where the
        hand is at its start (Euler's rule, the paper's reading).
    """

    n_neighbors: int = 20
    n_components: int = 2
    reg: float = 0.05
    trim_rest: bool = True
    return_to_data: bool = True
    duration_margin: float = 1.3
    hold: str = "midpoint"
    timing: str = "nearest-start"

    def __post_init__(self) -> None:
        for name in ("n_neighbors", "n_components"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        if not (np.isfinite(self.reg) and self.reg >= 0):
            raise ValueError(f"reg must be >= 0, got {self.reg!r}")
        if not (np.isfinite(self.duration_margin) and self.duration_margin > 0):
            raise ValueError(f"duration_margin must be > 0, got {self.duration_margin!r}")
        if self.hold not in GroupPolicy.HOLDS:
            raise ValueError(f"hold must be one of {GroupPolicy.HOLDS}, got {self.hold!r}")
        if self.timing not in TIMINGS:
            raise ValueError(f"timing must be one of {TIMINGS}, got {self.timing!r}")

    @classmethod
    def paper(cls, n_neighbors: int = 20, n_components: int = 2) -> PolicyRecipe:
        """The paper's policy: every sample, a near-zero ridge, the typical duration."""
        return cls(
            n_neighbors,
            n_components,
            reg=1e-5,
            trim_rest=False,
            return_to_data=False,
            duration_margin=1.0,
            hold="start",
            timing="median",
        )

    def build(
        self,
        states: Sequence[np.ndarray],
        velocities: Sequence[np.ndarray],
        framing: str,
        durations: Sequence[float],
        random_state=None,
    ) -> tuple[GroupPolicy, float]:
        """The policy of one group (its members' framed states and velocities) and
        how long its reproductions last."""
        keep = [slice(None)] * len(states)
        if self.trim_rest:
            # A demonstration that ends where it began (a figure drawn from the hand
            # start) loses its final rest too: there it would teach "stay still" at
            # every reproduction's start.
            tube = _tube_radius(states)
            keep = [
                moving_span(v, keep_end=bool(np.linalg.norm(s[-1] - s[0]) > tube))
                for s, v in zip(states, velocities, strict=True)
            ]
        X = [s[k] for s, k in zip(states, keep, strict=True)]
        Y = [v[k] for v, k in zip(velocities, keep, strict=True)]
        reg = ILOGMR(
            n_neighbors=self.n_neighbors,
            n_components=self.n_components,
            reg=self.reg,
            scaling="isotropic",
            random_state=random_state,
        ).fit(np.concatenate(X), np.concatenate(Y))
        timing = None
        if self.timing == "nearest-start":
            starts = np.array([s[0] for s in states])  # before the leading rest is cut
            timing = (starts, np.asarray(durations, float) * self.duration_margin)
        data = (X, Y) if self.return_to_data else (None, None)
        policy = GroupPolicy(reg, framing, *data, hold=self.hold, timing=timing)
        return policy, float(np.median(durations)) * self.duration_margin
