"""Expectation-maximisation for a full-covariance Gaussian mixture on plain arrays.

ILO-GMR (Cederborg & Oudeyer 2013, appendix VI-C) fits a small mixture to the
few dozen points around every query, at the rate of the control loop. The cost of
such a fit in numpy is call overhead, not arithmetic (about 100 kflop a query;
see ``shared/notes/reference.md``), so the EM here is a set of numba kernels that
work on one ``(n, d)`` array with explicit loops. :func:`fit_gmm` is the plain
array entry point; :mod:`gavagai.learning.ilogmr` calls the kernels directly.

Numerical choices, each for the sparse, nearly collinear neighbourhoods that a
handful of demonstrations of a path give:

- Log-domain responsibilities (log-sum-exp): a point far from every component
  would otherwise give 0 / 0.
- Cholesky with a jitter fallback: a covariance that rounding made indefinite
  still factorises, with the smallest jitter that works.
- A ridge on the covariance diagonal (``reg``): bounds the density of a
  component that collapses onto a line or a point, so EM cannot run to a
  singular maximum.
- A floor on component mass (``min_mass`` pseudo-points drawn from the whole
  data's Gaussian): an emptied component stays a well-defined copy of the data's
  Gaussian with a tiny weight, instead of a 0 / 0 mean.
- Deterministic initialisation: ``"axis"`` cuts the data into equal-count
  slices along its principal axis (a neighbourhood of a path is a tube, and its
  slices are the pieces of a piecewise-linear model); ``"kmeans++"`` seeds from
  caller-given uniforms, so the answer never depends on hidden global state.
  Either is refined by a few k-means rounds, as scikit-learn's k-means start
  is: slices can cut across both branches where a path crosses itself. The
  effect measured in ILO-GMR is small (4-D smooth test RMSE 0.045 -> 0.043 with
  ``"axis"``; sparse figure-eight errors unchanged).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

LOG_2PI = float(np.log(2.0 * np.pi))
INITS = ("axis", "kmeans++")
_INIT_CODES = {"axis": 0, "kmeans++": 1}


@dataclass(frozen=True)
class GaussianMixtureParams:
    """A fitted mixture: ``weights`` (K,), ``means`` (K, d), ``covariances`` (K, d, d).

    ``log_likelihood`` is the mean log-density of the training points under the
    mixture before the last M-step (the quantity EM's stopping rule watches, and
    the one scikit-learn reports as ``lower_bound_``); ``n_iter`` counts
    E/M rounds run.
    """

    weights: np.ndarray
    means: np.ndarray
    covariances: np.ndarray
    log_likelihood: float
    n_iter: int


# --------------------------------------------------------------------------- kernels


@numba.njit(cache=True)
def cholesky_jitter(a, out):
    """Lower Cholesky factor of ``a`` into ``out``; returns the diagonal jitter added.

    Tries no jitter first, then 1e-10 of the mean diagonal, growing 100x a try,
    so a well-conditioned matrix is factorised exactly and an indefinite one
    (rounding on a rank-deficient covariance) with the least damage.
    """
    d = a.shape[0]
    scale = 0.0
    for j in range(d):
        scale += abs(a[j, j])
    scale = scale / d if scale > 0.0 else 1.0
    jitter = 0.0
    for _attempt in range(12):
        ok = True
        for j in range(d):
            s = a[j, j] + jitter
            for k in range(j):
                s -= out[j, k] * out[j, k]
            if not s > 0.0:  # also catches NaN
                ok = False
                break
            ljj = np.sqrt(s)
            out[j, j] = ljj
            for i in range(j + 1, d):
                t = a[i, j]
                for k in range(j):
                    t -= out[i, k] * out[j, k]
                out[i, j] = t / ljj
        if ok:
            for i in range(d):
                for j in range(i + 1, d):
                    out[i, j] = 0.0
            return jitter
        jitter = scale * 1e-10 if jitter == 0.0 else jitter * 100.0
    # Unreachable for finite input: fall back to the diagonal alone.
    for i in range(d):
        for j in range(d):
            out[i, j] = 0.0
        out[i, i] = np.sqrt(abs(a[i, i]) + scale)
    return scale


@numba.njit(cache=True)
def forward_solve(l, b, out):
    """Solve ``l @ out = b`` for lower-triangular ``l``; returns ``|out|^2``."""
    d = l.shape[0]
    sq = 0.0
    for i in range(d):
        t = b[i]
        for k in range(i):
            t -= l[i, k] * out[k]
        t /= l[i, i]
        out[i] = t
        sq += t * t
    return sq


@numba.njit(cache=True)
def backward_solve_t(l, b, out):
    """Solve ``l.T @ out = b`` for lower-triangular ``l``."""
    d = l.shape[0]
    for i in range(d - 1, -1, -1):
        t = b[i]
        for k in range(i + 1, d):
            t -= l[k, i] * out[k]
        out[i] = t / l[i, i]


@numba.njit(cache=True)
def data_moments(z, mean0, cov0):
    """Mean and biased covariance of ``z`` (n, d): the mass floor's prior."""
    n, d = z.shape
    for j in range(d):
        s = 0.0
        for i in range(n):
            s += z[i, j]
        mean0[j] = s / n
    for a in range(d):
        for b in range(a + 1):
            s = 0.0
            for i in range(n):
                s += (z[i, a] - mean0[a]) * (z[i, b] - mean0[b])
            cov0[a, b] = s / n
            cov0[b, a] = s / n


