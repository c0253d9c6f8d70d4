"""Regrouping by the context: a group per trigger, where the policies allow it.

A task is a policy *and* the part of the context that triggers it, and two tasks
never share their trigger (the spec loader refuses contexts that can coincide).
The grouping sees policies only, and makes two kinds of error the context can
mend:

* **It splits a task** whose demonstrations it cannot chain together: a LASA
  shape whose human demonstrations take two routes (``Multi_Models_*``), a
  figure entered from either side. The pieces have one framing and, drawn from
  one task, the same distribution of contexts in every channel.
* **It merges two tasks** whose movements agree in direction wherever they come
  close: two pushes along one heading that stop at different distances, reaches
  to two nearby targets. Their demonstrations end in two separate places and
  their triggers differ.

Both tests compare contexts channel by channel (a channel is a block of context
columns from one sense: the object's position, the hand start, speech, gesture;
which of them is linguistic is not known and not needed). Within a channel,
standardised over the grouped demonstrations, each member of one set looks for
its nearest neighbour among the members of both sets. If the two sets drew their
contexts from one distribution, the neighbour is in the other set with
probability ``n_other / (n_a + n_b - 1)``; if the channel separates them, almost
never. The *mixing* (:func:`mixing`) is the count of such cross neighbours, both
ways, over its expectation: 1 for one distribution, 0 for separated ones. Exact
ties share the count, so a channel in which every demonstration looks the same
(no gesture at all) mixes fully.

:class:`ContextRegrouping` first splits, then joins, and both ask one question of a
pair of parts: does one of them have a trigger of its own, a channel in which the
two do not mix and it is set apart from every other group as well
(:func:`own_trigger`)? Parts that differ only in a channel where each still mixes
with other groups differ by a side effect: a push approached from the left or
the right of the object, as the object lies left or right of the hand start.

* a group is split in two when its members' movements end in two clearly separate
  places (two-means of the end points in the group's framing, the distance
  between the two means at least ``end_separation`` times the larger RMS spread
  of a part, both parts of ``min_part`` or more) that lie apart on the scale of
  the movements (:func:`end_gap`), one part's movements end off the other part's
  paths (:func:`off_path`; a figure entered at one of two corners ends on the
  figure the other part draws) *and* one part has a trigger of its own; the
  parts are examined again. Where the ends give no such split, the members'
  routes may (two figures that agree in direction, such as concentric circles,
  end anywhere on them): two-medoids of the median distances between their paths
  (:func:`path_distances`), the median distance across the parts at least
  ``path_separation`` times the larger one inside a part, and again a trigger of
  one's own;
* two groups of one framing and one contact are joined when some channel in
  which they mix sets the two of them apart from all other groups (the trigger
  they share and no other task has, :func:`shared_trigger`) and neither has a
  trigger of its own, the most mixed pair (in its least mixed channel) first.
  So a split is never joined back. With the grouping's pair similarities
  (``fit(..., alike=...)``), a pair that shares a trigger and whose movements are
  alike on average (mean cross-pair similarity above 0, the grouping's own
  test for "clearly alike") is joined even when one seems to have a trigger of its
  own: a task split by where the hand starts (a reach to a fixed target from
  either side of its start box) differs in the start channel, which also holds
  the start seen from the object, so the object that triggers both pieces sets
  each apart there as well (:data:`ALIKE_OVERRULES`).

Contexts that say nothing (every channel alike for all demonstrations) change no
group. No label is used: only what the learner perceived and its own groups.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.distance import cdist

from gavagai.errors import bad_argument
from gavagai.learning.grouping import _relabel

__all__ = [
    "ContextRegrouping",
    "channel_mixing",
    "cross_neighbours",
    "end_gap",
    "end_separation",
    "mixing",
    "off_path",
    "own_trigger",
    "path_distances",
    "path_separation",
    "shared_trigger",
    "two_means",
    "two_medoids",
]


def _standardised(x: np.ndarray) -> np.ndarray:
    scale = x.std(0)
    scale = np.where(scale > 1e-12 * (scale.max(initial=0.0) + 1e-300), scale, 1.0)
    return (x - x.mean(0)) / scale


def cross_neighbours(xa: np.ndarray, xb: np.ndarray) -> float:
    """Members of ``a`` whose nearest other member of ``a`` or ``b`` is in ``b``.

    A member whose nearest distance is shared by several (exact ties, up to 1e-9
    relative) counts the fraction of them that lie in ``b``.
    """
    d2 = cdist(xa, np.vstack([xa, xb]), "sqeuclidean")  # 2-D: no (n, n, d) temporary
    d2[np.arange(len(xa)), np.arange(len(xa))] = np.inf
    best = d2.min(axis=1, keepdims=True)
    tie = d2 <= best + 1e-9 * (1.0 + best)
    return float((tie[:, len(xa) :].sum(1) / tie.sum(1)).sum())


def mixing(count: float, n_a: int, n_b: int) -> float:
    """Cross neighbours of a pair (both ways) over what one distribution gives.

    One distribution puts a member's neighbour in the other set with probability
    ``n_other / (n_a + n_b - 1)``: ``2 n_a n_b / (n_a + n_b - 1)`` in all.
    """
    return count * (n_a + n_b - 1) / (2.0 * n_a * n_b)


def channel_mixing(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Mixing of the rows ``a`` and ``b`` (masks) of one channel ``x``."""
    return mixing(cross_neighbours(x[a], x[b]) + cross_neighbours(x[b], x[a]), a.sum(), b.sum())


