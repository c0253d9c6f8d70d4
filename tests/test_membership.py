"""Tests of the numba kernels of Algorithm 1 (gavagai.learning._membership)."""

from __future__ import annotations

import numpy as np

from gavagai.learning._membership import (
    LOG_XI_DIRECT,
    joint_membership,
    log_factor,
    split_log_xi,
)


def _memberships(rng, groups, n):
    m = rng.uniform(1e-4, 1.0, (groups, n)) ** 3
    return m / m.sum(axis=0, keepdims=True)


def test_joint_membership_is_the_max_over_groups_of_products():
    rng = np.random.default_rng(0)
    m = _memberships(rng, 7, 37)
    want = np.max(m[:, :, None] * m[:, None, :], axis=0)
    np.fill_diagonal(want, 0.0)
    np.testing.assert_array_equal(joint_membership(m), want)


def test_log_factor_matches_logaddexp_including_huge_push_strengths():
    rng = np.random.default_rng(1)
    n = 45  # not a multiple of the block length
    m = _memberships(rng, 6, n)
    log_m = np.log(m)
    log_1m = np.log1p(-np.minimum(m, 1.0 - 1e-16))
    log_xi = rng.uniform(-1.0, 8.0, (n, n))
    huge = rng.random((n, n)) < 0.05
    log_xi[huge] = rng.uniform(LOG_XI_DIRECT, 1e6, huge.sum())  # near-identical pairs
    args = split_log_xi(log_xi)
    assert len(args[2]) > 0  # the log-space path is exercised
    terms = np.logaddexp(log_1m[:, None, :], log_m[:, None, :] + log_xi[None, :, :])
    terms[:, np.eye(n, dtype=bool)] = 0.0
    want = terms.sum(axis=2)
    np.testing.assert_allclose(log_factor(m, log_m, log_1m, *args), want, rtol=1e-12, atol=1e-10)
