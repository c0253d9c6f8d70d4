"""Per-query cost and sparse-data accuracy of ILO-GMR against scikit-learn and gmr.

Setting of ``shared/notes/reference.md``: one query takes its 30 nearest of 5,000
6-D points (4 inputs + 2 outputs) and fits M = 3 Gaussians. Prints one JSON
object a line; ``python3 benchmarks/bench_ilogmr.py`` runs in well under a
minute on 2 cores. The baseline, measured in the same run on the same
neighbourhoods, is scikit-learn's ``GaussianMixture`` (its defaults: k-means
start, tol 1e-3, at most 100 rounds, reg_covar 1e-6) plus closed-form
conditioning in numpy. Everything runs with BLAS/OpenMP limited to one thread:
per-query fits are too small to gain from threads, and on a shared 2-core
machine scikit-learn's k-means start oversubscribes them (100 ms a fit instead of
3 ms, measured here).
"""

from __future__ import annotations

import json
import time
import warnings

import numpy as np
from gmr import GMM
from scipy.special import logsumexp
from sklearn.mixture import GaussianMixture
from threadpoolctl import threadpool_limits

from gavagai import ILOGMR

N_POINTS, DX, DY, N_NEIGHBORS, M = 5000, 4, 2, 30, 3


def emit(**fields) -> None:
    print(json.dumps({"bench": "ilogmr", **fields}), flush=True)


def target(x: np.ndarray) -> np.ndarray:
    return np.c_[np.sin(2 * x[:, 0]) + x[:, 1] ** 2, x[:, 2] * x[:, 3] - 0.5 * x[:, 0]]


def condition_numpy(w, mu, cov, x):
    """E[y | x] of a joint mixture, for one query x (dx,): the baseline's GMR."""
    dx = x.shape[0]
    log_h, y = [], []
    for k in range(len(w)):
        sxx = cov[k, :dx, :dx]
        diff = x - mu[k, :dx]
        sol = np.linalg.solve(sxx, diff)
        _, logdet = np.linalg.slogdet(sxx)
        log_h.append(np.log(w[k]) - 0.5 * logdet - 0.5 * diff @ sol)
        y.append(mu[k, dx:] + cov[k, dx:, :dx] @ sol)
    log_h = np.array(log_h)
    return np.exp(log_h - logsumexp(log_h)) @ np.array(y)


def sklearn_query(model: ILOGMR, xs_row: np.ndarray) -> np.ndarray:
    """Baseline on ILOGMR's own standardised data and tree: same neighbourhood."""
    _, idx = model.tree_.query(xs_row, k=N_NEIGHBORS)
    gm = GaussianMixture(M, covariance_type="full", random_state=0).fit(model._z[idx])
    return condition_numpy(gm.weights_, gm.means_, gm.covariances_, xs_row)


def median_time(fn, reps: int) -> float:
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def timings(rng: np.random.Generator) -> None:
    x = rng.uniform(-1.0, 1.0, (N_POINTS, DX))
    y = target(x) + rng.normal(0.0, 0.01, (N_POINTS, DY))
    xq = rng.uniform(-0.9, 0.9, (200, DX))
    model = ILOGMR(n_neighbors=N_NEIGHBORS, n_components=M).fit(x, y)
    common = dict(n_points=N_POINTS, dim=DX + DY, n_neighbors=N_NEIGHBORS, n_components=M)

    t0 = time.perf_counter()
    model.predict(xq[:1])  # numba: compile, or load from its on-disk cache
    emit(case="ours_first_call", seconds=round(time.perf_counter() - t0, 3), **common)

    single = [median_time(lambda i=i: model.predict(xq[i : i + 1]), 3) for i in range(200)]
    ours_single = float(np.median(single))
    ours_single_mean = float(np.mean(single))
    ours_batch = median_time(lambda: model.predict(xq), 5) / len(xq)
    xs = (xq - model.x_mean_) / model.x_scale_
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        base = [median_time(lambda i=i: sklearn_query(model, xs[i]), 1) for i in range(60)]
        gmr_times = []
        for i in range(20):
            _, idx = model.tree_.query(xs[i], k=N_NEIGHBORS)
            t0 = time.perf_counter()
            g = GMM(n_components=M, random_state=0).from_samples(model._z[idx])
            g.predict(np.arange(DX), xs[i : i + 1])
            gmr_times.append(time.perf_counter() - t0)
    baseline = float(np.median(base))

    # Same answers? Ours vs the baseline on the queries both ran, in output units.
    ours_y = model.predict(xq[:60])
    base_y = np.array([sklearn_query(model, xs[i]) for i in range(60)])
    base_y = base_y * model.y_scale_ + model.y_mean_
    truth = target(xq[:60])

    emit(
        case="ours_single",
        median_ms_per_query=round(ours_single * 1e3, 4),
        mean_ms_per_query=round(ours_single_mean * 1e3, 4),
        **common,
    )
    emit(
        case="ours_batched",
        n_queries=len(xq),
        median_ms_per_query=round(ours_batch * 1e3, 4),
        note="median over 5 runs of (batch time / 200): a mean over queries",
        **common,
    )
    emit(case="sklearn_gmm_baseline", median_ms_per_query=round(baseline * 1e3, 4), **common)
    emit(case="gmr_from_samples", median_ms_per_query=round(np.median(gmr_times) * 1e3, 4))
    emit(case="ratio_baseline_over_ours_single", ratio=round(baseline / ours_single, 1))
    emit(case="ratio_baseline_over_ours_batched", ratio=round(baseline / ours_batch, 1))
    emit(
        case="smooth_rmse",
        ours=round(float(np.sqrt(np.mean((ours_y - truth) ** 2))), 4),
        sklearn_baseline=round(float(np.sqrt(np.mean((base_y - truth) ** 2))), 4),
    )