def _mix(blocks: list[np.ndarray], a: np.ndarray, b: np.ndarray) -> float:
    """Mixing of the rows ``a`` and ``b`` (masks) in their least mixed channel."""
    return min(channel_mixing(x, a, b) for x in blocks)


def own_trigger(blocks: list[np.ndarray], a: np.ndarray, b: np.ndarray, threshold: float) -> bool:
    """Whether one of ``a`` and ``b`` (masks) has a trigger of its own.

    That is, a channel in which the two do not mix (mixing below ``threshold``)
    and one of them is set apart from every other row as well (the rows of
    neither; with no such rows, from its partner alone). Two parts that differ
    only where each still mixes with other groups differ by a side effect (the
    side an approach comes from follows where the object lies), not by what
    triggers them.
    """
    rest = ~(a | b)
    for x in blocks:
        if channel_mixing(x, a, b) >= threshold:
            continue
        if not rest.any() or min(channel_mixing(x, p, rest) for p in (a, b)) < threshold:
            return True
    return False


def shared_trigger(
    blocks: list[np.ndarray], a: np.ndarray, b: np.ndarray, threshold: float
) -> bool:
    """Whether some channel in which ``a`` and ``b`` mix sets the two of them apart from
    every other row: the trigger they share and no other task has. Without other
    rows (or with contexts that say nothing) there is none."""
    pair = a | b
    if pair.all():
        return False
    return any(
        channel_mixing(x, a, b) >= threshold and channel_mixing(x, pair, ~pair) < threshold
        for x in blocks
    )


def two_means(points: np.ndarray, max_iter: int = 100) -> np.ndarray:
    """Two-means of ``points`` (n, d): a boolean mask of the second cluster.

    Started from the two points farthest apart, so the result does not depend on
    the order of the points (up to exact ties) and needs no random seed.
    """
    d2 = cdist(points, points, "sqeuclidean")
    i, j = np.unravel_index(int(np.argmax(d2)), d2.shape)
    centres = points[[i, j]].astype(float)
    second = None
    for _ in range(max_iter):
        dist = cdist(points, centres, "sqeuclidean")
        new = dist[:, 1] < dist[:, 0]
        if second is not None and (new == second).all():
            break
        second = new
        if second.all() or not second.any():
            break
        centres = np.stack([points[~second].mean(0), points[second].mean(0)])
    return second


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(((x - x.mean(0)) ** 2).sum(1).mean()))