@numba.njit(cache=True)
def m_step(z, resp, ridge, min_mass, mean0, cov0, weights, means, covs):
    """Weighted means and covariances from responsibilities ``resp`` (n, K).

    ``min_mass`` pseudo-points distributed as N(mean0, cov0) join every
    component, which is the floor on component mass (MAP under a weak
    data-centred prior); ``ridge`` (d,) is added to each diagonal.
    """
    n, d = z.shape
    n_comp = resp.shape[1]
    total = n + n_comp * min_mass
    for k in range(n_comp):
        nk = min_mass
        for i in range(n):
            nk += resp[i, k]
        empty = nk <= 1e-12 * n
        weights[k] = max(nk, 1e-12 * n) / total
        for j in range(d):
            if empty:
                means[k, j] = mean0[j]
            else:
                s = min_mass * mean0[j]
                for i in range(n):
                    s += resp[i, k] * z[i, j]
                means[k, j] = s / nk
        for a in range(d):
            for b in range(a + 1):
                if empty:
                    c = cov0[a, b]
                else:
                    da = mean0[a] - means[k, a]
                    db = mean0[b] - means[k, b]
                    s = min_mass * (cov0[a, b] + da * db)
                    for i in range(n):
                        s += resp[i, k] * (z[i, a] - means[k, a]) * (z[i, b] - means[k, b])
                    c = s / nk
                covs[k, a, b] = c
                covs[k, b, a] = c
            covs[k, a, a] += ridge[a]
    wsum = 0.0
    for k in range(n_comp):
        wsum += weights[k]
    for k in range(n_comp):
        weights[k] /= wsum


@numba.njit(cache=True)
def e_step(z, weights, means, covs, resp, chol, diff, sol):
    """Responsibilities (in place) and the mean log-likelihood of ``z``.

    Works in the log domain and normalises with log-sum-exp, so that points far
    from every component keep finite, correctly ranked responsibilities.
    """
    n, d = z.shape
    n_comp = weights.shape[0]
    for k in range(n_comp):
        cholesky_jitter(covs[k], chol)
        logdet_half = 0.0
        for j in range(d):
            logdet_half += np.log(chol[j, j])
        const = np.log(weights[k]) - logdet_half - 0.5 * d * LOG_2PI
        for i in range(n):
            for j in range(d):
                diff[j] = z[i, j] - means[k, j]
            maha = forward_solve(chol, diff, sol)
            resp[i, k] = const - 0.5 * maha
    total = 0.0
    for i in range(n):
        m = resp[i, 0]
        for k in range(1, n_comp):
            if resp[i, k] > m:
                m = resp[i, k]
        s = 0.0
        for k in range(n_comp):
            s += np.exp(resp[i, k] - m)
        lse = m + np.log(s)
        total += lse
        for k in range(n_comp):
            resp[i, k] = np.exp(resp[i, k] - lse)
    return total / n


@numba.njit(cache=True)
def init_resp(z, n_comp, init_code, uniforms, mean0, cov0, resp, n_lloyd):
    """Hard initial responsibilities (n, K), deterministic given ``uniforms``.

    ``init_code`` 0: equal-count slices along the principal axis (power
    iteration started from the widest coordinate, so no randomness is needed).
    1: k-means++ centres drawn with ``uniforms`` (K,), then nearest-centre labels.
    Either is then refined by up to ``n_lloyd`` k-means rounds.
    """
    n = z.shape[0]
    for i in range(n):
        for k in range(n_comp):
            resp[i, k] = 0.0
    if n_comp == 1:
        for i in range(n):
            resp[i, 0] = 1.0
        return
    if init_code == 0:
        _principal_slices(z, n_comp, mean0, cov0, resp)
    else:
        _kmeanspp_labels(z, n_comp, uniforms, resp)
    _lloyd(z, resp, n_lloyd)


