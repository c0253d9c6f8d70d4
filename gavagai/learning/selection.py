"""Group selection: which learned group does a new context call for?

Both selectors are fitted on the context vectors of the grouped demonstrations
and score every group for a new context; the highest score wins.

- :class:`GaussianSelector` is the paper's (section III.E.a): per group and per
  dimension a Gaussian with the group's mean and variance, and the relevance
  score R_t = prod_d p_dt (summed in logs here).
- :class:`DiscriminantSelector` is the default. Measured in the reference notes,
  the paper's score is outvoted by irrelevant dimensions whose variance, estimated
  from four samples, happens to be small (0.70-0.80 selection in experiment 1
  with real speech). Here the covariance is pooled over all groups (with
  shrinkage), so a direction in which the groups do not differ cannot vote. The
  selector still treats every dimension alike (no channel is known to be
  linguistic); only the data say which matter.
"""

from __future__ import annotations

import numpy as np


def standard_scale(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each column's mean and standard deviation, the latter floored a little above
    zero (relative to the largest), so that a constant column divides safely."""
    std = X.std(0)
    return X.mean(0), std + 1e-12 * (std.max() + 1e-300)


def _check(contexts: np.ndarray, groups: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    X = np.asarray(contexts, float)
    g = np.asarray(groups)
    keep = g >= 0
    labels = np.unique(g[keep])
    if len(labels) == 0:
        raise ValueError("no grouped demonstrations to select among")
    return X[keep], g[keep], labels


class GaussianSelector:
    """The paper's relevance score: a product of per-dimension Gaussians.

    Parameters
    ----------
    var_floor : float
        Variance floor, relative to each dimension's variance over all grouped
        demonstrations: only guards against a zero variance (division by zero);
        the paper states none.
    """

    def __init__(self, var_floor: float = 1e-6) -> None:
        self.var_floor = var_floor

    def fit(self, contexts: np.ndarray, groups: np.ndarray) -> GaussianSelector:
        X, g, self.groups_ = _check(contexts, groups)
        pooled = X.var(0) + 1e-300
        self.means_ = np.array([X[g == k].mean(0) for k in self.groups_])
        var = np.array([X[g == k].var(0) for k in self.groups_])
        self.vars_ = np.maximum(var, self.var_floor * pooled)
        return self

    def scores(self, contexts: np.ndarray) -> np.ndarray:
        """log R_t for each context (n, n_groups)."""
        X = np.atleast_2d(np.asarray(contexts, float))
        z = (X[:, None, :] - self.means_[None]) ** 2 / self.vars_[None]
        return -0.5 * (z + np.log(2 * np.pi * self.vars_[None])).sum(-1)

    def predict(self, contexts: np.ndarray) -> np.ndarray:
        return self.groups_[np.argmax(self.scores(contexts), axis=1)]


class DiscriminantSelector:
    """Linear discriminant with a shrunk pooled covariance (the default).

    Each dimension is standardised over the grouped demonstrations, then groups
    get Gaussian models with their own means and one covariance pooled over all
    groups, shrunk towards a scaled identity by the Ledoit-Wolf rule (scikit-
    learn's ``LinearDiscriminantAnalysis(solver="lsqr", shrinkage="auto")``).

    Why each part, measured on experiment 1's true groups, seeds 0-5, selection
    accuracy (``docs/learners.md``): per-group per-dimension Gaussians (the paper)
    0.69 with 3 speech prototypes, 0.87 with 16 -- four samples give chance-tight
    variances in irrelevant dimensions that outvote the relevant one; pooling the
    variance over groups (diagonal) 0.90 -- but the 16 prototype features of one
    sound are strongly correlated, so one difference is counted 16 times; pooling
    the full covariance with shrinkage (this) 1.00. Every dimension is still
    treated alike: the discriminant learns from the grouping which directions
    separate groups, not from any knowledge of which channel is linguistic.
    """

    def fit(self, contexts: np.ndarray, groups: np.ndarray) -> DiscriminantSelector:
        from sklearn.discriminant_analysis import LinearDiscriminantAnalysis

        X, g, self.groups_ = _check(contexts, groups)
        self.mean_, self.scale_ = standard_scale(X)
        if len(self.groups_) == 1:  # every context calls for the one group there is
            self.lda_ = None
            return self
        self.lda_ = LinearDiscriminantAnalysis(solver="lsqr", shrinkage="auto", priors=None)
        # Equal priors: how often a task was demonstrated says nothing about the
        # next context.
        self.lda_.set_params(priors=np.full(len(self.groups_), 1 / len(self.groups_)))
        self.lda_.fit((X - self.mean_) / self.scale_, g)
        return self

    def scores(self, contexts: np.ndarray) -> np.ndarray:
        """Log score of each group for each context (n, n_groups), up to a constant."""
        X = np.atleast_2d(np.asarray(contexts, float))
        if self.lda_ is None:
            return np.zeros((len(X), 1))
        return self.lda_.decision_function((X - self.mean_) / self.scale_).reshape(len(X), -1)

    def predict(self, contexts: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(np.asarray(contexts, float))
        if self.lda_ is None:
            return np.full(len(X), self.groups_[0])
        return self.lda_.predict((X - self.mean_) / self.scale_)

    def posterior(self, contexts: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(np.asarray(contexts, float))
        if self.lda_ is None:
            return np.ones((len(X), 1))
        return self.lda_.predict_proba((X - self.mean_) / self.scale_)
