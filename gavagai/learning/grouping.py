"""Grouping demonstrations into tasks, each with one framing (paper section III.D, VI-B).

Both estimators take the distance tensor ``Delta[f, t, k]`` of
:func:`gavagai.learning.similarity.similarity_tensor` and return the same learned
attributes: ``labels_`` (group per demonstration, ``-1`` = not grouped),
``n_groups_`` and ``framings_`` (one framing index per group).

* :class:`PaperGrouping` is Algorithm 1 of Cederborg & Oudeyer (2013) with the
  readings of its ambiguous lines that work (see ``docs/grouping.md``).
* :class:`DefaultGrouping` is the project's default: average-linkage merging in
  which a group lives in one framing and pairs count as similar only when they
  are clearly closer than what unrelated demonstrations look like to them; it
  needs no number of tasks and leaves unmatched demonstrations ungrouped.

Both work internally in a canonical order of the demonstrations (sorted by their
own distance profiles), so their results do not depend on the order in which the
demonstrations were given, as the paper claims for its algorithm.
"""

from __future__ import annotations

import copy
import functools
from collections.abc import Callable

import numpy as np
from scipy.stats import mannwhitneyu

from gavagai.errors import bad_argument
from gavagai.learning._membership import joint_membership, log_factor, split_log_xi

__all__ = ["DefaultGrouping", "PaperGrouping", "tasks_recovered"]


def _check_delta(delta: np.ndarray) -> np.ndarray:
    d = np.asarray(delta)
    if not np.issubdtype(d.dtype, np.floating):
        d = d.astype(float)  # float32 stays float32: no float64 copy of the tensor
    if d.ndim != 3 or d.shape[1] != d.shape[2]:
        raise bad_argument("Delta", f"must have shape (F, N, N), got {d.shape}")
    if d.shape[0] < 1 or d.shape[1] < 2:
        raise bad_argument("Delta", "need at least one framing and two demonstrations")
    if not np.all(np.isfinite(d)) or np.any(d < 0):
        raise bad_argument("Delta", "distances must be finite and non-negative")
    # One framing at a time: a check of the whole tensor held three more copies of it.
    if not all(np.allclose(d_f, d_f.T) for d_f in d):
        raise bad_argument("Delta", "must be symmetric in its last two axes")
    return d


def _canonical_order(delta: np.ndarray) -> np.ndarray:
    """Order of the demonstrations that depends only on their distance profiles.

    A demonstration's key is, framing by framing, the sorted list of its distances
    to all demonstrations: a permutation of the input permutes the rows without
    changing any key, so sorting by key gives the same sequence of demonstrations
    whatever order they came in. Demonstrations with identical keys are
    interchangeable for both algorithms.
    """
    n_f, n, _ = delta.shape
    keys = np.empty((n, n_f * n), delta.dtype)
    for f in range(n_f):  # framing by framing, into one array: no second copy of it
        keys[:, f * n : (f + 1) * n] = np.sort(delta[f], axis=1)
    # np.lexsort sorts by the last key first: feed the columns in reverse.
    return np.lexsort(keys.T[::-1])


def _relabel(groups: list[np.ndarray], n: int) -> np.ndarray:
    """Labels 0..G-1 numbered by the first member of each group in input order."""
    labels = np.full(n, -1, dtype=int)
    for g, members in enumerate(sorted(groups, key=lambda m: int(np.min(m)))):
        labels[members] = g
    return labels


def _within(delta: np.ndarray, members: np.ndarray) -> np.ndarray:
    """Mean within-group distance per framing, over ordered pairs i != j."""
    sub = delta[:, members][:, :, members]
    n = len(members)
    return sub.sum(axis=(1, 2)) / (n * (n - 1))


def tasks_recovered(labels_true: np.ndarray, labels_pred: np.ndarray) -> int:
    """Number of true tasks whose demonstrations form exactly one predicted group.

    Parameters
    ----------
    labels_true : array of shape (N,)
        True task of each demonstration.
    labels_pred : array of shape (N,)
        Predicted group, ``-1`` for ungrouped (never counts as a group).

    Returns
    -------
    int
        A task counts when some predicted group holds all its demonstrations and
        nothing else: the all-or-nothing figure the paper reports ("6 of 7 tasks").
    """
    y = np.asarray(labels_true)
    p = np.asarray(labels_pred)
    if y.shape != p.shape or y.ndim != 1:
        raise bad_argument("labels_pred", f"shape {p.shape} differs from {y.shape}")
    count = 0
    for task in np.unique(y):
        members = y == task
        groups = np.unique(p[members])
        if len(groups) == 1 and groups[0] != -1 and np.array_equal(p == groups[0], members):
            count += 1
    return count