@numba.njit(cache=True)
def _principal_slices(z, n_comp, mean0, cov0, resp):
    """Equal-count slices of ``z`` along the principal axis of ``cov0``."""
    n, d = z.shape
    jmax = 0
    for j in range(d):
        if cov0[j, j] > cov0[jmax, jmax]:
            jmax = j
    v = np.empty(d)
    w = np.empty(d)
    for j in range(d):
        v[j] = cov0[j, jmax]
    for _it in range(50):
        norm = 0.0
        for a in range(d):
            s = 0.0
            for b in range(d):
                s += cov0[a, b] * v[b]
            w[a] = s
            norm += s * s
        norm = np.sqrt(norm)
        if norm <= 0.0:
            break
        for a in range(d):
            v[a] = w[a] / norm
    proj = np.empty(n)
    for i in range(n):
        s = 0.0
        for j in range(d):
            s += (z[i, j] - mean0[j]) * v[j]
        proj[i] = s
    order = np.argsort(proj, kind="mergesort")
    for r in range(n):
        k = (r * n_comp) // n
        resp[order[r], k] = 1.0


@numba.njit(cache=True)
def _kmeanspp_labels(z, n_comp, uniforms, resp):
    """k-means++ centres drawn with ``uniforms``, then nearest-centre labels."""
    n, d = z.shape
    centres = np.empty(n_comp, dtype=np.int64)
    centres[0] = min(int(uniforms[0] * n), n - 1)
    d2 = np.empty(n)
    for i in range(n):
        s = 0.0
        for j in range(d):
            t = z[i, j] - z[centres[0], j]
            s += t * t
        d2[i] = s
    for c in range(1, n_comp):
        total = 0.0
        for i in range(n):
            total += d2[i]
        pick = n - 1
        if total > 0.0:
            target = uniforms[c] * total
            acc = 0.0
            for i in range(n):
                acc += d2[i]
                if acc >= target and d2[i] > 0.0:
                    pick = i
                    break
        else:
            pick = c % n
        centres[c] = pick
        for i in range(n):
            s = 0.0
            for j in range(d):
                t = z[i, j] - z[pick, j]
                s += t * t
            if s < d2[i]:
                d2[i] = s
    for i in range(n):
        best = 0
        best_d = np.inf
        for c in range(n_comp):
            s = 0.0
            for j in range(d):
                t = z[i, j] - z[centres[c], j]
                s += t * t
            if s < best_d:
                best_d = s
                best = c
        resp[i, best] = 1.0


@numba.njit(cache=True)
def _lloyd(z, resp, n_lloyd):
    """Refine hard labels (one-hot ``resp``) by up to ``n_lloyd`` k-means rounds.

    Slices along one axis can cut across the branches where two paths cross
    (an X in the joint space); a few Lloyd rounds regroup the points by
    proximity, as scikit-learn's k-means start does, before EM begins.
    """
    n, d = z.shape
    n_comp = resp.shape[1]
    centres = np.zeros((n_comp, d))
    counts = np.zeros(n_comp)
    labels = np.empty(n, dtype=np.int64)
    for i in range(n):
        for k in range(n_comp):
            if resp[i, k] > 0.5:
                labels[i] = k
    for _it in range(n_lloyd):
        centres[:] = 0.0
        counts[:] = 0.0
        for i in range(n):
            counts[labels[i]] += 1.0
            for j in range(d):
                centres[labels[i], j] += z[i, j]
        changed = False
        for i in range(n):
            best = labels[i]
            best_d = np.inf
            for k in range(n_comp):
                if counts[k] == 0.0:
                    continue  # an emptied cluster stays empty
                s = 0.0
                for j in range(d):
                    t = z[i, j] - centres[k, j] / counts[k]
                    s += t * t
                if s < best_d:
                    best_d = s
                    best = k
            if best != labels[i]:
                labels[i] = best
                changed = True
        if not changed:
            break
    for i in range(n):
        for k in range(n_comp):
            resp[i, k] = 0.0
        resp[i, labels[i]] = 1.0


@numba.njit(cache=True)
def em(z, n_iter, tol, ridge, min_mass, weights, means, covs, resp, work_chol, work_a, work_b):
    """Run up to ``n_iter`` E/M rounds from the parameters given (in place).

    Stops when the mean log-likelihood changes by less than ``tol`` (``tol`` <= 0
    runs every round). Returns ``(mean log-likelihood, rounds run)``.
    """
    d = z.shape[1]
    mean0 = np.empty(d)
    cov0 = np.empty((d, d))
    data_moments(z, mean0, cov0)
    prev = -np.inf
    ll = -np.inf
    rounds = 0
    while rounds < n_iter:
        ll = e_step(z, weights, means, covs, resp, work_chol, work_a, work_b)
        m_step(z, resp, ridge, min_mass, mean0, cov0, weights, means, covs)
        rounds += 1
        if tol > 0.0 and abs(ll - prev) < tol:
            break
        prev = ll
    return ll, rounds


# --------------------------------------------------------------------------- public


