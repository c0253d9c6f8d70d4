"""EM for Gaussian mixtures (gavagai.learning.gmm) against scikit-learn and closed forms."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.special import logsumexp
from scipy.stats import multivariate_normal
from sklearn.mixture import GaussianMixture

from gavagai.learning.gmm import (
    GaussianMixtureParams,
    cholesky_jitter,
    fit_gmm,
    initial_params,
)


def _blobs(seed: int, n: int = 150, d: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    centres = rng.normal(0.0, 3.0, (3, d))
    parts = []
    for c in centres:
        a = rng.normal(size=(d, d))
        parts.append(c + rng.normal(size=(n // 3, d)) @ (0.3 * a + 0.5 * np.eye(d)))
    return np.vstack(parts)


def _mixture_loglik(z: np.ndarray, p: GaussianMixtureParams) -> float:
    comps = [
        np.log(w) + multivariate_normal(m, c).logpdf(z)
        for w, m, c in zip(p.weights, p.means, p.covariances, strict=True)
    ]
    return float(np.mean(logsumexp(np.stack(comps, axis=1), axis=1)))


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("init", ["axis", "kmeans++"])
def test_em_matches_sklearn_from_same_start(seed: int, init: str) -> None:
    z = _blobs(seed)
    reg = 1e-6
    start = initial_params(z, 3, init=init, reg=reg, random_state=seed)
    n_iter = 8
    ours = fit_gmm(z, 3, n_iter=n_iter, tol=0.0, reg=reg, init=start)
    sk = GaussianMixture(
        3,
        covariance_type="full",
        reg_covar=reg,
        max_iter=n_iter,
        tol=0.0,
        weights_init=start.weights,
        means_init=start.means,
        precisions_init=np.linalg.inv(start.covariances),
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # sklearn: "did not converge" with tol=0
        sk.fit(z)
    assert ours.n_iter == n_iter == sk.n_iter_
    np.testing.assert_allclose(ours.weights, sk.weights_, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(ours.means, sk.means_, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(ours.covariances, sk.covariances_, rtol=1e-8, atol=1e-10)
    assert ours.log_likelihood == pytest.approx(sk.lower_bound_, rel=1e-10)


def test_converged_fit_scores_like_sklearn() -> None:
    z = _blobs(5)
    ours = fit_gmm(z, 3, n_iter=500, tol=1e-12)
    sk = GaussianMixture(3, tol=1e-12, max_iter=500, random_state=0).fit(z)
    # Same well-separated optimum from different starts: same likelihood and means.
    assert _mixture_loglik(z, ours) == pytest.approx(sk.score(z), abs=1e-6)
    order = np.argsort(ours.means[:, 0])
    np.testing.assert_allclose(ours.means[order], sk.means_[np.argsort(sk.means_[:, 0])], atol=1e-5)


def test_reported_log_likelihood_is_that_of_the_parameters_it_started_from() -> None:
    z = _blobs(3)
    start = initial_params(z, 3)
    one = fit_gmm(z, 3, n_iter=1, tol=0.0, init=start)
    assert one.log_likelihood == pytest.approx(_mixture_loglik(z, start), rel=1e-12)


@pytest.mark.parametrize("seed", [0, 4])
def test_em_never_lowers_the_likelihood(seed: int) -> None:
    z = _blobs(seed)
    start = initial_params(z, 3, reg=0.0)
    lls = [
        fit_gmm(z, 3, n_iter=k, tol=0.0, reg=0.0, init=start).log_likelihood for k in range(1, 15)
    ]
    assert np.all(np.diff(lls) >= -1e-10)


def test_early_stop_uses_tol() -> None:
    z = _blobs(1)
    loose = fit_gmm(z, 3, n_iter=200, tol=1e-2)
    tight = fit_gmm(z, 3, n_iter=200, tol=1e-10)
    assert loose.n_iter < tight.n_iter <= 200


def test_cholesky_jitter_exact_on_spd_and_rescues_singular() -> None:
    rng = np.random.default_rng(0)
    a = rng.normal(size=(5, 5))
    spd = a @ a.T + 0.1 * np.eye(5)
    out = np.empty((5, 5))
    assert cholesky_jitter(spd, out) == 0.0
    np.testing.assert_allclose(out, np.linalg.cholesky(spd), rtol=1e-12)
    v = rng.normal(size=5)
    rank1 = np.outer(v, v) - 1e-14 * np.eye(5)  # indefinite by rounding
    jitter = cholesky_jitter(rank1, out)
    assert jitter > 0.0
    assert np.all(np.isfinite(out))
    np.testing.assert_allclose(out @ out.T, rank1 + jitter * np.eye(5), atol=1e-9)


def test_axis_init_slices_a_line_in_order() -> None:
    t = np.linspace(0.0, 1.0, 30)
    z = np.c_[t, 2.0 * t, -t]
    p = initial_params(z, 3, n_lloyd=0)
    order = np.argsort(p.means[:, 0])
    np.testing.assert_allclose(p.means[order, 0], [t[:10].mean(), t[10:20].mean(), t[20:].mean()])
    np.testing.assert_allclose(p.weights, [1 / 3] * 3)


def test_kmeanspp_init_depends_only_on_random_state() -> None:
    z = _blobs(2)
    a = initial_params(z, 3, init="kmeans++", random_state=7)
    b = initial_params(z, 3, init="kmeans++", random_state=7)
    np.testing.assert_array_equal(a.means, b.means)


@pytest.mark.parametrize("init", ["axis", "kmeans++"])
def test_degenerate_data_stays_finite(init: str) -> None:
    # Identical points, more components than points, and a rank-1 cloud.
    cases = [np.ones((10, 3)), np.arange(6.0).reshape(2, 3), np.outer(np.arange(20.0), [1, 2, 3])]
    for z in cases:
        p = fit_gmm(z, 5, reg=1e-6, min_mass=1e-3, init=init, random_state=0)
        for arr in (p.weights, p.means, p.covariances):
            assert np.all(np.isfinite(arr))
        assert p.weights.sum() == pytest.approx(1.0)
        assert np.all(np.linalg.eigvalsh(p.covariances) > 0)


def test_mass_floor_keeps_an_empty_component_at_the_data_gaussian() -> None:
    z = _blobs(0)
    far = GaussianMixtureParams(
        np.array([0.5, 0.5]),
        np.array([z.mean(0), z.mean(0) + 1e3]),
        np.stack([np.cov(z.T), np.eye(3)]),
        float("nan"),
        0,
    )
    p = fit_gmm(z, 2, n_iter=1, tol=0.0, reg=0.0, min_mass=1e-3, init=far)
    np.testing.assert_allclose(p.means[1], z.mean(0), atol=1e-9)
    np.testing.assert_allclose(p.covariances[1], np.cov(z.T, bias=True), atol=1e-9)
    assert p.weights[1] < 1e-5


def test_bad_input_raises_value_error() -> None:
    with pytest.raises(ValueError):
        fit_gmm(np.array([[np.nan, 1.0]]), 1)
    with pytest.raises(ValueError):
        fit_gmm(np.ones((4, 2)), 0)
    with pytest.raises(ValueError):
        fit_gmm(np.ones((4, 2)), 2, init="random")
    with pytest.raises(ValueError):
        fit_gmm(np.ones((4, 2)), 2, reg=-1.0)