def end_separation(ends: np.ndarray, second: np.ndarray) -> float:
    """Distance between the two parts' mean end points over the larger RMS spread."""
    a, b = ends[~second], ends[second]
    gap = float(np.linalg.norm(a.mean(0) - b.mean(0)))
    return gap / max(_rms(a), _rms(b), 1e-12 * (gap + 1e-300))


#: A split needs one part's movements to end off the other part's paths: the median
#: distance from its end points to the other part's states over the distance between
#: the parts' mean ends (:func:`off_path`) above this. A figure entered at one of two
#: corners ends at that corner, which the other part's figure passes through
#: (ratio about 0.01); of two pushes along one heading, the longer ends beyond the
#: shorter (about 1). Development seeds 0-79: the 13 candidate splits (two places and
#: parts of three or more) gave 0.012 and 0.022, or 0.87-1.0; exp1's small square at
#: 40 demonstrations per task, split by its entry corner, 0.010.
OFF_PATH = 0.5


#: A split needs the two parts' mean end points at least this fraction of the
#: group's median path length apart (:func:`end_gap`): the ratio of
#: ``end_separation`` is scale-free, and so it finds "two places" in a reach whose
#: every end lies on its target within a tenth of a millimetre. Development seeds
#: 0-79: the true splits gave 0.064-0.51, the reach of seed 43 0.00001; LASA
#: shapes drawn along two routes 0.02-0.044 (their parts have no trigger of
#: their own, which stops them).
MIN_END_GAP = 0.01


def end_gap(ends: np.ndarray, paths: Sequence[np.ndarray], second: np.ndarray) -> float:
    """Distance between the two parts' mean end points over the median path length.

    ``ends`` (m, d) and ``paths`` (m arrays (T_i, d)) of a group's members, ``second``
    the mask of one part; a path's length is summed over its first two coordinates
    (the hand's position in the framing).
    """
    gap = float(np.linalg.norm(ends[~second].mean(0) - ends[second].mean(0)))
    return gap / max(_median_length(paths), 1e-12 * (gap + 1e-300))


def _median_length(paths: Sequence[np.ndarray]) -> float:
    """Median length of ``paths``, summed over their first two coordinates."""
    return float(
        np.median([np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1).sum() for p in paths])
    )


def off_path(ends: np.ndarray, paths: Sequence[np.ndarray], second: np.ndarray) -> float:
    """How far one part's movements end from the other part's paths.

    ``ends`` (m, d) and ``paths`` (m arrays (T_i, d)) of a group's members,
    ``second`` the mask of one part. The larger, over the two parts, of the median
    distance from a part's end points to the nearest state of the other part,
    over the distance between the two parts' mean end points.
    """
    gap = float(np.linalg.norm(ends[~second].mean(0) - ends[second].mean(0)))
    worst = 0.0
    for part, other in ((~second, second), (second, ~second)):
        tree = cKDTree(np.concatenate([paths[i] for i in np.flatnonzero(other)]))
        worst = max(worst, float(np.median(tree.query(ends[part])[0])))
    return worst / max(gap, 1e-12 * (worst + 1e-300))


#: States of a path at most this many, evenly by index, look for their nearest
#: state on another path (:func:`path_distances`): 100 members cost 100 x 6400
#: queries, not 1.8 M, and the medians barely move (development seeds 34 and 57:
#: :func:`path_separation` 7.41 and 6.44, against 7.40 and 6.33 with every state).
PATH_QUERIES = 64

#: Larger groups query fewer states per path, so that a group costs at most about
#: ``PATH_QUERY_BUDGET`` x m queries (m members; never under 8 per path): the cost
#: of a group of 100 at 64, and a group of 1000 about 8 M queries, not 64 M.
PATH_QUERY_BUDGET = 6400