class PaperGrouping:
    """Algorithm 1 of Cederborg & Oudeyer (2013), appendix VI-B, in its working reading.

    Memberships ``m_{m;t}`` (group ``m``, demonstration ``t``; ``N`` candidate groups
    for ``N`` demonstrations) are pushed up where a demonstration's similarity to
    the other likely members of a group is above its weighted average and down
    where it is below, for ``n_steps`` steps.

    Parameters
    ----------
    n_steps : int
        Number of iterations (the paper uses 50).
    cutoff : float
        A demonstration belongs to its highest-membership group ``m`` when
        ``m_{m;t} >= cutoff`` (the paper's 50%). With memberships summing to 1
        over groups, a cut-off of at least 0.5 can hold for one group only.
    min_group_size : int
        Groups with fewer members are dissolved into "ungrouped" (``-1``): a
        group of one demonstration says nothing about similarity.
    random_state : int, Generator or None
        Seeds the 1e-3 noise of the initial memberships.
    update : {"multiplicative", "printed"}
        The central update: the working multiplicative reading (default) or the
        line exactly as printed, kept to show why it cannot be meant (every
        membership flattens below the cut-off).
    prefer_few : bool
        Apply the "preferring hypotheses with few movement types" step (default);
        ``False`` only to measure what the step does.
    implementation : {"fast", "reference"}
        ``"fast"`` (default) evaluates a step with the numba kernels of
        :mod:`gavagai.learning._membership` (the product over ``k`` taken in
        blocks, one logarithm per block); ``"reference"`` is the original numpy
        evaluation (one ``logaddexp`` per group, demonstration and ``k``). They
        differ by rounding only (memberships within 1e-9, tested), and ``"fast"``
        took 0.75 s against 8.9 s of CPU at N = 200 (``benchmarks/bench_scale.py``).

    Attributes
    ----------
    memberships_ : ndarray of shape (N, N)
        Final memberships, rows = candidate groups, columns = demonstrations in
        input order; each column sums to 1.
    labels_ : ndarray of shape (N,)
        Group of each demonstration, ``-1`` when no membership reaches ``cutoff``
        or its group is smaller than ``min_group_size``.
    n_groups_ : int
    framings_ : ndarray of shape (n_groups_,)
        Per group, the framing with the smallest mean within-group distance;
        exact ties go to the lowest framing index.
    group_rows_ : ndarray of shape (n_groups_,)
        Row of ``memberships_`` that each label refers to.

    Notes
    -----
    Readings of the printed algorithm (reasons and numbers in ``docs/grouping.md``):

    * ``gamma_{t;k;f} = 1 / Delta_{t;k;f}`` and ``gamma_{t;k} = max_f``;
      distances are floored at 1e-12 so that identical demonstrations give a
      large finite similarity.
    * The update line as printed, ``m <- m_old,k xi + (1 - m_old,k) m``, pulls
      every membership towards ``xi >= 1/e`` and flattens all of them below the
      cut-off. It is read multiplicatively,
      ``m_{m;t} <- m_{m;t} prod_{k != t} (m_old_{m;k} xi_{t;k} + 1 - m_old_{m;k})``,
      which is what the text says the step does (``xi > 1`` raises, ``xi < 1``
      lowers; the text's "positive/negative xi" means above/below 1), and makes
      the order of the ``k`` loop irrelevant. It is evaluated in log space.
    * ``omega`` and ``xi`` are computed once per step from the old matrix; the
      sums in ``omega`` leave out ``tau = t`` and ``k = t`` (``gamma_tt`` is
      infinite).
    * "Rescale" makes each demonstration's memberships sum to 1 (the paper's
      note under the algorithm).
    * The "few movement types" step multiplies by (group total)^(1/4) for all
      ``m`` and ``t`` (the printed strict bounds ``1 < m < N`` would leave the
      first and last group out, for no reason).
    * Start: uniform ``1/N`` plus uniform [0, 1e-3) noise, rescaled; an exact
      identity or uniform start is a fixed point (0/0 or no symmetry breaking).
      The noise is laid out in the canonical order of the demonstrations, so a
      permutation of the input permutes the result.
    """

    def __init__(
        self,
        n_steps: int = 50,
        cutoff: float = 0.5,
        min_group_size: int = 2,
        random_state: int | np.random.Generator | None = None,
        update: str = "multiplicative",
        prefer_few: bool = True,
        implementation: str = "fast",
    ) -> None:
        self.implementation = implementation
        self.n_steps = n_steps
        self.cutoff = cutoff
        self.min_group_size = min_group_size
        self.random_state = random_state
        self.update = update
        self.prefer_few = prefer_few

    def _joint(self, m: np.ndarray, log_m: np.ndarray) -> tuple:
        """Joint membership ``max_m m_{m;t} m_{m;k}`` (zero diagonal) and the distinct rows.

        Candidate groups that have died out become bitwise identical (all at the 1e-4
        floor), so the fast path hands each distinct row to the kernels once: neither
        the max over groups nor the per-row update changes, exactly.
        """
        n = m.shape[1]
        if self.implementation == "fast":
            uniq, inverse = np.unique(log_m, axis=0, return_inverse=True)
            return joint_membership(np.exp(uniq)), (uniq, inverse.ravel())
        joint = np.zeros((n, n))
        for start in range(0, n, _chunk(n)):
            blk = m[start : start + _chunk(n)]
            np.maximum(joint, np.max(blk[:, :, None] * blk[:, None, :], axis=0), out=joint)
        np.fill_diagonal(joint, 0.0)
        return joint, None

    def _log_factor(self, m, log_m, log_xi, rows) -> np.ndarray:
        """``log prod_{k != t} (m_{m;k} xi_{t;k} + 1 - m_{m;k})`` for every group and ``t``."""
        if rows is not None:  # fast: numba kernel on the distinct rows
            uniq, inverse = rows
            log_1m = np.log1p(-np.minimum(np.exp(uniq), 1.0 - 1e-16))
            return log_factor(np.exp(uniq), uniq, log_1m, *split_log_xi(log_xi))[inverse]
        n = m.shape[1]
        off = ~np.eye(n, dtype=bool)
        log_1m = np.log1p(-np.minimum(m, 1.0 - 1e-16))
        factor = np.empty_like(log_m)
        for start in range(0, n, _chunk(n)):  # a chunk of groups at a time
            sl = slice(start, start + _chunk(n))
            terms = np.logaddexp(log_1m[sl, None, :], log_m[sl, None, :] + log_xi[None, :, :])
            terms[:, ~off] = 0.0
            factor[sl] = terms.sum(axis=2)
        return factor

    def _step(self, log_m: np.ndarray, gamma: np.ndarray) -> np.ndarray:
        """One iteration of Algorithm 1 on log-memberships (groups x demos)."""
        n = log_m.shape[1]
        m = np.exp(log_m)
        # omega_{t;k}: joint membership normalised over k != t.
        joint, rows = self._joint(m, log_m)
        omega = joint / joint.sum(axis=1, keepdims=True)
        omega_bar = np.sum(omega * gamma, axis=1)  # gamma has 0 on the diagonal
        log_xi = gamma / omega_bar[:, None] - 1.0  # log of the push strength xi_{t;k}
        if self.update == "multiplicative":
            log_m = log_m + self._log_factor(m, log_m, log_xi, rows)
        else:  # the line as printed, k loop in order, M_mod updated in place
            xi = np.exp(np.minimum(log_xi, 700.0))
            mod = m.copy()
            for k in range(n):
                others = np.arange(n) != k
                mk = m[:, k : k + 1]
                mod[:, others] = mk * xi[others, k][None, :] + (1.0 - mk) * mod[:, others]
            log_m = np.log(np.maximum(mod, 1e-300))
        log_m = log_m - _logsumexp0(log_m)  # Rescale
        if self.prefer_few:  # Preferring hypotheses with few movement types.
            log_m = log_m + 0.25 * _logsumexp1(log_m)
            log_m = log_m - _logsumexp0(log_m)  # Rescale
        m = np.exp(log_m) + 1e-4
        m /= m.sum(axis=0, keepdims=True)  # Rescale
        return np.log(m)

    def fit(self, Delta: np.ndarray, y: None = None) -> PaperGrouping:
        """Run Algorithm 1 on the distance tensor ``Delta`` of shape (F, N, N)."""
        delta = _check_delta(Delta)
        n = delta.shape[1]
        if self.cutoff <= 0 or self.cutoff > 1:
            raise bad_argument("cutoff", f"must be in (0, 1], got {self.cutoff}")
        if self.implementation not in ("fast", "reference"):
            raise bad_argument(
                "implementation", f"must be 'fast' or 'reference': {self.implementation!r}"
            )
        if self.update not in ("multiplicative", "printed"):
            raise bad_argument("update", f"must be 'multiplicative' or 'printed': {self.update!r}")
        order = _canonical_order(delta)
        d = delta[:, order][:, :, order]
        gamma = 1.0 / np.maximum(d.min(axis=0), 1e-12)
        np.fill_diagonal(gamma, 0.0)
        rng = np.random.default_rng(self.random_state)
        m0 = 1.0 / n + rng.uniform(0.0, 1e-3, size=(n, n))
        log_m = np.log(m0 / m0.sum(axis=0, keepdims=True))
        for _ in range(self.n_steps):
            log_m = self._step(log_m, gamma)
        m_canon = np.exp(log_m)
        memberships = np.empty_like(m_canon)
        memberships[:, order] = m_canon
        self.memberships_ = memberships

        best = np.argmax(memberships, axis=0)
        ok = memberships[best, np.arange(n)] >= self.cutoff
        groups, rows = [], []
        for row in np.unique(best[ok]):
            members = np.flatnonzero(ok & (best == row))
            if len(members) >= max(self.min_group_size, 1):
                groups.append(members)
                rows.append(row)
        self.labels_ = _relabel(groups, n)
        self.n_groups_ = len(groups)
        first = [int(np.min(g)) for g in groups]
        sorted_idx = np.argsort(first)
        self.group_rows_ = np.array([rows[i] for i in sorted_idx], dtype=int)
        self.framings_ = np.array(
            [int(np.argmin(_within(delta, groups[i]))) for i in sorted_idx], dtype=int
        )
        return self

    def fit_predict(self, Delta: np.ndarray, y: None = None) -> np.ndarray:
        """Fit and return ``labels_``."""
        return self.fit(Delta).labels_


