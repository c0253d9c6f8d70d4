"""ILO-GMR: incremental local online Gaussian mixture regression.

The learner's policy regressor (Cederborg & Oudeyer 2013, appendix VI-C a): keep
every demonstrated (state, action) point; for each query take its N nearest
stored points, fit an M-component Gaussian mixture to them by EM on the joint
[x, y] space and answer E[y | x] (:mod:`gavagai.learning.gmr`, eq. 2-4). No
global model is ever refitted, so adding demonstrations is appending data.

The per-query work (gather, centring, EM, conditioning, clipping) is one compiled
loop over the queries: one query costs about 0.08 ms with the k-d tree look-up
(30 of 5,000 6-D points, M = 3; ``benchmarks/bench_ilogmr.py``), and a batch
pays Python's overhead once.
"""

from __future__ import annotations

import numba
import numpy as np
from scipy.spatial import cKDTree
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils.validation import check_is_fitted, validate_data

from gavagai.learning.gmm import (
    _INIT_CODES,
    INITS,
    data_moments,
    em,
    init_resp,
    m_step,
)
from gavagai.learning.gmr import condition_one

# k-means rounds that refine the initial split before EM (see gmm._lloyd).
_N_LLOYD = 10
# Floor on a column's spread, as a fraction of the widest column's (see `_scaling`).
_GLOBAL_SCALE_FLOOR = 1e-6


@numba.njit(cache=True)
def _predict_kernel(  # noqa: PLR0913 (numba kernel)
    zs, idx, xq, n_comp, n_iter, n_lloyd, tol, reg, min_mass, init_code, uniforms, clip, out
):
    """Local EM + GMR for every query; arrays in the globally standardised space."""
    n_q, nn = idx.shape
    d = zs.shape[1]
    dx = xq.shape[1]
    dy = d - dx
    local = np.empty((nn, d))
    centre = np.empty(d)
    mean0 = np.empty(d)
    cov0 = np.empty((d, d))
    ridge = np.full(d, reg)
    resp = np.empty((nn, n_comp))
    weights = np.empty(n_comp)
    means = np.empty((n_comp, d))
    covs = np.empty((n_comp, d, d))
    chol = np.empty((d, d))
    wa = np.empty(d)
    wb = np.empty(d)
    xl = np.empty(dx)
    yl = np.empty(dy)
    log_h = np.empty(n_comp)
    y_comp = np.empty((n_comp, dy))
    cx = np.empty((dx, dx))
    sa = np.empty(dx)
    sb = np.empty(dx)
    sc = np.empty(dx)
    for q in range(n_q):
        for i in range(nn):
            for j in range(d):
                local[i, j] = zs[idx[q, i], j]
        # Centre on the neighbourhood (a query far from the origin of the global
        # standardisation would otherwise lose digits in the covariances).
        data_moments(local, centre, cov0)
        for j in range(d):
            for i in range(nn):
                local[i, j] -= centre[j]
        for j in range(dx):
            xl[j] = xq[q, j] - centre[j]
        data_moments(local, mean0, cov0)
        init_resp(local, n_comp, init_code, uniforms, mean0, cov0, resp, n_lloyd)
        m_step(local, resp, ridge, min_mass, mean0, cov0, weights, means, covs)
        em(local, n_iter, tol, ridge, min_mass, weights, means, covs, resp, chol, wa, wb)
        condition_one(weights, means, covs, xl, dx, yl, log_h, y_comp, cx, sa, sb, sc)
        for a in range(dy):
            y = centre[dx + a] + yl[a]
            if clip >= 0.0:
                lo = np.inf
                hi = -np.inf
                for i in range(nn):
                    v = zs[idx[q, i], dx + a]
                    lo = min(lo, v)
                    hi = max(hi, v)
                pad = clip * (hi - lo)
                y = min(max(y, lo - pad), hi + pad)
            out[q, a] = y