def path_distances(paths: Sequence[np.ndarray], max_queries: int = PATH_QUERIES) -> np.ndarray:
    """Symmetric (m, m) distances between ``paths`` (m arrays (T_i, d)).

    ``d[i, j]``: the median distance from a state of path ``i`` to the nearest state
    of path ``j``, averaged with the same from ``j`` to ``i``. A median, so that the
    part of a figure's demonstrations that differs by where the hand started (the
    approach) does not outweigh the figure they share.
    """
    m = len(paths)
    trees = [cKDTree(p) for p in paths]
    picks = [p[np.unique(np.linspace(0, len(p) - 1, max_queries).astype(int))] for p in paths]
    counts = np.array([len(q) for q in picks])
    owner = np.repeat(np.arange(m), counts)
    first = np.cumsum(counts) - counts
    low, high = first + (counts - 1) // 2, first + counts // 2  # the middle one or two
    queries = np.concatenate(picks)
    d = np.zeros((m, m))
    for j, tree in enumerate(trees):
        near = tree.query(queries)[0]
        near = near[np.lexsort((near, owner))]  # sorted within each member's run
        d[:, j] = (near[low] + near[high]) / 2  # each member's median, as np.median
    np.fill_diagonal(d, 0.0)
    return (d + d.T) / 2


def two_medoids(d: np.ndarray, max_iter: int = 100) -> np.ndarray:
    """Two-medoids of a distance matrix ``d`` (m, m): a boolean mask of the second part.

    Started from the two members farthest apart, so that, as :func:`two_means`, it
    needs no seed and does not depend on the order (up to exact ties).
    """
    i, j = np.unravel_index(int(np.argmax(d)), d.shape)
    medoids, second = [int(i), int(j)], None
    for _ in range(max_iter):
        new = d[:, medoids[1]] < d[:, medoids[0]]
        if second is not None and (new == second).all():
            break
        second = new
        if second.all() or not second.any():
            break
        medoids = [
            int(np.flatnonzero(p)[np.argmin(d[np.ix_(p, p)].sum(1))]) for p in (~second, second)
        ]
    return second


def path_separation(d: np.ndarray, second: np.ndarray) -> float:
    """Median path distance across two parts over the larger median inside a part.

    ``d`` from :func:`path_distances`, ``second`` the mask of one part (both parts of
    two or more). Scale-free: the distances of one figure drawn with the body's
    jitter and of two concentric circles both scale with the workspace.
    """
    inside = []
    for p in (~second, second):
        block = d[np.ix_(p, p)]
        inside.append(float(np.median(block[np.triu_indices(len(block), 1)])))
    across = float(np.median(d[np.ix_(~second, second)]))
    return across / max(max(inside), 1e-12 * (across + 1e-300))


#: Development seeds 0-79 of ``gavagai generate``, every pair of pieces of one
#: framing and contact when the join starts: of the 21 pairs of two tasks that
#: share a trigger (by coincidence: every other group is triggered in that
#: channel), none has a mean cross-pair similarity above 0 (largest -0.05); of the
#: 12 pairs of one task's pieces that a trigger of their own kept apart, 6 share a
#: trigger, and 3 of those are alike (0.07, 0.51, 0.56): seeds 47, 48, 76. 0 is
#: the grouping's own line for "clearly alike" (a positive mean ``w``), not a fit.
ALIKE_OVERRULES = 0.0


class _Overrule:
    """Whether two pieces' movements are alike enough to overrule a trigger of
    their own: their mean cross-pair similarity ``w_f`` is above
    :data:`ALIKE_OVERRULES`. Never for pieces of one of the grouping's groups: a
    split is not joined back.

    ``alike(f, rows, cols)`` takes input numbering; ``rows`` maps the grouped
    demonstrations (the masks' numbering) to it; ``origin[g]`` is the grouping's
    group that group ``g`` came from.
    """

    def __init__(self, alike, rows: np.ndarray, origin: Sequence[int]) -> None:
        self.alike, self.rows, self.origin = alike, rows, origin

    def __call__(self, piece_a, piece_b, f: int, a: np.ndarray, b: np.ndarray) -> bool:
        if {self.origin[g] for g in piece_a} & {self.origin[g] for g in piece_b}:
            return False
        w = self.alike(f, self.rows[np.flatnonzero(a)], self.rows[np.flatnonzero(b)])
        return bool(np.mean(w) > ALIKE_OVERRULES)


