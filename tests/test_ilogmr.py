"""ILO-GMR (gavagai.ILOGMR): accuracy against ground truth, safety on sparse data, API."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.mixture import GaussianMixture
from sklearn.utils.estimator_checks import check_estimator
from threadpoolctl import threadpool_limits

from gavagai import ILOGMR
from gavagai.learning.gmr import gmr_predict


def _path_demos(seed: int, n_demos: int = 3, n: int = 100, const_jitter: float = 1e-9):
    """Demonstrations of one figure-eight path: nearly 1-D, crossing itself.

    Inputs are the 2-D hand position plus two context columns that are constant
    up to ``const_jitter`` (as an object position is within one group); outputs
    are the hand velocity. Returns the training demos and one held-out demo.
    """
    rng = np.random.default_rng(seed)
    xs, ys = [], []
    for _ in range(n_demos + 1):
        t = np.linspace(0.0, 2 * np.pi, n) + rng.normal(0.0, 0.01)
        r = 1.0 + 0.01 * rng.normal()
        p = np.c_[r * np.cos(t), 0.5 * r * np.sin(2 * t)] + rng.normal(0.0, 1e-3, (n, 2))
        ctx = np.array([0.3, -0.2]) + rng.normal(0.0, const_jitter, (n, 2))
        xs.append(np.c_[p, ctx])
        ys.append(np.c_[-r * np.sin(t), r * np.cos(2 * t)])
    return np.vstack(xs[:-1]), np.vstack(ys[:-1]), xs[-1], ys[-1]


# ------------------------------------------------------------------ accuracy


def test_smooth_1d_function() -> None:
    x = np.linspace(0.0, 2 * np.pi, 300)[:, None]
    model = ILOGMR(n_neighbors=20).fit(x, np.sin(x[:, 0]))
    xt = np.random.default_rng(0).uniform(0.0, 2 * np.pi, (200, 1))
    pred = model.predict(xt)
    assert pred.shape == (200,)
    assert np.abs(pred - np.sin(xt[:, 0])).max() < 5e-3


def test_smooth_2d_function() -> None:
    g = np.linspace(-2.0, 2.0, 45)
    x = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)

    def f(a):
        return np.c_[np.sin(a[:, 0]) * np.cos(a[:, 1]), a[:, 0] * a[:, 1] / 4]

    model = ILOGMR().fit(x, f(x))
    xt = np.random.default_rng(1).uniform(-1.8, 1.8, (300, 2))
    err = np.abs(model.predict(xt) - f(xt))
    assert np.sqrt(np.mean(err**2)) < 0.01
    assert err.max() < 0.05


@pytest.mark.parametrize("scaling", ["feature", "isotropic"])
def test_reproduces_a_linear_function(scaling: str) -> None:
    rng = np.random.default_rng(2)
    x = rng.uniform(-1.0, 1.0, (1000, 3)) * [1.0, 3.0, 0.5]
    a = rng.normal(size=(3, 2))
    b = np.array([0.5, -2.0])
    xt = rng.uniform(-0.9, 0.9, (200, 3))
    # The ridge is the only bias: the default one shrinks slopes by ~1e-3 (the
    # neighbours' mean is off by up to 0.44 here); a tiny one is near-exact.
    default = ILOGMR(scaling=scaling).fit(x, x @ a + b).predict(xt)
    assert np.abs(default - (xt @ a + b)).max() < 5e-3
    exact = ILOGMR(reg=1e-10, scaling=scaling).fit(x, x @ a + b).predict(xt)
    np.testing.assert_allclose(exact, xt @ a + b, atol=1e-6)


def test_sparse_path_beats_or_matches_sklearn_conditioning() -> None:
    x, y, xq, yq = _path_demos(seed=10)
    model = ILOGMR().fit(x, y)
    err = np.linalg.norm(model.predict(xq) - yq, axis=1)
    assert np.all(np.isfinite(err))
    # Independent reference: scikit-learn EM (k-means start) on each raw neighbourhood.
    with threadpool_limits(1):  # its k-means oversubscribes a shared machine
        ref = [_sklearn_error(model, x, y, xq[q], yq[q]) for q in range(0, len(xq), 5)]
    assert np.percentile(err, 95) < 0.05
    assert err.max() < 0.1
    assert np.median(err[::5]) <= 1.5 * np.median(ref)


def _sklearn_error(model, x, y, xq_row, yq_row) -> float:
    _, idx = model.tree_.query((xq_row - model.x_mean_) / model.x_scale_, k=30)
    gm = GaussianMixture(3, random_state=0).fit(np.c_[x[idx], y[idx]])
    yq_ref = gmr_predict(gm.weights_, gm.means_, gm.covariances_, xq_row[None])[0]
    return float(np.linalg.norm(yq_ref - yq_row))


# ------------------------------------------------------------------ safety


@pytest.mark.parametrize("seed", [0, 1])
def test_sparse_collinear_neighbourhood_is_finite_and_bounded(seed: int) -> None:
    rng = np.random.default_rng(seed)
    # Three demos of an exactly straight path, two of them identical, 15 points each.
    t = np.linspace(0.0, 1.0, 15)
    line = np.c_[t, 0.5 * t]
    x = np.vstack([line, line, line + 1e-6 * rng.normal(size=line.shape)])
    y = np.tile(np.c_[np.ones(15), 0.5 + 0.1 * t], (3, 1))
    queries = np.vstack(
        [
            line + 0.05 * rng.normal(size=line.shape),  # near the path
            rng.uniform(-5.0, 5.0, (20, 2)),  # far from it
        ]
    )
    for clip in (0.5, None):
        model = ILOGMR(n_neighbors=30, n_components=3, clip=clip).fit(x, y)
        pred = model.predict(queries)
        assert np.all(np.isfinite(pred))
        near = pred[: len(line)]
        assert np.all(np.abs(near - y.mean(0)) <= 2.0 * (np.ptp(y, axis=0) + 1e-9) + 1e-9)
    lo, hi = y.min(0), y.max(0)
    pred = ILOGMR(clip=0.5).fit(x, y).predict(queries)
    assert np.all(pred >= lo - 0.5 * (hi - lo) - 1e-12)
    assert np.all(pred <= hi + 0.5 * (hi - lo) + 1e-12)


def test_jittered_constant_columns_do_not_steer_the_answer() -> None:
    a = _path_demos(seed=11, const_jitter=1e-9)
    b = _path_demos(seed=11, const_jitter=0.0)
    pa = ILOGMR().fit(a[0], a[1]).predict(a[2])
    pb = ILOGMR().fit(b[0], b[1]).predict(b[2])
    # Scaled to unit variance, the jitter would pick the neighbours (errors near 1);
    # floored, it moves answers by well under the model's own error (p95 ~0.03).
    np.testing.assert_allclose(pa, pb, atol=5e-3)


def test_more_neighbours_or_components_than_data_supports() -> None:
    x = np.array([[0.0], [1.0], [2.0], [3.0], [4.0]])
    y = 2.0 * x[:, 0] + 1.0
    model = ILOGMR(n_neighbors=30, n_components=10).fit(x, y)
    assert model.n_neighbors_ == 5
    assert model.n_components_ == 2  # 5 points // 2 joint dimensions
    pred = model.predict(np.array([[0.5], [2.5], [3.9]]))
    np.testing.assert_allclose(pred, [2.0, 6.0, 8.8], atol=1e-2)


def test_single_stored_point_returns_its_output() -> None:
    model = ILOGMR().fit(np.array([[1.0, 2.0]]), np.array([[3.0, -4.0]]))
    np.testing.assert_allclose(model.predict(np.array([[0.0, 0.0], [5.0, 1.0]])), [[3, -4]] * 2)


# ------------------------------------------------------------------ determinism


@pytest.mark.parametrize("init", ["axis", "kmeans++"])
def test_deterministic_and_single_equals_batched(init: str) -> None:
    x, y, xq, _ = _path_demos(seed=12)
    a = ILOGMR(init=init, random_state=3).fit(x, y)
    b = clone(a).fit(x, y)
    batched = a.predict(xq)
    np.testing.assert_array_equal(batched, b.predict(xq))
    singles = np.vstack([a.predict(xq[i : i + 1]) for i in range(0, len(xq), 7)])
    np.testing.assert_array_equal(singles, batched[::7])
    # Order-independence: a query's answer does not depend on what came before.
    np.testing.assert_array_equal(a.predict(xq[::-1])[::-1], batched)


def test_partial_fit_equals_fit_on_all_data() -> None:
    x, y, xq, _ = _path_demos(seed=13)
    whole = ILOGMR().fit(x, y).predict(xq)
    inc = ILOGMR().fit(x[:100], y[:100]).partial_fit(x[100:200], y[100:200])
    inc.partial_fit(x[200:], y[200:])
    assert inc.n_samples_fit_ == len(x)
    np.testing.assert_array_equal(inc.predict(xq), whole)


# ------------------------------------------------------------------ API


def test_params_roundtrip_and_clone() -> None:
    model = ILOGMR(n_neighbors=12, reg=1e-4, init="kmeans++", random_state=5)
    params = model.get_params()
    assert params["n_neighbors"] == 12 and params["random_state"] == 5
    model.set_params(n_components=2, clip=None)
    assert model.n_components == 2 and model.clip is None
    copy = clone(model)
    assert copy.get_params() == model.get_params()
    assert not hasattr(copy, "tree_")


def test_errors() -> None:
    with pytest.raises(NotFittedError):
        ILOGMR().predict(np.zeros((1, 2)))
    model = ILOGMR().fit(np.random.default_rng(0).normal(size=(20, 2)), np.zeros((20, 2)))
    with pytest.raises(ValueError):
        model.predict(np.zeros((1, 3)))
    with pytest.raises(ValueError):
        model.predict(np.array([[np.nan, 0.0]]))
    with pytest.raises(ValueError):
        model.partial_fit(np.zeros((2, 2)), np.zeros((2, 3)))
    with pytest.raises(ValueError):
        ILOGMR(init="random").fit(np.zeros((3, 1)), np.zeros(3))
    with pytest.raises(ValueError):
        ILOGMR(n_neighbors=0).fit(np.zeros((3, 1)), np.zeros(3))


def test_sklearn_check_estimator() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        results = check_estimator(ILOGMR(), on_fail=None)
    failed = [r["check_name"] for r in results if r["status"] == "failed"]
    assert len(results) > 30
    assert failed == []
