"""Gaussian mixture regression: E[y | x] of a joint mixture over [x, y].

Eq. 2-4 of appendix VI-C of Cederborg & Oudeyer (2013): each component gives the
Gaussian conditional mean ``mu_y + S_yx S_xx^-1 (x - mu_x)`` (eq. 2), and the
components are mixed with ``h_i(x)``, their posterior given x alone (eq. 3-4).
The input block is the first ``n_inputs`` coordinates of the joint space.

Numerical choices: ``h_i`` is computed in the log domain and normalised with
log-sum-exp (a query far from every component would underflow every density
to 0 and give 0 / 0); ``S_xx`` is factorised by Cholesky with a jitter
fallback and never inverted explicitly (two triangular solves are exact where
an inverse loses digits on a nearly singular block).
"""

from __future__ import annotations

import numba
import numpy as np

from gavagai.learning.gmm import backward_solve_t, cholesky_jitter, forward_solve


@numba.njit(cache=True)
def condition_one(weights, means, covs, xq, n_inputs, out, log_h, y_comp, chol, diff, sol, sol2):  # noqa: PLR0913
    """E[y | x = xq] of one mixture into ``out`` (dy,); ``log_h`` gets log h_i(xq).

    The work arrays are passed in so that a caller looping over many queries
    allocates nothing per query.
    """
    n_comp = weights.shape[0]
    d = means.shape[1]
    dx = n_inputs
    dy = d - dx
    for k in range(n_comp):
        sxx = covs[k, :dx, :dx]
        cholesky_jitter(sxx, chol)
        half_logdet = 0.0
        for j in range(dx):
            half_logdet += np.log(chol[j, j])
            diff[j] = xq[j] - means[k, j]
        maha = forward_solve(chol, diff, sol)
        log_h[k] = np.log(weights[k]) - half_logdet - 0.5 * maha
        backward_solve_t(chol, sol, sol2)  # sol2 = S_xx^-1 (xq - mu_x)
        for a in range(dy):
            s = means[k, dx + a]
            for b in range(dx):
                s += covs[k, dx + a, b] * sol2[b]
            y_comp[k, a] = s
    m = log_h[0]
    for k in range(1, n_comp):
        if log_h[k] > m:
            m = log_h[k]
    total = 0.0
    for k in range(n_comp):
        total += np.exp(log_h[k] - m)
    lse = m + np.log(total)
    for a in range(dy):
        out[a] = 0.0
    for k in range(n_comp):
        log_h[k] -= lse
        h = np.exp(log_h[k])
        for a in range(dy):
            out[a] += h * y_comp[k, a]


@numba.njit(cache=True)
def _condition_many(weights, means, covs, x, out, log_h_out):
    n, dx = x.shape
    n_comp = weights.shape[0]
    dy = means.shape[1] - dx
    y_comp = np.empty((n_comp, dy))
    chol = np.empty((dx, dx))
    diff = np.empty(dx)
    sol = np.empty(dx)
    sol2 = np.empty(dx)
    for i in range(n):
        condition_one(
            weights, means, covs, x[i], dx, out[i], log_h_out[i], y_comp, chol, diff, sol, sol2
        )


def gmr_predict(
    weights: np.ndarray,
    means: np.ndarray,
    covariances: np.ndarray,
    x: np.ndarray,
    *,
    return_log_h: bool = False,
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Conditional expectation E[y | x] under a joint Gaussian mixture.

    Parameters
    ----------
    weights, means, covariances
        The mixture over [x, y]: (K,), (K, d), (K, d, d).
    x
        Queries (n, dx) with dx < d; the inputs are the first dx coordinates.
    return_log_h
        Also return log h_i(x) (n, K), the components' posterior given x.

    Returns
    -------
    y : (n, d - dx), and log_h when asked for.
    """
    w = np.ascontiguousarray(weights, dtype=float)
    mu = np.ascontiguousarray(means, dtype=float)
    cov = np.ascontiguousarray(covariances, dtype=float)
    x = np.ascontiguousarray(x, dtype=float)
    if x.ndim == 1:
        x = x[None, :]
    if mu.ndim != 2 or w.shape != (mu.shape[0],) or cov.shape != (*mu.shape, mu.shape[1]):
        raise ValueError("means: weights (K,), means (K, d), covariances (K, d, d) needed")
    if x.ndim != 2 or not 0 < x.shape[1] < mu.shape[1]:
        raise ValueError(f"x: must be (n, dx) with 0 < dx < {mu.shape[1]}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(cov)) and np.all(w > 0)):
        raise ValueError("x: queries and covariances must be finite, weights > 0")
    out = np.empty((x.shape[0], mu.shape[1] - x.shape[1]))
    log_h = np.empty((x.shape[0], w.shape[0]))
    _condition_many(w, mu, cov, x, out, log_h)
    return (out, log_h) if return_log_h else out
