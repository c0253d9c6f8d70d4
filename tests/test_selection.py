"""Group selection formulas against closed forms and scikit-learn."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats
from sklearn.discriminant_analysis import LinearDiscriminantAnalysis

from gavagai.learning.selection import DiscriminantSelector, GaussianSelector


def data(seed=0):
    rng = np.random.default_rng(seed)
    means = np.array([[0, 0, 0], [3, 0, 0], [0, 3, 0]], float)
    X = np.concatenate([m + rng.normal(size=(4, 3)) for m in means])
    g = np.repeat([0, 1, 2], 4)
    return X, g, rng


def test_gaussian_selector_is_product_of_per_dimension_gaussians():
    X, g, rng = data()
    sel = GaussianSelector().fit(X, g)
    x = rng.normal(size=(5, 3))
    for k in range(3):
        mu, sd = X[g == k].mean(0), X[g == k].std(0)
        expect = stats.norm.logpdf(x, mu, sd).sum(1)
        np.testing.assert_allclose(sel.scores(x)[:, k], expect, rtol=1e-10)


def test_gaussian_selector_ignores_ungrouped_and_floors_zero_variance():
    X, g, _ = data()
    X[g == 0, 2] = 1.0  # a constant dimension in one group
    g = g.copy()
    g[0] = -1
    sel = GaussianSelector().fit(X, g)
    assert list(sel.groups_) == [0, 1, 2]
    assert np.isfinite(sel.scores(X)).all()


def test_discriminant_selector_matches_sklearn_lda_on_standardised_data():
    X, g, rng = data(1)
    sel = DiscriminantSelector().fit(X, g)
    Z = (X - X.mean(0)) / X.std(0)
    ref = LinearDiscriminantAnalysis(solver="lsqr", shrinkage="auto", priors=[1 / 3] * 3).fit(Z, g)
    x = rng.normal(size=(6, 3)) * 2
    np.testing.assert_array_equal(sel.predict(x), ref.predict((x - X.mean(0)) / X.std(0)))
    np.testing.assert_allclose(sel.posterior(x).sum(1), 1.0)


def test_discriminant_selector_not_outvoted_by_chance_tight_dimension():
    """A dimension irrelevant to every group, tight by chance in one, must not decide."""
    relevant = np.array([-0.3, -0.1, 0.1, 0.3])
    X = np.concatenate(
        [
            np.c_[0.0 + relevant, [0.50, 0.51, 0.49, 0.50]],  # group 0: chance-tight in dim 1
            np.c_[1.0 + relevant, [-0.9, 0.8, -0.2, 0.4]],  # group 1: dim 1 spread as it should
        ]
    )
    g = np.repeat([0, 1], 4)
    test = np.array([[0.65, 0.5]])  # nearer group 1 in the dimension that matters
    assert DiscriminantSelector().fit(X, g).predict(test)[0] == 1
    assert GaussianSelector().fit(X, g).predict(test)[0] == 0  # the paper's score is outvoted


@pytest.mark.parametrize("selector", [GaussianSelector, DiscriminantSelector])
def test_one_group_is_chosen_for_every_context(selector):
    """A learner that found one group calls for it whatever the context (scikit-learn's
    discriminant refuses a single class: the studio met this with two circles)."""
    rng = np.random.default_rng(0)
    X = rng.normal(size=(6, 4))
    sel = selector().fit(X, np.array([3, 3, 3, -1, 3, 3]))
    far = rng.normal(size=(5, 4)) * 100
    np.testing.assert_array_equal(sel.predict(far), [3] * 5)
    assert sel.scores(far).shape == (5, 1)