def _as_ridge(reg: float | np.ndarray, d: int) -> np.ndarray:
    ridge = np.broadcast_to(np.asarray(reg, dtype=float), (d,)).copy()
    if not np.all(np.isfinite(ridge)) or np.any(ridge < 0):
        raise ValueError(f"reg: must be finite and >= 0, got {reg!r}")
    return ridge


def initial_params(
    z: np.ndarray,
    n_components: int,
    *,
    init: str = "axis",
    reg: float | np.ndarray = 1e-6,
    min_mass: float = 0.0,
    n_lloyd: int = 10,
    random_state: int | np.random.Generator | None = None,
) -> GaussianMixtureParams:
    """Mixture parameters from the hard initial split (one M-step of it).

    Exposed so that another EM (e.g. scikit-learn's) can be started from exactly
    the same point in tests.
    """
    z = _check_data(z)
    n, d = z.shape
    code = _init_code(init)
    uniforms = np.random.default_rng(random_state).random(n_components)
    mean0 = np.empty(d)
    cov0 = np.empty((d, d))
    data_moments(z, mean0, cov0)
    resp = np.empty((n, n_components))
    init_resp(z, n_components, code, uniforms, mean0, cov0, resp, int(n_lloyd))
    w = np.empty(n_components)
    mu = np.empty((n_components, d))
    cov = np.empty((n_components, d, d))
    m_step(z, resp, _as_ridge(reg, d), float(min_mass), mean0, cov0, w, mu, cov)
    return GaussianMixtureParams(w, mu, cov, float("nan"), 0)


def fit_gmm(
    z: np.ndarray,
    n_components: int,
    *,
    n_iter: int = 100,
    tol: float = 1e-6,
    reg: float | np.ndarray = 1e-6,
    min_mass: float = 0.0,
    init: str | GaussianMixtureParams = "axis",
    n_lloyd: int = 10,
    random_state: int | np.random.Generator | None = None,
) -> GaussianMixtureParams:
    """Fit a full-covariance Gaussian mixture to ``z`` (n, d) by EM.

    Parameters
    ----------
    z
        Data, one row a point. Scale it first: ``reg`` is in its units.
    n_components
        Number of Gaussians K.
    n_iter, tol
        At most ``n_iter`` E/M rounds; stop early when the mean log-likelihood
        moves by less than ``tol`` (``tol=0`` always runs ``n_iter``).
    reg
        Ridge added to every covariance diagonal (scalar or (d,)), as
        scikit-learn's ``reg_covar``: keeps degenerate components invertible.
    min_mass
        Pseudo-points from the data's own Gaussian added to each component, the
        floor on component mass (0 gives textbook EM).
    init
        ``"axis"``, ``"kmeans++"`` (uses ``random_state``) or starting parameters.
    n_lloyd
        k-means rounds that refine a hard initial split (0: none).
    random_state
        Seed for ``"kmeans++"``.

    Returns
    -------
    GaussianMixtureParams
    """
    z = _check_data(z)
    n, d = z.shape
    if isinstance(n_components, bool) or int(n_components) != n_components or n_components < 1:
        raise ValueError(f"n_components: must be a positive integer, got {n_components!r}")
    if isinstance(init, GaussianMixtureParams):
        w = np.array(init.weights, dtype=float)
        mu = np.array(init.means, dtype=float)
        cov = np.array(init.covariances, dtype=float)
        if w.shape != (n_components,) or mu.shape != (n_components, d):
            raise ValueError("init: starting parameters do not match (K, d)")
    else:
        p = initial_params(
            z,
            n_components,
            init=init,
            reg=reg,
            min_mass=min_mass,
            n_lloyd=n_lloyd,
            random_state=random_state,
        )
        w, mu, cov = p.weights.copy(), p.means.copy(), p.covariances.copy()
    resp = np.empty((n, n_components))
    ll, it = em(
        z,
        int(n_iter),
        float(tol),
        _as_ridge(reg, d),
        float(min_mass),
        w,
        mu,
        cov,
        resp,
        np.empty((d, d)),
        np.empty(d),
        np.empty(d),
    )
    return GaussianMixtureParams(w, mu, cov, float(ll), int(it))


def _init_code(init: str) -> int:
    if init not in _INIT_CODES:
        raise ValueError(f"init: must be one of {INITS}, got {init!r}")
    return _INIT_CODES[init]


def _check_data(z: np.ndarray) -> np.ndarray:
    z = np.ascontiguousarray(z, dtype=float)
    if z.ndim != 2 or z.shape[0] < 1 or z.shape[1] < 1:
        raise ValueError(f"z: must be a non-empty 2-D array, got shape {z.shape}")
    if not np.all(np.isfinite(z)):
        raise ValueError("z: contains NaN or infinity")
    return z
