"""GMR conditioning (gavagai.learning.gmr, paper eq. 2-4) against gmr 2.0.3 and closed forms."""

from __future__ import annotations

import numpy as np
import pytest
from gmr import GMM
from scipy.special import logsumexp
from scipy.stats import multivariate_normal

from gavagai.learning.gmr import gmr_predict


def _random_mixture(seed: int, k: int, d: int):
    rng = np.random.default_rng(seed)
    w = rng.dirichlet(np.ones(k))
    mu = rng.normal(0.0, 2.0, (k, d))
    a = rng.normal(size=(k, d, d))
    cov = a @ np.swapaxes(a, 1, 2) + 0.2 * np.eye(d)
    return w, mu, cov


@pytest.mark.parametrize(("seed", "k", "d", "dx"), [(0, 3, 5, 3), (1, 4, 4, 1), (2, 2, 6, 4)])
def test_matches_gmr_package(seed: int, k: int, d: int, dx: int) -> None:
    w, mu, cov = _random_mixture(seed, k, d)
    x = np.random.default_rng(seed + 100).normal(0.0, 2.0, (50, dx))
    ref = GMM(n_components=k, priors=w, means=mu, covariances=cov).predict(np.arange(dx), x)
    np.testing.assert_allclose(gmr_predict(w, mu, cov, x), ref, rtol=1e-9, atol=1e-10)


def test_single_gaussian_is_the_closed_form_conditional() -> None:
    w, mu, cov = _random_mixture(3, 1, 5)
    dx = 2
    x = np.random.default_rng(0).normal(size=(20, dx))
    sxx, syx = cov[0, :dx, :dx], cov[0, dx:, :dx]
    expected = mu[0, dx:] + np.linalg.solve(sxx, (x - mu[0, :dx]).T).T @ syx.T
    np.testing.assert_allclose(gmr_predict(w, mu, cov, x), expected, rtol=1e-11, atol=1e-12)


def test_component_posteriors_are_eq3() -> None:
    w, mu, cov = _random_mixture(4, 3, 4)
    dx = 2
    x = np.random.default_rng(1).normal(size=(10, dx))
    _, log_h = gmr_predict(w, mu, cov, x, return_log_h=True)
    logp = np.stack(
        [
            np.log(w[i]) + multivariate_normal(mu[i, :dx], cov[i, :dx, :dx]).logpdf(x)
            for i in range(3)
        ],
        axis=1,
    )
    np.testing.assert_allclose(log_h, logp - logsumexp(logp, axis=1, keepdims=True), atol=1e-10)


def test_far_query_stays_finite_and_picks_the_nearest_component() -> None:
    # Every density underflows to 0 at 1e4 sigma: the log domain still ranks them.
    w = np.array([0.5, 0.5])
    mu = np.array([[0.0, 1.0], [1.0, -1.0]])
    cov = np.stack([0.01 * np.eye(2), 0.01 * np.eye(2)])
    y, log_h = gmr_predict(w, mu, cov, np.array([[100.0]]), return_log_h=True)
    assert np.all(np.isfinite(y)) and np.all(np.isfinite(log_h))
    assert y[0, 0] == pytest.approx(-1.0)


def test_nearly_singular_input_block_is_handled() -> None:
    w = np.array([1.0])
    mu = np.zeros((1, 3))
    v = np.array([1.0, 1.0, 0.5])
    cov = (np.outer(v, v) + 1e-13 * np.eye(3))[None]  # x0, x1 collinear
    y = gmr_predict(w, mu, cov, np.array([[1.0, 1.0]]))
    assert np.isfinite(y).all()
    assert y[0, 0] == pytest.approx(0.5, rel=1e-3)


def test_bad_input_raises_value_error() -> None:
    w, mu, cov = _random_mixture(0, 2, 3)
    with pytest.raises(ValueError):
        gmr_predict(w, mu, cov, np.ones((2, 3)))  # no output dimension left
    with pytest.raises(ValueError):
        gmr_predict(w[:1], mu, cov, np.ones((2, 1)))