class ILOGMR(RegressorMixin, BaseEstimator):
    """Incremental local online Gaussian mixture regression (ILO-GMR).

    Parameters
    ----------
    n_neighbors
        N, the size of each query's local database. The paper takes it slightly
        above M times the joint dimension, so each component has about d points.
        More than the stored points means all of them.
    n_components
        M, Gaussians per local mixture. Reduced per fit to ``N // d`` (at least 1)
        when the neighbourhood cannot support M full covariances in d dimensions.
    n_iter, tol
        At most ``n_iter`` EM rounds, stopping once the mean log-likelihood moves
        by less than ``tol`` (in nats a point).
    reg
        Ridge on every covariance diagonal, in the standardised units (so a
        fraction of each column's overall variance: unit-free). It bounds a
        component collapsing onto a line (three demonstrations of one path). It
        is deliberately not relative to the neighbourhood's own spread: that
        would inflate a locally constant column (jitter) to unit variance and let
        its noise steer the answer.
    min_mass
        Floor on component mass, in pseudo-points drawn from the neighbourhood's
        own Gaussian; an emptied component then stays harmless.
    init
        ``"axis"`` (equal-count slices along the neighbourhood's principal axis:
        deterministic, and the natural split of a path segment) or
        ``"kmeans++"`` (seeded by ``random_state``); either is refined by a few
        k-means rounds.
    clip
        Each output is clipped to the neighbours' range of it widened by this
        fraction of the range on each side; ``None`` disables. A safety net for
        a control loop: away from the data GMR extrapolates linearly without
        bound, and the hand should not be sent faster than anything shown.
    scaling
        How inputs are standardised for the neighbour search: ``"feature"``
        (each column by its own spread; for inputs in mixed units) or
        ``"isotropic"`` (one spread for all input columns, which keeps the
        geometry of inputs that share a unit, e.g. hand positions).
    random_state
        Seed for ``init="kmeans++"``: drawn once at ``fit``, so a query's answer
        does not depend on what else was predicted or in which order.

    Attributes
    ----------
    n_features_in_, n_outputs_, n_samples_fit_
        Input width, output width and stored points.
    n_neighbors_, n_components_
        The N and M actually used (after the caps above).
    x_mean_, x_scale_, y_mean_, y_scale_
        Standardisation learned at ``fit``.
    X_fit_, Y_fit_
        The stored data, in the caller's units.
    tree_
        :class:`scipy.spatial.cKDTree` over standardised ``X_fit_``.
    """

    def __init__(  # noqa: PLR0913 (estimator parameters)
        self,
        n_neighbors: int = 30,
        n_components: int = 3,
        n_iter: int = 30,
        tol: float = 1e-5,
        reg: float = 1e-5,
        min_mass: float = 1e-3,
        init: str = "axis",
        clip: float | None = 0.5,
        scaling: str = "feature",
        random_state: int | None = None,
    ) -> None:
        self.n_neighbors = n_neighbors
        self.n_components = n_components
        self.n_iter = n_iter
        self.tol = tol
        self.reg = reg
        self.min_mass = min_mass
        self.init = init
        self.clip = clip
        self.scaling = scaling
        self.random_state = random_state

    # ------------------------------------------------------------------ fitting
    def fit(self, X: np.ndarray, Y: np.ndarray) -> ILOGMR:
        """Store the demonstrations (X: states (n, dx), Y: actions (n, dy) or (n,))."""
        self._check_params()
        X, Y = self._validate(X, Y, reset=True)
        self._y_1d = Y.ndim == 1
        self._store(X, Y.reshape(len(Y), -1))
        return self

    def partial_fit(self, X: np.ndarray, Y: np.ndarray) -> ILOGMR:
        """Append demonstrations and rebuild the index (the incremental part).

        The standardisation is relearned on all stored data, so that a first
        small batch does not fix the neighbour metric for good.
        """
        if not hasattr(self, "tree_"):
            return self.fit(X, Y)
        X, Y = self._validate(X, Y, reset=False)
        Y = Y.reshape(len(Y), -1)
        if Y.shape[1] != self.n_outputs_:
            raise ValueError(f"Y: expected {self.n_outputs_} outputs, got {Y.shape[1]}")
        self._store(np.vstack([self.X_fit_, X]), np.vstack([self.Y_fit_, Y]))
        return self

    def _validate(self, X, Y, reset: bool):
        return validate_data(self, X, Y, reset=reset, multi_output=True, y_numeric=True)

    def _store(self, X: np.ndarray, Y: np.ndarray) -> None:
        self.X_fit_ = np.array(X, dtype=float)
        self.Y_fit_ = np.array(Y, dtype=float)
        self.n_outputs_ = Y.shape[1]
        self.n_samples_fit_ = X.shape[0]
        self.x_mean_, self.x_scale_ = _scaling(self.X_fit_, self.scaling)
        self.y_mean_, self.y_scale_ = _scaling(self.Y_fit_, "feature")
        xs = (self.X_fit_ - self.x_mean_) / self.x_scale_
        ys = (self.Y_fit_ - self.y_mean_) / self.y_scale_
        self._z = np.ascontiguousarray(np.hstack([xs, ys]))
        self.tree_ = cKDTree(xs)
        d = self._z.shape[1]
        self.n_neighbors_ = min(int(self.n_neighbors), self.n_samples_fit_)
        self.n_components_ = max(1, min(int(self.n_components), self.n_neighbors_ // d))
        self._uniforms = np.random.default_rng(self.random_state).random(self.n_components_)

    def _check_params(self) -> None:
        for name in ("n_neighbors", "n_components", "n_iter"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"{name}: must be a positive integer, got {v!r}")
        for name in ("tol", "reg", "min_mass"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float, np.floating)) and np.isfinite(v) and v >= 0):
                raise ValueError(f"{name}: must be a finite number >= 0, got {v!r}")
        if self.init not in INITS:
            raise ValueError(f"init: must be one of {INITS}, got {self.init!r}")
        if self.scaling not in ("feature", "isotropic"):
            raise ValueError(f"scaling: must be 'feature' or 'isotropic', got {self.scaling!r}")
        if self.clip is not None and not (np.isfinite(self.clip) and self.clip >= 0):
            raise ValueError(f"clip: must be None or a number >= 0, got {self.clip!r}")

    # --------------------------------------------------------------- predicting
    def predict(self, X: np.ndarray) -> np.ndarray:
        """E[y | x] for each row of X (n, dx): (n, dy), or (n,) if ``fit`` had a 1-D Y.

        One row costs the tree look-up plus one local EM. A float64 array of
        the right width skips scikit-learn's validation (tens of microseconds,
        as much as the EM itself); anything else goes through it.
        """
        check_is_fitted(self, "tree_")
        fast = (
            type(X) is np.ndarray
            and X.dtype == np.float64
            and X.ndim == 2
            and X.shape[1] == self.n_features_in_
            and X.shape[0] > 0
        )
        if not fast:
            X = validate_data(self, X, reset=False)
        elif not np.isfinite(X).all():
            raise ValueError("X: Input X contains NaN or infinity.")
        out = np.empty((X.shape[0], self.n_outputs_))
        if X.shape[0]:
            xs = (X - self.x_mean_) / self.x_scale_
            _, idx = self.tree_.query(xs, k=self.n_neighbors_)
            idx = np.asarray(idx, dtype=np.int64).reshape(X.shape[0], self.n_neighbors_)
            _predict_kernel(
                self._z,
                idx,
                np.ascontiguousarray(xs),
                self.n_components_,
                int(self.n_iter),
                _N_LLOYD,
                float(self.tol),
                float(self.reg),
                float(self.min_mass),
                _INIT_CODES[self.init],
                self._uniforms,
                -1.0 if self.clip is None else float(self.clip),
                out,
            )
            out = out * self.y_scale_ + self.y_mean_
        return out[:, 0] if self._y_1d else out

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.single_output = False
        tags.target_tags.multi_output = True
        return tags


def _scaling(a: np.ndarray, mode: str) -> tuple[np.ndarray, np.ndarray]:
    """Column means and spreads.

    A spread is floored at ``_GLOBAL_SCALE_FLOOR`` of the widest column's: a
    column that is constant up to simulation jitter would otherwise be blown up
    to unit variance and decide every neighbour search. All constant: spread 1.
    """
    mean = a.mean(axis=0)
    std = a.std(axis=0)
    if mode == "isotropic":
        std = np.full_like(std, np.sqrt(np.mean(std**2)))
    widest = float(std.max())
    if not widest > 0.0:
        return mean, np.ones_like(std)
    return mean, np.maximum(std, _GLOBAL_SCALE_FLOOR * widest)