def _chunk(n: int) -> int:
    """Groups per numpy block in the reference step (about 2 million terms)."""
    return max(1, 2_000_000 // (n * n))


def _logsumexp0(a: np.ndarray) -> np.ndarray:
    mx = a.max(axis=0, keepdims=True)
    return mx + np.log(np.exp(a - mx).sum(axis=0, keepdims=True))


def _logsumexp1(a: np.ndarray) -> np.ndarray:
    mx = a.max(axis=1, keepdims=True)
    return mx + np.log(np.exp(a - mx).sum(axis=1, keepdims=True))


def _background_weights(
    delta: np.ndarray, theta: float, order: np.ndarray | None = None
) -> np.ndarray:
    """Log-ratio similarity ``w_f(i, j) = log(theta * min(beta_f(i), beta_f(j)) / Delta_f(i, j))``
    of every pair, as one (F, N, N) float64 tensor (see :class:`_PairWeights`).

    ``order`` (optional) permutes the demonstrations first.
    """
    return _PairWeights(delta, theta).in_order(order).tensor()


class _PairWeights:
    """The log-ratio similarities ``w_f(i, j)``, computed from ``Delta`` block by block.

    ``beta_f(i)`` is the median distance of demonstration ``i`` to all others in
    framing ``f``: with several tasks, most other demonstrations belong to other
    tasks, so the median is what "unrelated" looks like for this demonstration in
    this framing. A pair scores positive when it is closer than ``theta`` times
    the background of *both* demonstrations; the smaller background is used so
    that a featureless demonstration that is a little like everything (a short
    straight reach) cannot join a group whose members are otherwise distinctive.

    Only ``beta`` (F, N) is stored: a block is computed when asked, in float64
    whatever ``Delta``'s dtype, with the same operations for every block, so a
    block equals the same entries of the whole tensor bit for bit (tested). The
    grouping thus holds no (F, N, N) copy of ``w`` beside ``Delta``. ``order``
    numbers the demonstrations: block row ``i`` is demonstration ``order[i]``.
    """

    def __init__(self, delta: np.ndarray, theta: float) -> None:
        n_f, n, _ = delta.shape
        off = ~np.eye(n, dtype=bool)
        self.delta, self.theta, self.order = delta, float(theta), np.arange(n)
        self.beta = np.empty((n_f, n))
        for f in range(n_f):  # in float64: a float32 median would round its midpoint
            rows = np.asarray(delta[f][off], float).reshape(n, n - 1)
            self.beta[f] = np.maximum(np.median(rows, axis=1), 1e-12)

    def in_order(self, order: np.ndarray | None) -> _PairWeights:
        """The same weights, numbered by ``order`` (None: input order)."""
        other = copy.copy(self)
        other.order = self.order if order is None else np.asarray(order)
        return other

    def block(self, f: int, rows, cols, out: np.ndarray | None = None) -> np.ndarray:
        """``w_f`` of rows x cols (indices in this numbering), float64 (into ``out``).

        ``log(theta * scale / max(Delta, 1e-3 * scale))`` with ``scale`` the smaller
        background, evaluated in place: one (rows, cols) temporary besides ``out``.
        """
        r, c = self.order[np.asarray(rows, int)], self.order[np.asarray(cols, int)]
        scale = np.minimum(self.beta[f][r][:, None], self.beta[f][c][None, :])
        w = np.multiply(scale, 1e-3, out=out)
        np.maximum(self.delta[f][np.ix_(r, c)], w, out=w)
        scale *= self.theta
        np.divide(scale, w, out=w)
        np.log(w, out=w)
        w[r[:, None] == c[None, :]] = 0.0
        return w

    def members(self, members) -> np.ndarray:
        """(F, m, m): every framing's ``w`` among ``members``."""
        return np.stack([self.block(f, members, members) for f in range(len(self.beta))])

    def tensor(self) -> np.ndarray:
        """(F, N, N) float64: every pair in every framing (one framing at a time)."""
        n_f, n = self.beta.shape
        every = np.arange(n)
        out = np.empty((n_f, n, n))
        for f in range(n_f):
            self.block(f, every, every, out=out[f])
        return out


class DefaultGrouping:
    """The project's grouping: agglomerative merging with one framing per group.

    Each pair of demonstrations gets, in every framing, a log-ratio similarity
    ``w = log(theta * background / Delta)`` (see :func:`_background_weights`): positive
    when the pair is closer than ``theta`` times what unrelated demonstrations look
    like to either of them. Groups are grown by average linkage on ``w`` in which
    a group lives in one framing: the evidence for a group in framing ``f`` is the
    sum of ``w_f`` over its pairs, a merge takes the framing in which the merged
    group has the most evidence, and a merge is made only when

    * the mean cross-pair similarity in that framing is positive (the two parts
      are, on average, clearly alike),
    * the merged group has more evidence than the two parts had, each in its own
      best framing (a merge may not win by forcing parts into a framing where
      they no longer cohere), and
    * the merge does not cross a gap: it is refused when the pairs across the two
      parts are only marginally similar (mean ``w`` below ``log(1 / theta)``) and
      significantly less similar than the pairs inside them (one-sided exact
      Mann-Whitney test at level ``alpha``). Two tight groups, or a tight group
      and a loose hanger-on, then stay apart even when they look alike compared
      with the background;
    * the merge does not join two cohesive parts that are much less alike to
      each other than to themselves: when both parts have at least
      ``cohesion_min_part`` members, the mean cross-pair similarity must be at
      least ``cohesion`` times the mean pair similarity inside the less cohesive
      part (each part in its own best framing). Evidence is summed, so without
      this rule two large tasks whose directions agree within a few degrees
      merge as soon as their 100 x 100 cross pairs are clearly alike, whatever
      the parts lose (docs/learners.md, "Cohesion").

    Merges run in decreasing order of mean cross-pair similarity until none
    qualifies. There is no number of tasks and no distance threshold in units of
    the measure: ``theta`` is a ratio to each demonstration's own background and
    ``alpha`` a significance level. Singletons are reported as ungrouped (``-1``).

    Parameters
    ----------
    theta : float
        A pair is similar when its distance is below ``theta`` times the typical
        distance of each of its demonstrations to the others (0.5: at least twice
        as close as unrelated demonstrations).
    alpha : float
        Level of the test that refuses a merge across a significant gap; 0
        switches the test off. Small parts cannot reach a small p-value, so the
        test never splits a group of four that grew one demonstration at a time
        from a pair (the smallest p-value for 3 pairs against 3 is 0.05).
    min_group_size : int
        Smaller groups are reported as ungrouped.
    framing_complexity : sequence of F numbers or None
        How much of the context each framing depends on (for example 0 for the
        absolute frame, 1 for an object or start frame, 2 for a concatenation).
        Used only to break ties between framings that the data cannot tell apart;
        ``None`` treats all framings as equally simple (ties go to the lower index).
    cohesion : float or None
        Ratio of the mean cross-pair similarity to the mean inside the less
        cohesive part below which two parts of ``cohesion_min_part`` or more are
        kept apart; ``None`` switches the rule off. 0.4 was the best of 0.25-0.5
        over four development sets of ``gavagai generate`` (seeds 0-39 and 40-79
        at 4-12 demonstrations per task, 0-9 at 10 x 50, seed 5 at 10 x 100):
        0.5 splits tasks of 50 demonstrations (docs/learners.md, "Cohesion").
    cohesion_min_part : int
        Parts smaller than this are never kept apart by ``cohesion``. The mean
        inside a part grown closest pair first is biased upwards, the more so the
        smaller the part: in the merges the grouping made without the rule
        (development seeds 0-39, 0-9 at 10 x 50, 5 at 10 x 100), within-task
        merges below ratio 0.4 occur with a smaller part of 2-4 members (11 of
        1516), none with 5 or more (0 of 566).
    track_separation : float or None
        Off (``None``) by default. With ``fit(..., tracks=...)``, also refuse a merge
        of two parts of two or more members each whose tracks, in the framing where
        both parts are tightest, lie more than this many times their larger own
        spread apart (:func:`_tracks_apart`): policies that agree in direction
        wherever they come close (two concentric circles) but go to different
        places. Development seeds 0-19 of ``gavagai generate`` (docs/learners.md):
        ratio 2 splits true tasks (tasks recovered 0.856 -> 0.738), 4 helps (ARI
        0.926 -> 0.938, selection 0.901 -> 0.918, reproduction unchanged), 8
        changes nothing. Not yet the default: see docs/learners.md.

    Attributes
    ----------
    labels_ : ndarray of shape (N,)
        Group of each demonstration, ``-1`` when ungrouped.
    n_groups_ : int
    framings_ : ndarray of shape (n_groups_,)
        Framing of each group.
    framing_evidence_ : ndarray of shape (n_groups_, F)
        Mean pair similarity ``w_f`` within each group, per framing.
    track_error_ : ndarray of shape (n_groups_, F)
        Mean track error of each group per framing (state units; NaN when
        ``fit`` got no ``tracks``).
    weights_ : ndarray of shape (F, N, N)
        The pair similarities ``w_f(i, j)`` in input order, float64 (computed from
        ``Delta`` when read: the estimator keeps no copy of it).

    Notes
    -----
    Framing choice, in two steps. First, where the movements go and converge
    (only when ``fit`` gets ``tracks``): policy similarity compares directions
    only, and for short straight movements (a reach, a push) several framings
    make them look alike while only one makes them end at the same place. Each
    member's track is compared with the other members' (distance to their
    nearest points, weighted towards the end of the movement, see
    :func:`_track_errors`), and a framing is kept unless its mean error is more
    than ``1 / theta`` times the smallest one. Second, among the kept framings,
    the one with the highest mean pair similarity, unless a
    simpler framing is statistically indistinguishable from it: the difference of
    mean pair similarities is compared to its jackknife standard error over the
    group's members (leave one demonstration out), and a framing within one
    standard error counts as tied. Groups of two cannot be jackknifed and take
    the best kept framing outright.

    A group that moves the object (``fit(..., moved=..., shifts=...)``) first
    keeps only the framings in which the directions of its pushes agree
    (:func:`_effect_candidates`): a push is defined by where it sends the
    object, while its hand's approach from varying starts agrees best in a frame
    turned towards the start. A push "away" (+y) agrees exactly in every
    translation framing and a push from the start in start-object; the tracks'
    and the similarities' choice is then made among those kept (when none of
    the track-kept framings is kept, among the effect-kept ones).

    The p-values of the gap test treat the pair similarities as independent,
    which they are not (pairs share demonstrations); ``alpha`` is therefore a
    calibrated convention rather than an exact error rate.

    The background (median distance to all others) needs most other
    demonstrations to be unrelated (two tasks of four demonstrations are enough):
    a data set holding a single task has no background, and only its closest
    pair or two come out grouped.
    Demonstrations that are unlike everything raise the background and make the
    ``theta`` criterion more lenient; the gap test is what keeps nearby tasks
    apart then (measured in ``docs/grouping.md``).

    The estimator works in a canonical order of the demonstrations (sorted by
    their distance profiles) and has no random component, so it is deterministic
    and a permutation of the input permutes ``labels_`` and nothing else.
    """

    def __init__(
        self,
        theta: float = 0.5,
        alpha: float = 0.01,
        min_group_size: int = 2,
        framing_complexity: np.ndarray | None = None,
        track_separation: float | None = None,
        cohesion: float | None = 0.4,
        cohesion_min_part: int = 5,
    ) -> None:
        self.theta = theta
        self.alpha = alpha
        self.cohesion = cohesion
        self.cohesion_min_part = cohesion_min_part
        self.min_group_size = min_group_size
        self.framing_complexity = framing_complexity
        self.track_separation = track_separation

    def fit(
        self,
        Delta: np.ndarray,
        y: None = None,
        *,
        tracks: list[np.ndarray] | None = None,
        moved: np.ndarray | None = None,
        shifts: list[np.ndarray] | None = None,
    ) -> DefaultGrouping:
        """Group the demonstrations of the distance tensor ``Delta`` (F, N, N).

        ``tracks`` (optional): per framing, an array (N, S, d) of each
        demonstration's hand states in that framing at S equally spaced moments
        of its movement (normalised time, from its first motion to its end; d = 2
        per part of a concatenation). With it the framing of each group also
        accounts for where its movements go and converge, not only for their
        directions (see the class Notes).

        ``moved`` (optional): per demonstration, whether it moved the object.
        Demonstrations that moved it and ones that did not are never grouped
        together: policy similarity compares the hand's directions only, and a
        reach to the object and a push along the same heading look alike while
        their effects differ (see the class Notes).

        ``shifts`` (optional, with ``moved``): per framing, an array (N, 2) of
        where each demonstration moved the object, along the framing's axes. A
        group that moves the object keeps only the framings in which the
        directions of its pushes agree (see the class Notes).
        """
        delta = _check_delta(Delta)
        n_f, n, _ = delta.shape
        self.check_params()
        complexity = self._complexity(n_f)
        tracks = _check_tracks(tracks, n_f, n)
        order = _canonical_order(delta)
        weights = _PairWeights(delta, self.theta)
        apart = None
        if moved is not None:
            m = np.asarray(moved, bool)[order]
            if m.shape != (n,):
                raise ValueError(f"moved: expected {n} values, got {np.shape(moved)}")
            apart = m[:, None] != m[None, :]
        apart_tracks = None
        if self.track_separation and tracks is not None:
            apart_tracks = [t[order] for t in tracks]
        clusters = self._agglomerate(weights.in_order(order), apart, apart_tracks)
        groups = [order[c] for c in clusters if len(c) >= max(self.min_group_size, 2)]
        self.labels_ = _relabel(groups, n)
        self.n_groups_ = len(groups)
        groups = sorted(groups, key=lambda g: int(np.min(g)))
        self.pair_weights_ = weights
        effects = None
        if shifts is not None and moved is not None:
            effects = (np.asarray(moved, bool), _check_shifts(shifts, n_f, n))
        self._choose_framings(groups, complexity, tracks, effects)
        return self

    @property
    def weights_(self) -> np.ndarray:
        """(F, N, N) float64 pair similarities in input order (class Attributes)."""
        return self.pair_weights_.tensor()

    def _choose_framings(
        self, groups: list[np.ndarray], complexity: np.ndarray, tracks, effects=None
    ) -> None:
        """``framings_``, ``framing_evidence_`` and ``track_error_`` (see class Notes)."""
        weights = self.pair_weights_
        n_f = len(weights.beta)
        evidence = np.zeros((len(groups), n_f))
        track_error = np.full((len(groups), n_f), np.nan)
        framings = np.zeros(len(groups), dtype=int)
        for g, members in enumerate(groups):
            members = np.sort(members)
            fits = np.ones(n_f, dtype=bool)
            if tracks is not None:
                track_error[g], fits = _track_candidates(tracks, members, self.theta)
            if effects is not None and effects[0][members].mean() > 0.5:
                agree = _effect_candidates(effects[1], members[effects[0][members]], self.theta)
                fits = fits & agree if (fits & agree).any() else agree
            sub = weights.members(members)
            evidence[g], framings[g] = self._framing(sub, complexity, fits)
        self.framing_evidence_ = evidence
        self.track_error_ = track_error
        self.framings_ = framings

    def fit_predict(self, Delta: np.ndarray, y: None = None) -> np.ndarray:
        """Fit and return ``labels_``."""
        return self.fit(Delta).labels_

    def check_params(self) -> DefaultGrouping:
        """Raise ``ValueError`` naming the first invalid parameter (``fit`` calls it;
        a learner preset calls it at construction, so a bad ``--set`` fails early)."""
        if not 0 < self.theta < 1:
            raise bad_argument("theta", f"must be in (0, 1), got {self.theta}")
        if not 0 <= self.alpha < 1:
            raise bad_argument("alpha", f"must be in [0, 1), got {self.alpha}")
        ts = self.track_separation
        if ts is not None and not (isinstance(ts, int | float) and np.isfinite(ts) and ts > 0):
            raise bad_argument("track_separation", f"must be None or a ratio > 0, got {ts!r}")
        c, k = self.cohesion, self.cohesion_min_part
        if c is not None and not (isinstance(c, int | float) and 0 < c < 1):
            raise bad_argument("cohesion", f"must be None or a ratio in (0, 1), got {c!r}")
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 2:
            raise bad_argument("cohesion_min_part", f"must be an integer >= 2, got {k!r}")
        return self

    def _complexity(self, n_f: int) -> np.ndarray:
        if self.framing_complexity is None:
            return np.zeros(n_f)
        c = np.asarray(self.framing_complexity, dtype=float)
        if c.shape != (n_f,):
            raise bad_argument("framing_complexity", f"needs {n_f} values, got {c.shape}")
        return c

    def _agglomerate(
        self, weights: _PairWeights, apart: np.ndarray | None = None, tracks=None
    ) -> list[np.ndarray]:
        """Average-linkage merging on ``w`` with one framing per cluster.

        The pair scores (best joint framing, gain, link) are kept for every pair of
        clusters and only the merged cluster's row and column are recomputed after a
        merge: O(F N) per merge instead of O(F N^2) (N = 1000: 73 s -> a few s),
        with the same floating-point operations, so the same merges
        (tests/test_grouping.py compares with the full recomputation).
        """
        st = _AgglomerationState(weights.tensor())
        n = len(st.size)
        refused = np.eye(n, dtype=bool)
        # Cannot-links stay valid on cluster representatives: clusters never mix them.
        never = np.zeros((n, n), bool) if apart is None else apart
        members: list[list[int]] = [[i] for i in range(n)]
        spreads: dict = {}  # the track test's per-part spreads, kept until a part changes
        while True:
            pair = st.best_pair(refused, never, self.cohesion, self.cohesion_min_part)
            if pair is None:
                break
            a, b = min(pair), max(pair)
            f = int(st.f_star[a, b])
            if self._separated(functools.partial(weights.block, f), members[a], members[b]) or (
                tracks is not None
                and min(len(members[a]), len(members[b])) >= 2
                and _tracks_apart(tracks, members[a], members[b], self.track_separation, spreads)
            ):
                refused[a, b] = refused[b, a] = True
                continue
            st.merge(a, b)
            members[a] += members[b]
            members[b] = []
            refused[a, :] = refused[:, a] = False
            refused[a, a] = True
        return [np.array(sorted(members[c])) for c in np.flatnonzero(st.alive)]

    def _separated(self, w_f: Callable, part_a: list[int], part_b: list[int]) -> bool:
        """Whether a merge crosses a real gap: refuse it (``w_f(rows, cols)``: the
        block of the merged framing's ``w``).

        Two conditions, both needed:

        * the pairs across the parts are only marginally similar: their mean
          ``w`` is below ``log(1 / theta)``, i.e. their geometric-mean distance is
          above ``theta^2`` times the backgrounds (a second step of the ``theta``
          scale). Without this condition the test splits large tasks: parts grown
          by merging the closest pairs first always look tighter inside than
          across, and with 8 or more demonstrations per task that difference is
          significant even within one task (docs/grouping.md);
        * the cross-pair similarities are significantly lower than the
          within-part ones (one-sided Mann-Whitney test, exact for small parts, at level
          ``alpha``). With parts this small the test can only reject on strong
          evidence: a fourth demonstration joining three (3 cross pairs against
          3) can never be refused at 1%, while one whose 4 similarities to a
          group of four are all below the group's 6 internal ones is
          (p = 1/210).
        """
        if self.alpha <= 0:
            return False
        across = w_f(part_a, part_b).ravel()
        if np.mean(across) >= np.log(1.0 / self.theta):
            return False
        inside = [w_f(p, p)[np.triu_indices(len(p), 1)] for p in (part_a, part_b)]
        inside = np.concatenate(inside)
        if len(inside) == 0:
            return False
        # Exact distribution for small parts (where it matters), normal approximation above.
        p = mannwhitneyu(across, inside, alternative="less", method="auto").pvalue
        return bool(p < self.alpha)

    @staticmethod
    def _framing(sub: np.ndarray, complexity: np.ndarray, allowed: np.ndarray) -> tuple:
        """Mean pair similarity per framing, and the framing chosen among ``allowed``
        (``sub``: (F, m, m), ``w`` among a group's members)."""
        m = sub.shape[1]
        mean = sub.sum(axis=(1, 2)) / (m * (m - 1))
        best = int(np.flatnonzero(allowed)[np.argmax(mean[allowed])])
        if m < 3:
            return mean, best
        # Jackknife: mean pair similarity with member i left out, per framing.
        row = sub.sum(axis=2)  # (F, m): sum of w over member i's pairs
        loo = (sub.sum(axis=(1, 2))[:, None] - 2 * row) / ((m - 1) * (m - 2))
        diff = loo[best][None, :] - loo  # (F, m)
        se = np.sqrt((m - 1) / m * np.sum((diff - diff.mean(axis=1, keepdims=True)) ** 2, axis=1))
        tied = allowed & ((mean[best] - mean) <= se)
        candidates = np.flatnonzero(tied)
        simplest = candidates[complexity[candidates] == complexity[candidates].min()]
        return mean, int(simplest[np.argmax(mean[simplest])])


def _check_tracks(tracks, n_f: int, n: int) -> list[np.ndarray] | None:
    """Tracks as F finite arrays (N, S, 2K); ``None`` stays ``None``."""
    if tracks is None:
        return None
    if len(tracks) != n_f:
        raise ValueError(f"tracks: need one array per framing ({n_f}), got {len(tracks)}")
    out = []
    for f, t in enumerate(tracks):
        a = np.asarray(t, dtype=float)
        if a.ndim != 3 or a.shape[0] != n or a.shape[1] < 2 or a.shape[2] % 2:
            raise ValueError(f"tracks[{f}]: expected an (N={n}, S, 2K) array, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"tracks[{f}]: must be finite")
        out.append(a)
    return out


def _check_shifts(shifts, n_f: int, n: int) -> list[np.ndarray]:
    """Object shifts as F finite arrays (N, 2)."""
    if len(shifts) != n_f:
        raise ValueError(f"shifts: need one array per framing ({n_f}), got {len(shifts)}")
    out = [np.asarray(x, dtype=float) for x in shifts]
    for f, a in enumerate(out):
        if a.shape != (n, 2) or not np.all(np.isfinite(a)):
            raise ValueError(f"shifts[{f}]: expected a finite ({n}, 2) array, got {a.shape}")
    return out


def _track_errors(tracks: np.ndarray) -> np.ndarray:
    """How far each member's track lies from the others', weighted towards its end.

    ``tracks`` (m, S, 2): for each moment of member ``i``'s track, the distance
    to the nearest point of the other members' tracks (where they went, whatever
    the timing or the phase of a closed figure), averaged with weights rising
    linearly from 0 at the first motion to 1 at the end. The end is where a
    movement converges (a reach's target, a push's end, the figure it settles
    on); the start says nothing, since every movement starts at its start and so
    all of them coincide there in the start framing.
    """
    dist = _nearest_other(tracks)
    weight = np.linspace(0.0, 1.0, tracks.shape[1])
    return dist @ weight / weight.sum()


def _nearest_other(tracks: np.ndarray, k: int = 16) -> np.ndarray:
    """Distance from each point of each track to the nearest point of the other tracks.

    ``tracks`` (m, S, d) -> (m, S). One k-d tree of every point, asked for the ``k``
    nearest; a point whose ``k`` nearest are all its own track's asks a tree of
    the other tracks alone. Exactly what one tree per track of the others gives
    (``tests/test_grouping.py``), in one tree instead of m: a group of 100
    members took 0.14 s per framing that way, m trees of 99 tracks each.
    """
    from scipy.spatial import cKDTree

    m, n_s, d = tracks.shape
    if m < 2:
        return np.full((m, n_s), np.inf)
    points = tracks.reshape(-1, d)
    owner = np.repeat(np.arange(m), n_s)
    k = min(k, len(points))
    dist, idx = cKDTree(points).query(points, k=k)
    dist, idx = dist.reshape(len(points), k), idx.reshape(len(points), k)
    other = owner[idx] != owner[:, None]
    found = other.any(axis=1)
    out = np.where(found, dist[np.arange(len(points)), np.argmax(other, axis=1)], np.inf)
    for i in np.unique(owner[~found]):
        todo = np.flatnonzero(~found & (owner == i))
        out[todo] = cKDTree(np.delete(tracks, i, axis=0).reshape(-1, d)).query(points[todo])[0]
    return out.reshape(m, n_s)


def _track_candidates(tracks: list[np.ndarray], members: np.ndarray, theta: float) -> tuple:
    """Per framing, the group's mean track error, and the framings that fit the tracks.

    A concatenation fits as well as its best part. A framing fits unless its
    error is more than ``1 / theta`` times the smallest one (with ``theta = 0.5``:
    twice as loose as the tightest framing), the same scale-free ratio by which a
    pair counts as similar. A ratio, not a significance test: with four members
    a paired test can hardly reject anything, while a tiny but consistent
    difference (a circle about (0, 0) is as tight in start-origin as in the
    robot frame) must not count.
    """
    per_member = []
    for t in tracks:
        sub = t[members]
        parts = [_track_errors(sub[:, :, 2 * k : 2 * k + 2]) for k in range(t.shape[2] // 2)]
        per_member.append(min(parts, key=lambda e: float(e.mean())))
    error = np.array(per_member).mean(axis=1)  # (F,)
    return error, error <= error.min() / theta


def _effect_candidates(shifts: list[np.ndarray], members: np.ndarray, theta: float) -> np.ndarray:
    """Per framing, whether the directions in which ``members`` moved the object
    agree in it about as well as in the framing where they agree best.

    The spread of a framing is the RMS distance of the members' unit shift
    directions from their mean; a framing is kept unless its spread is more than
    ``1 / theta`` times the smallest (the ratio of :func:`_track_candidates`).
    Translations leave a shift as it is, so only a rotated framing can differ.
    """
    spread = np.zeros(len(shifts))
    for f, x in enumerate(shifts):
        d = x[members]
        u = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
        spread[f] = np.sqrt(np.mean(np.sum((u - u.mean(0)) ** 2, axis=1)))
    return spread <= spread.min() / theta + 1e-9


def _spread(x: np.ndarray) -> float:
    """Mean distance from each track's points to the nearest point of the others'."""
    return float(_nearest_other(x).mean())


def _tracks_apart(
    tracks: list[np.ndarray], a: list[int], b: list[int], ratio: float, spreads=None
) -> bool:
    """Whether two parts, each tight in the framing where both are tightest, lie apart.

    Direction similarity cannot tell two policies apart that agree in direction
    wherever they come close (two concentric circles); where they go can. In the
    framing (or part of a concatenation) where the two parts' own spreads sum
    least, the mean distance of each part's tracks to the other's must exceed
    ``ratio`` times the larger own spread. ``spreads`` (a dict) keeps each part's
    spreads between calls: a cluster is tested against many others before it changes.
    """
    from scipy.spatial import cKDTree

    spreads = {} if spreads is None else spreads
    parts = [t[:, :, 2 * k : 2 * k + 2] for t in tracks for k in range(t.shape[2] // 2)]
    for p in (a, b):
        key = tuple(p)
        if key not in spreads:
            spreads[key] = [_spread(x[p]) for x in parts]
    sa, sb = spreads[tuple(a)], spreads[tuple(b)]
    best = None
    for x, s_a, s_b in zip(parts, sa, sb, strict=True):
        if best is None or s_a + s_b < best[0]:
            best = (s_a + s_b, x, max(s_a, s_b))
    _, x, own = best
    xa, xb = x[a].reshape(-1, 2), x[b].reshape(-1, 2)
    across = 0.5 * (cKDTree(xb).query(xa)[0].mean() + cKDTree(xa).query(xb)[0].mean())
    return bool(across > ratio * own)


#: Entries of an (N, N) score array scanned at once (8 MB of float64).
_BLOCK = 2**20


def _row_blocks(n_rows: int, n_cols: int) -> list[slice]:
    """Slices of consecutive rows, about :data:`_BLOCK` entries each."""
    step = max(1, _BLOCK // max(n_cols, 1))
    return [slice(lo, lo + step) for lo in range(0, n_rows, step)]


class _AgglomerationState:
    """Sums of ``w`` within and across clusters, and every pair's merge scores.

    ``total[f, a, b]`` (pairs inside a, inside b and across) decides the framing
    ``f_star`` the merged cluster would get; ``gains`` whether it beats both
    clusters' own best framings (only the sign of that gain is ever used, so a
    boolean is kept: 1 byte a pair instead of 8), ``link`` the average
    across-similarity in it.
    """

    def __init__(self, w: np.ndarray) -> None:
        n_f, n, _ = w.shape
        self.cross = w  # cross[f, a, b]: sum of w_f over pairs between a and b (w, taken over)
        self.within = np.zeros((n_f, n))  # within[f, a]: sum of w_f over pairs inside a
        self.size = np.ones(n)
        self.alive = np.ones(n, dtype=bool)
        self.best_self = self.within.max(axis=0)
        # Nothing is inside a singleton, so a pair's total evidence is its cross term:
        # ``within[a] + within[b] + cross`` without a copy of the tensor. The (N, N)
        # scores are filled a block of rows at a time, f_star in the smallest integer
        # type: at N = 5000 each float64 (N, N) temporary would be 200 MB.
        self.f_star = np.empty((n, n), np.min_scalar_type(n_f))
        self.gains, self.link = np.empty((n, n), bool), np.empty((n, n))
        for rows in _row_blocks(n, n):
            total = self.cross[:, rows]
            f = total.argmax(axis=0)
            self.f_star[rows] = f
            self.gains[rows] = total.max(axis=0) - self.best_self[rows, None] - self.best_self > 0
            self.link[rows] = np.take_along_axis(total, f[None], axis=0)[0] / np.outer(
                self.size[rows], self.size
            )

    def best_pair(
        self, refused: np.ndarray, never: np.ndarray, ratio: float | None, min_part: int
    ) -> tuple[int, int] | None:
        """The pair of live clusters that may merge with the highest ``link`` (the first
        in row-major order on a tie, as ``np.argmax``), or None.

        A pair may merge when neither ``refused`` nor ``never`` holds, it ``gains``,
        its ``link`` is positive and, with a ``ratio``, :meth:`incohesive` does not
        forbid it. Scanned a block of consecutive rows at a time (views), so that no
        (N, N) temporary is made: at N = 5000 each float64 one would be 200 MB.
        """
        alive, n = self.alive, len(self.alive)
        big = np.flatnonzero(alive & (self.size >= min_part)) if ratio is not None else []
        best, pair = -np.inf, None
        for rows in _row_blocks(n, n):  # views of consecutive rows: no copies
            if not alive[rows].any():
                continue
            ok = ~refused[rows] & ~never[rows] & alive[rows, None] & alive[None, :]
            ok &= self.gains[rows] & (self.link[rows] > 0)
            if len(big) > 1:
                rb = big[(big >= rows.start) & (big < rows.stop)]
                ok[np.ix_(rb - rows.start, big)] &= ~self.incohesive(rb, big, ratio)
            if not ok.any():
                continue
            k = int(np.argmax(np.where(ok, self.link[rows], -np.inf)))
            if self.link[rows].flat[k] > best:
                best, pair = self.link[rows].flat[k], divmod(k + rows.start * n, n)
        return pair

    def incohesive(self, a: np.ndarray, b: np.ndarray, ratio: float) -> np.ndarray:
        """(len(a), len(b)): pairs of clusters whose mean cross similarity (in the merged
        framing) is below ``ratio`` times the less cohesive one's own mean pair
        similarity (in its own best framing)."""
        own_a, own_b = (self.best_self[x] / (self.size[x] * (self.size[x] - 1) / 2) for x in (a, b))
        return ~(self.link[np.ix_(a, b)] >= ratio * np.minimum(own_a[:, None], own_b[None, :]))

    def merge(self, a: int, b: int) -> None:
        """Merge b into a, then recompute a's row and column of the scores."""
        self.within[:, a] += self.within[:, b] + self.cross[:, a, b]
        self.cross[:, a, :] += self.cross[:, b, :]
        self.cross[:, :, a] += self.cross[:, :, b]
        self.cross[:, a, a] = 0.0
        self.size[a] += self.size[b]
        self.alive[b] = False
        self.best_self[a] = self.within[:, a].max()
        row = self.within[:, a, None] + self.within + self.cross[:, a, :]  # total[:, a, :]
        col = self.within + self.within[:, a, None] + self.cross[:, :, a]  # total[:, :, a]
        bs = self.best_self
        for index, t in (((a, slice(None)), row), ((slice(None), a), col)):
            f = t.argmax(axis=0)
            self.f_star[index] = f
            if index[0] == a:
                self.gains[index] = t.max(axis=0) - bs[a] - bs > 0
            else:
                self.gains[index] = t.max(axis=0) - bs - bs[a] > 0
            cross = self.cross[:, a, :] if index[0] == a else self.cross[:, :, a]
            self.link[index] = np.take_along_axis(cross, f[None], axis=0)[0] / (
                self.size[a] * self.size if index[0] == a else self.size * self.size[a]
            )