class ContextRegrouping:
    """Split groups whose movements end in two places and whose contexts differ, then
    join groups whose contexts mix (module docstring).

    Parameters
    ----------
    min_mixing : float
        Two sets whose mixing in a channel is below this are told apart by it
        (for a trigger of one's own, and for a trigger shared against the other
        groups). 0.5, half of what one distribution gives: on development seeds
        0-79 of ``gavagai generate`` (the default grouping's groups,
        docs/learners.md), joining only pairs that mix at least this much in
        every channel made 9 right joins and none wrong at 0.5; 0.35 12 and 2
        wrong, 0.25 17 and 4. Allowing the channels where neither has a trigger
        of its own adds 6 right joins and no wrong one.
    end_separation : float
        A split needs the two parts' mean end points this many times the larger
        RMS spread of a part apart. Two-means of one compact cloud gives about
        1.5-3. 5: on the same seeds, with :func:`off_path`, :func:`end_gap` and
        the trigger of one's own in place, every candidate at 5 or more was two
        tasks (12 splits, lowest 5.11); from 3 to 5, 7 of 9 were one task (up to
        4.62). Before those guards existed 8 was chosen (6 then split 3 true
        tasks); docs/learners.md, "Splitting pushes that stop at different
        distances".
    min_part : int
        Both parts of a split have at least this many members: the mixing of two
        parts of two is 0 by chance too often (development seeds: three true tasks
        split 2 + 2 or 2 + 3 at ratio 8).
    path_separation : float or None
        Where the end points give no split, a split by route (two-medoids of the
        members' paths, :func:`path_distances`) needs the median path distance
        across the parts this many times the larger median inside a part
        (:func:`path_separation`), and one part a trigger of its own. 4: on
        development seeds 0-79 (the default grouping's groups of six or more,
        docs/learners.md, "Two routes"), the candidates with a trigger of their
        own were one task up to 3.48 (2.99 past the one-place guard) and two
        tasks at 2.17-2.79, 4.01, 6.44 and 7.41. None: no split by route.

    Attributes
    ----------
    labels_ : ndarray (N,)
        Group of each demonstration after regrouping (-1 stays ungrouped),
        numbered by first member.
    framings_ : ndarray (n_groups_,)
        Framing index of each group.
    n_groups_ : int
    split_ : list of tuple
        ``(input group, size of one part, size of the other)`` for each split.
    split_rules_ : list of dict
        For each split of ``split_``, the rule that cut it: ``{"rule": "ends"}``
        (two places, ``separation`` :func:`end_separation`) or ``{"rule":
        "route"}`` (two routes, ``separation`` :func:`path_separation`).
    splits_of_ : list of list of dict
        For each group, the entries of ``split_rules_`` that cut the groups it was
        made from (empty: no split made it), for the report.
    joined_ : list of tuple
        The groups (after splitting) joined into one, one tuple per joined group.
    """

    def __init__(
        self,
        min_mixing: float = 0.5,
        end_separation: float = 5.0,
        min_part: int = 3,
        path_separation: float | None = 4.0,
    ) -> None:
        self.min_mixing = min_mixing
        self.end_separation = end_separation
        self.min_part = min_part
        self.path_separation = path_separation

    def check_params(self) -> ContextRegrouping:
        """Raise ``ValueError`` naming the first parameter that is out of range."""
        for name in ("min_mixing", "end_separation", "path_separation"):
            v = getattr(self, name)
            if name == "path_separation" and v is None:
                continue
            if (
                isinstance(v, bool)
                or not isinstance(v, int | float)
                or not (np.isfinite(v) and v > 0)
            ):
                raise bad_argument(name, f"must be a number > 0, got {v!r}")
        k = self.min_part
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 2:
            raise bad_argument("min_part", f"must be an integer >= 2, got {k!r}")
        return self

    def fit(
        self,
        contexts: np.ndarray,
        labels: np.ndarray,
        framings: Sequence[int],
        contact: Sequence[bool],
        channels: Sequence[slice] | None = None,
        ends: Sequence[np.ndarray] | None = None,
        paths: Sequence[Sequence[np.ndarray]] | None = None,
        alike=None,
    ) -> ContextRegrouping:
        """Regroup ``labels`` (``framings[g]``, ``contact[g]`` per group).

        ``channels``: the column blocks of ``contexts`` (None: one block).
        ``ends`` (optional): per framing, each demonstration's last state (N, d_f);
        without it nothing is split.
        ``paths`` (optional): per framing, each demonstration's states (N arrays
        (T_i, d_f)); with them a split also needs one part to end off the other
        part's paths (:data:`OFF_PATH`).
        ``alike`` (optional): ``alike(f, rows, cols)``, the grouping's pair
        similarities ``w_f`` of demonstrations ``rows`` x ``cols`` (input
        numbering; ``DefaultGrouping.pair_weights_.block``); with it, a pair that
        shares a trigger and is alike on average is joined whatever else its
        contexts say (:data:`ALIKE_OVERRULES`).
        """
        self.check_params()
        labels = np.asarray(labels, int).copy()
        framings = [int(f) for f in framings]
        contact = [bool(c) for c in contact]
        self.split_, self.split_rules_, self.joined_ = [], [], []
        self._history = [[] for _ in framings]  # per group (growing list): its splits
        keep = labels >= 0
        if keep.any():
            x = np.asarray(contexts, float)
            blocks = [_standardised(x[keep][:, c]) for c in (channels or [slice(None)])]
            origin = list(range(len(framings)))  # the grouping's group each one came from
            if ends is not None:
                self._split(blocks, labels, framings, contact, ends, paths, origin)
            overrules = None if alike is None else _Overrule(alike, np.flatnonzero(keep), origin)
            pieces = self._join(blocks, labels[keep], framings, contact, overrules)
        else:
            pieces = [[g] for g in range(len(framings))]
        self._finish(labels, pieces, framings)
        return self

    def _split(self, blocks, labels, framings, contact, ends, paths, origin) -> None:
        """Split groups in place (``labels`` and the per-group lists grow)."""
        keep = np.flatnonzero(labels >= 0)
        g = 0
        while g < len(framings):
            members = np.flatnonzero(labels == g)
            found, rule = self._two_places(members, ends[framings[g]]), "ends"
            if paths is not None:
                own_paths = [np.asarray(paths[framings[g]][i], float) for i in members]
                found = self._guarded(found, members, ends[framings[g]], own_paths)
                if found is None:
                    found, rule = self._two_routes(own_paths), "route"
            if found is None:
                g += 1
                continue
            second, separation = found
            rows = np.searchsorted(keep, members)
            a, b = np.zeros(len(keep), bool), np.zeros(len(keep), bool)
            a[rows[~second]], b[rows[second]] = True, True
            if not own_trigger(blocks, a, b, self.min_mixing):
                g += 1
                continue
            self.split_.append((g, int((~second).sum()), int(second.sum())))
            self.split_rules_.append({"rule": rule, "separation": separation})
            self._history[g] = [*self._history[g], self.split_rules_[-1]]
            self._history.append(list(self._history[g]))
            labels[members[second]] = len(framings)
            framings.append(framings[g])
            origin.append(origin[g])
            contact.append(contact[g])  # the group was all one contact (a cannot-link)

    def _two_places(self, members: np.ndarray, ends: np.ndarray) -> tuple | None:
        """The second part of a split of ``members`` by end point and its
        separation, or None."""
        if len(members) < 2 * self.min_part:
            return None
        e = np.asarray(ends, float)[members]
        second = two_means(e)
        if min(second.sum(), (~second).sum()) < self.min_part:
            return None
        ratio = end_separation(e, second)
        return (second, ratio) if ratio >= self.end_separation else None

    @staticmethod
    def _guarded(found, members, ends, own_paths) -> tuple | None:
        """``found`` (a split and its separation) unless one part ends on the other's
        figure or in its place."""
        if found is None:
            return None
        second = found[0]
        e = np.asarray(ends, float)[members]
        if off_path(e, own_paths, second) <= OFF_PATH:
            return None  # one figure, entered at one of two places
        if end_gap(e, own_paths, second) < MIN_END_GAP:
            return None  # one place, within the body's precision
        return found

    def _two_routes(self, own_paths) -> tuple | None:
        """The second part of a split of a group by its paths (in the group's
        framing, the hand's position) and its separation, or None: two figures that agree in
        direction, such as concentric circles, end anywhere on them.

        Never for movements that all end in one place (RMS spread of the ends
        below :data:`MIN_END_GAP` of the median path length): they converge on one
        goal, and their routes differ by where the hand started, which the start
        channel shows as a trigger of its own. Development seeds 0-79: the two
        one-task candidates with the highest ratios and a trigger of their own
        (a push at 3.48, a reach at 3.13) had ends spread 0.3 % and 0 % of their
        length, the two-task splits 2.1 % and 3.1 %; past the guard, one task
        reaches 2.99.
        """
        if self.path_separation is None or len(own_paths) < 2 * self.min_part:
            return None
        length = _median_length(own_paths)
        if not length > 0:
            return None  # paths of one state: no route to compare (the end split's case)
        if _rms(np.array([p[-1, :2] for p in own_paths])) < MIN_END_GAP * length:
            return None  # one goal: routes that differ by where the hand started
        queries = min(PATH_QUERIES, max(8, PATH_QUERY_BUDGET // len(own_paths)))
        d = path_distances([p[:, :2] for p in own_paths], queries)
        second = two_medoids(d)
        if min(second.sum(), (~second).sum()) < self.min_part:
            return None
        ratio = path_separation(d, second)
        if ratio < self.path_separation:
            return None
        across = float(np.median(d[np.ix_(~second, second)]))
        if across < MIN_END_GAP * length:
            return None  # one route, within the body's precision (as :func:`end_gap`)
        return second, ratio

    def _join(self, blocks, own, framings, contact, overrules) -> list[list[int]]:
        pieces = [[g] for g in range(len(framings))]  # groups in each joined group
        while True:
            a, b = self._most_mixed(blocks, own, pieces, framings, contact, overrules)
            if a < 0:
                return [p for p in pieces if p]
            pieces[a] += pieces[b]
            pieces[b] = []
            own = np.where(own == b, a, own)

    def _most_mixed(self, blocks, own, pieces, framings, contact, overrules) -> tuple[int, int]:
        """The qualifying pair with the highest mixing in its least mixed channel.

        A pair qualifies when it has one framing and one contact, a shared trigger
        and neither piece a trigger of its own (:func:`shared_trigger`,
        :func:`own_trigger`), or instead of the last, movements alike on average
        (``overrules``: :class:`_Overrule`).
        """
        best, pair = -np.inf, (-1, -1)
        alive = [g for g, p in enumerate(pieces) if p]
        t = self.min_mixing
        for i, a in enumerate(alive):
            for b in alive[i + 1 :]:
                if framings[a] != framings[b] or contact[a] != contact[b]:
                    continue
                ia, ib = own == a, own == b
                m = _mix(blocks, ia, ib)
                if m > best and shared_trigger(blocks, ia, ib, t):
                    if not own_trigger(blocks, ia, ib, t) or (
                        overrules is not None
                        and overrules(pieces[a], pieces[b], framings[a], ia, ib)
                    ):
                        best, pair = m, (a, b)
        return pair

    def _finish(self, labels, pieces, framings) -> None:
        members = [np.flatnonzero(np.isin(labels, p)) for p in pieces]
        order = sorted(range(len(pieces)), key=lambda i: int(members[i].min()))
        self.labels_ = _relabel(members, len(labels))  # the grouping's numbering rule
        self.framings_ = np.array([framings[pieces[i][0]] for i in order], dtype=int)
        self.n_groups_ = len(order)
        self.joined_ = [tuple(sorted(pieces[i])) for i in order if len(pieces[i]) > 1]
        history = getattr(self, "_history", None) or [[] for _ in framings]
        self.splits_of_ = [[r for g in sorted(pieces[i]) for r in history[g]] for i in order]