def figure_eight(rng: np.random.Generator, n_demos: int = 3, n: int = 100):
    """Three demos of a self-crossing path, plus context columns constant to 1e-9."""
    xs, ys = [], []
    for _ in range(n_demos + 1):
        t = np.linspace(0.0, 2 * np.pi, n) + rng.normal(0.0, 0.01)
        r = 1.0 + 0.01 * rng.normal()
        p = np.c_[r * np.cos(t), 0.5 * r * np.sin(2 * t)] + rng.normal(0.0, 1e-3, (n, 2))
        ctx = np.array([0.3, -0.2]) + rng.normal(0.0, 1e-9, (n, 2))
        xs.append(np.c_[p, ctx])
        ys.append(np.c_[-r * np.sin(t), r * np.cos(2 * t)])
    return np.vstack(xs[:-1]), np.vstack(ys[:-1]), xs[-1], ys[-1]


def sparse_accuracy() -> None:
    """Errors on a held-out demo of a nearly 1-D path (3 demos), 3 seeds pooled.

    The same data (same seeds) in three units (x 1e-3, 1, 1e3): ours standardises, so its
    error should not move; the raw-unit baselines carry absolute ridges.
    """
    for unit in (1e-3, 1.0, 1e3):
        errs = {"ours": [], "sklearn_gmm_raw": [], "gmr_defaults_raw": []}
        for seed in range(3):
            x, y, xq, yq = figure_eight(np.random.default_rng(100 + seed))
            x, y, xq = x * unit, y * unit, xq * unit
            model = ILOGMR(n_neighbors=N_NEIGHBORS, n_components=M).fit(x, y)
            errs["ours"].append(np.linalg.norm(model.predict(xq) / unit - yq, axis=1))
            sk, gm = [], []
            with warnings.catch_warnings(), np.errstate(all="ignore"):
                warnings.simplefilter("ignore")
                for q in range(len(xq)):
                    _, idx = model.tree_.query((xq[q] - model.x_mean_) / model.x_scale_, k=30)
                    z = np.c_[x[idx], y[idx]]
                    g = GaussianMixture(M, random_state=0).fit(z)
                    sk.append(condition_numpy(g.weights_, g.means_, g.covariances_, xq[q]))
                    try:
                        pred = GMM(n_components=M, random_state=0).from_samples(z)
                        gm.append(pred.predict(np.arange(4), xq[q : q + 1])[0])
                    except (ValueError, np.linalg.LinAlgError):
                        gm.append(np.full(2, np.nan))
            errs["sklearn_gmm_raw"].append(np.linalg.norm(np.array(sk) / unit - yq, axis=1))
            errs["gmr_defaults_raw"].append(np.linalg.norm(np.array(gm) / unit - yq, axis=1))
        for name, e in errs.items():
            e = np.concatenate(e)
            bad = ~np.isfinite(e)
            e = np.where(bad, np.inf, e)
            emit(
                case="sparse_path_error",
                unit=unit,
                method=name,
                p95=round(float(np.percentile(e, 95)), 4),
                max=round(float(e.max()), 4) if not bad.any() else "inf",
                non_finite=int(bad.sum()),
                n=len(e),
            )


def main() -> None:
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    with threadpool_limits(1):
        timings(rng)
        sparse_accuracy()
    emit(case="total", seconds=round(time.perf_counter() - t0, 1))


if __name__ == "__main__":
    main()
