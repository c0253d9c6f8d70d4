"""Projection of variable-length sequences to a few numbers: kernels on prototypes.

The paper's learner cannot feed a raw speech wave or gesture path to its context
models, so it describes each one by its similarity to a few prototype sequences,
found by a k-means variant under DTW on an independent episode (one the
experiment's words or gestures do not occur in). The default learner finds them
instead among what it perceived in the demonstrations, with a kernel width from
the same perceptions (``width="neighbour"``, docs/learners.md "Perception"), so
that kinds outside any fixed set do not all land far from every prototype.
:class:`PrototypeProjector` does
this for any kind of sequence: MFCC frames (T, 13) for speech, normalised paths
(T, 2) from :func:`gesture_features` for gestures.

Prototypes are medoids (members of the episode), because the DTW mean of a set of
sequences is not defined in closed form; the clusters are found by k-medoids
with k-medoids++ seeding and alternating assignment / medoid updates, restarted
``n_init`` times (the lowest total distance wins), all on one precomputed DTW
matrix, so the result is deterministic given ``random_state``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from gavagai.perception.dtw import pairwise_dtw

__all__ = ["PrototypeProjector", "gesture_features", "k_medoids"]

#: The ``"neighbour"`` width is at least this share of the median distance between
#: two distinct fitted sequences. Only near-copies bring it down there: a studio
#: lesson whose fake microphone replayed one file per word gave nearest distances
#: of 0.1-1.4 DTW units against 78 between the words; with one more copy, a new
#: recording of a word 5 units from its own lay 32 widths from every prototype,
#: where all its kernel features vanish and the selector no longer hears the word.
#: On the development experiments (random 0-79, experiments 1, 2 and 2-beyond; 92
#: with speech, 73 with gestures) the width over that median was 0.455 at least
#: for speech and 0.050 for gestures (distinct LASA shapes, each drawn alike), so
#: the floor binds on none of them (nor on reporting seeds 1000-1099: 0.477 and
#: 0.055; docs/results.md, eighteenth session).
NEIGHBOUR_FLOOR = 0.04


def k_medoids(
    distances: np.ndarray,
    n_clusters: int,
    rng: np.random.Generator,
    n_init: int = 10,
    max_iter: int = 100,
) -> tuple[np.ndarray, float]:
    """k-medoids on a precomputed distance matrix.

    Each restart seeds with k-medoids++ (first medoid uniform, each next one with
    probability proportional to the squared distance to the nearest medoid so
    far), then alternates assigning every point to its nearest medoid and moving
    each medoid to the member with the least summed distance to its cluster,
    until nothing changes.

    Returns
    -------
    medoids : numpy.ndarray
        Indices of the ``n_clusters`` medoids, sorted.
    inertia : float
        Sum of distances from every point to its medoid.
    """
    d = np.asarray(distances, dtype=np.float64)
    n = d.shape[0]
    if d.shape != (n, n):
        raise ValueError(f"need a square distance matrix, got {d.shape}")
    if not 1 <= n_clusters <= n:
        raise ValueError(f"cannot choose {n_clusters} medoids among {n} sequences")
    best, best_inertia = None, np.inf
    for _ in range(max(1, n_init)):
        medoids = [int(rng.integers(n))]
        nearest = d[medoids[0]].copy()
        while len(medoids) < n_clusters:
            weights = nearest**2
            weights[medoids] = 0.0
            total = weights.sum()
            if total > 0:
                pick = int(rng.choice(n, p=weights / total))
            else:  # every remaining point coincides with a medoid
                pick = int(rng.choice(np.setdiff1d(np.arange(n), medoids)))
            medoids.append(pick)
            nearest = np.minimum(nearest, d[pick])
        medoids = np.array(medoids)
        for _ in range(max_iter):
            labels = np.argmin(d[:, medoids], axis=1)
            labels[medoids] = np.arange(n_clusters)  # a medoid belongs to its own cluster
            new = medoids.copy()
            for c in range(n_clusters):
                members = np.flatnonzero(labels == c)
                new[c] = members[np.argmin(d[np.ix_(members, members)].sum(axis=1))]
            if np.array_equal(new, medoids):
                break
            medoids = new
        inertia = float(d[:, medoids].min(axis=1).sum())
        if inertia < best_inertia - 1e-12:
            best, best_inertia = np.sort(medoids), inertia
    return best, best_inertia


class PrototypeProjector:
    """Kernel features exp(-DTW / sigma) of a sequence to prototype sequences.

    Parameters
    ----------
    n_prototypes : int
        Number of prototypes, i.e. the dimension of the projection (the paper
        uses 3; 8-16 separate more words).
    sigma : float, optional
        Kernel width in DTW-distance units. If None it is learned in :meth:`fit`
        by the ``width`` rule.
    width : {"prototype", "neighbour"}
        How :meth:`fit` learns sigma. ``"prototype"`` (the paper learner's): the
        median, over the fitted sequences that are not prototypes, of the DTW
        distance to their nearest prototype -- a typical within-cluster distance,
        so a sequence like the episode's gets features around exp(-1) for its own
        prototype. It needs sequences that are not prototypes. ``"neighbour"``:
        the ``quantile`` of every fitted sequence's distance to its nearest other
        fitted sequence (positive distances only), defined however many of the
        sequences are prototypes -- the scale at which two perceptions count as
        alike (see :data:`gavagai.perception.context` for the measurement) --
        and at least :data:`NEIGHBOUR_FLOOR` of the median distance between
        distinct sequences, against near-copies.
    quantile : float
        Quantile in (0, 1] of the ``"neighbour"`` rule.
    at_most : bool
        If True, ``n_prototypes`` is an upper bound: with fewer sequences, every
        sequence is a prototype (a learner fitting on what it perceived cannot
        ask for more). If False, fewer sequences than prototypes is an error.
    n_init : int
        k-medoids restarts; the one with the lowest total distance is kept.
    max_fit : int or None
        If set, the prototypes and the width are found among at most this many of
        the fitted sequences, drawn without replacement by ``random_state`` (the
        others are only projected). The DTW matrix of the fit grows as the square
        of the sequences: 1000 utterances took 56 s on one core, 256 take 3.6 s.
        None (or at least as many as fitted): all of them, nothing drawn.
    random_state : int, numpy.random.Generator or None
        Seeds the k-medoids++ initialisation.

    Attributes
    ----------
    prototypes_ : list of numpy.ndarray
        The medoid sequences.
    prototype_indices_ : numpy.ndarray
        Their positions in the fitted list.
    fit_indices_ : numpy.ndarray
        Positions of the sequences the prototypes and width were found among.
    sigma_ : float
        The kernel width used.
    inertia_ : float
        Sum of DTW distances of the fitted sequences to their nearest prototype.
    n_features_in_ : int
        Feature dimension d of the (T, d) sequences.
    """

    def __init__(
        self,
        n_prototypes: int = 3,
        sigma: float | None = None,
        random_state=None,
        n_init: int = 10,
        width: str = "prototype",
        quantile: float = 0.5,
        at_most: bool = False,
        max_fit: int | None = None,
    ) -> None:
        self.n_prototypes = n_prototypes
        self.sigma = sigma
        self.random_state = random_state
        self.n_init = n_init
        self.width = width
        self.quantile = quantile
        self.at_most = at_most
        self.max_fit = max_fit

    def fit(self, sequences: Sequence[np.ndarray], y=None) -> PrototypeProjector:
        """Find the prototypes (and sigma) among ``sequences``."""
        seqs = [np.asarray(s, dtype=np.float64) for s in sequences]
        k = min(self.n_prototypes, len(seqs)) if self.at_most else self.n_prototypes
        if not seqs or len(seqs) < k:
            raise ValueError(f"need at least {max(k, 1)} sequences to find as many prototypes")
        rng = np.random.default_rng(self.random_state)
        self.fit_indices_ = self._fit_subset(len(seqs), k, rng)
        dist = pairwise_dtw([seqs[i] for i in self.fit_indices_])
        idx, inertia = k_medoids(dist, k, rng, n_init=self.n_init)
        self.prototype_indices_ = self.fit_indices_[idx]
        self.prototypes_ = [seqs[i].copy() for i in self.prototype_indices_]
        self.inertia_ = inertia
        self.n_features_in_ = 1 if seqs[0].ndim == 1 else seqs[0].shape[1]
        if self.sigma is None:
            self.sigma_ = self._learned_width(dist, idx)
        else:
            if not self.sigma > 0:
                raise ValueError(f"sigma must be positive, got {self.sigma}")
            self.sigma_ = float(self.sigma)
        return self

    def _fit_subset(self, n: int, k: int, rng: np.random.Generator) -> np.ndarray:
        """Indices of the sequences to fit among: all, or ``max_fit`` drawn (sorted)."""
        if self.max_fit is None:
            return np.arange(n)
        if not isinstance(self.max_fit, int | np.integer) or self.max_fit < k:
            raise ValueError(f"max_fit must be an integer >= {k} prototypes, got {self.max_fit!r}")
        if n <= self.max_fit:
            return np.arange(n)
        return np.sort(rng.choice(n, int(self.max_fit), replace=False))

    def _learned_width(self, dist: np.ndarray, idx: np.ndarray) -> float:
        """Sigma from the fitted sequences' distances (the ``width`` rule); 1 if none differ."""
        if self.width == "prototype":
            others = np.setdiff1d(np.arange(len(dist)), idx)
            nearest = dist[np.ix_(others, idx)].min(axis=1) if others.size else np.zeros(0)
            positive = nearest[nearest > 0]
            return float(np.median(positive)) if positive.size else 1.0
        if self.width != "neighbour":
            raise ValueError(f"width must be 'prototype' or 'neighbour', got {self.width!r}")
        if not 0 < self.quantile <= 1:
            raise ValueError(f"quantile must be in (0, 1], got {self.quantile}")
        d = dist + np.diag(np.full(len(dist), np.inf))
        nearest = d.min(axis=1)
        positive = nearest[np.isfinite(nearest) & (nearest > 0)]
        pairs = dist[np.triu_indices(len(dist), 1)]
        pairs = pairs[np.isfinite(pairs) & (pairs > 0)]
        if not pairs.size:  # every sequence alike: every feature is 1 whatever the width
            return 1.0
        floor = NEIGHBOUR_FLOOR * float(np.median(pairs))
        return max(float(np.quantile(positive, self.quantile)) if positive.size else 0.0, floor)

    def distances(self, sequences: Sequence[np.ndarray]) -> np.ndarray:
        """DTW distance of every sequence to every prototype, shape (n, n_prototypes)."""
        if not hasattr(self, "prototypes_"):
            raise RuntimeError("PrototypeProjector is not fitted; call fit first")
        return pairwise_dtw(list(sequences), self.prototypes_)

    def transform(self, sequences: Sequence[np.ndarray]) -> np.ndarray:
        """Kernel features exp(-d / sigma_), shape (n, n_prototypes), in (0, 1]."""
        return np.exp(-self.distances(sequences) / self.sigma_)

    def fit_transform(self, sequences: Sequence[np.ndarray], y=None) -> np.ndarray:
        """Fit on ``sequences`` and project them."""
        return self.fit(sequences).transform(sequences)


def gesture_features(path: np.ndarray, n_points: int = 64) -> np.ndarray:
    """A gesture's shape, independent of where and how large it was drawn.

    The path is resampled to ``n_points`` points equally spaced along its arc
    length (so drawing speed and sampling rate do not matter, only the shape and
    its direction of travel), then centred on the mean of those points and scaled
    so that their RMS distance to the centre is 1. A path that does not move (a
    single point, or "no gesture") has no shape: it maps to ``n_points`` zeros.

    Parameters
    ----------
    path : numpy.ndarray
        Shape (T, 2) (any dimension works), points in drawing order.
    n_points : int
        Length of the resampled path.

    Returns
    -------
    numpy.ndarray
        Shape (n_points, d).
    """
    p = np.asarray(path, dtype=np.float64)
    if p.ndim != 2 or p.shape[0] == 0:
        raise ValueError(f"a gesture path is a non-empty (T, d) array, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("the gesture path contains NaN or infinite values")
    if n_points < 2:
        raise ValueError("n_points must be at least 2")
    step = np.linalg.norm(np.diff(p, axis=0), axis=1)
    keep = np.concatenate([[True], step > 0])
    p, step = p[keep], step[step > 0]
    if p.shape[0] < 2:
        return np.zeros((n_points, p.shape[1]))
    arc = np.concatenate([[0.0], np.cumsum(step)])
    targets = np.linspace(0.0, arc[-1], n_points)
    resampled = np.column_stack([np.interp(targets, arc, p[:, k]) for k in range(p.shape[1])])
    resampled -= resampled.mean(axis=0)
    rms = np.sqrt(np.mean(np.sum(resampled**2, axis=1)))
    return resampled / rms if rms > 0 else np.zeros_like(resampled)
