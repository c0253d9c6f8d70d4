"""Our DTW against librosa.sequence.dtw and against brute force over all paths."""

from __future__ import annotations

import itertools

import librosa
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gavagai.perception.dtw import dtw_distance, pairwise_dtw


def librosa_normalised(a: np.ndarray, b: np.ndarray) -> float:
    cost, path = librosa.sequence.dtw(
        X=np.atleast_2d(a.T), Y=np.atleast_2d(b.T), metric="euclidean"
    )
    return float(cost[-1, -1] / len(path))


def all_paths(n: int, m: int):
    """Every monotone path of steps (1,0), (0,1), (1,1) from (0,0) to (n-1,m-1)."""

    def extend(path):
        i, j = path[-1]
        if (i, j) == (n - 1, m - 1):
            yield path
            return
        for di, dj in ((1, 1), (0, 1), (1, 0)):
            if i + di < n and j + dj < m:
                yield from extend([*path, (i + di, j + dj)])

    yield from extend([(0, 0)])


def brute_force(a: np.ndarray, b: np.ndarray) -> float:
    """Cost of the cheapest path over its length, by enumeration (continuous data: no ties)."""
    best = min(
        all_paths(len(a), len(b)),
        key=lambda p: sum(np.linalg.norm(a[i] - b[j]) for i, j in p),
    )
    return sum(np.linalg.norm(a[i] - b[j]) for i, j in best) / len(best)


@pytest.mark.parametrize("seed", range(30))
def test_matches_librosa_on_random_sequences(seed):
    rng = np.random.default_rng(seed)
    d = int(rng.integers(1, 14))
    a = rng.standard_normal((int(rng.integers(1, 60)), d))
    b = rng.standard_normal((int(rng.integers(1, 60)), d))
    assert dtw_distance(a, b) == pytest.approx(librosa_normalised(a, b), rel=1e-12, abs=1e-15)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.integers(0, 2), min_size=1, max_size=12),
    st.lists(st.integers(0, 2), min_size=1, max_size=12),
)
def test_matches_librosa_path_length_when_costs_tie(xs, ys):
    # integer sequences have many equally cheap paths of different lengths: the
    # normalisation only agrees if we break ties as librosa does
    a = np.array(xs, float)[:, None]
    b = np.array(ys, float)[:, None]
    assert dtw_distance(a, b) == pytest.approx(librosa_normalised(a, b), rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("seed", range(6))
def test_matches_brute_force_over_all_paths(seed):
    rng = np.random.default_rng(100 + seed)
    a = rng.standard_normal((int(rng.integers(1, 5)), 2))
    b = rng.standard_normal((int(rng.integers(1, 5)), 2))
    assert dtw_distance(a, b) == pytest.approx(brute_force(a, b), rel=1e-12)


def test_closed_cases():
    # one frame against many: the only path is the row, the mean distance
    b = np.array([[0.0, 0.0], [3.0, 4.0], [6.0, 8.0]])
    assert dtw_distance(np.zeros((1, 2)), b) == pytest.approx((0 + 5 + 10) / 3)
    # a sequence against a slowed-down copy of itself: zero cost
    a = np.array([0.0, 1.0, 2.0, 3.0])
    assert dtw_distance(a, np.repeat(a, 3)) == 0.0
    # an offset of 1 across the direction of travel: every cell costs at least 1,
    # the diagonal exactly 1 on the fewest cells
    x = np.column_stack([a, np.zeros(4)])
    assert dtw_distance(x, x + np.array([0.0, 1.0])) == pytest.approx(1.0)


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 20), st.integers(1, 20), st.integers(0, 10_000))
def test_metric_like_properties(n, m, seed):
    rng = np.random.default_rng(seed)
    a, b = rng.standard_normal((n, 3)), rng.standard_normal((m, 3))
    assert dtw_distance(a, a) == 0.0
    assert dtw_distance(a, b) >= 0.0
    # continuous data has a unique optimal path, which reversed is optimal for (b, a)
    assert dtw_distance(a, b) == pytest.approx(dtw_distance(b, a), rel=1e-9)


def test_pairwise_matches_single_distances():
    rng = np.random.default_rng(7)
    A = [rng.standard_normal((int(rng.integers(2, 30)), 4)) for _ in range(5)]
    B = [rng.standard_normal((int(rng.integers(2, 30)), 4)) for _ in range(3)]
    cross = pairwise_dtw(A, B)
    assert cross.shape == (5, 3)
    for i, j in itertools.product(range(5), range(3)):
        assert cross[i, j] == dtw_distance(A[i], B[j])
    square = pairwise_dtw(A)
    np.testing.assert_array_equal(square, square.T)
    np.testing.assert_array_equal(np.diag(square), 0.0)
    full = pairwise_dtw(A, A)
    np.testing.assert_allclose(square, full, rtol=1e-12)


def test_input_checks():
    with pytest.raises(ValueError, match="dimensions"):
        dtw_distance(np.zeros((3, 2)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="non-empty"):
        dtw_distance(np.zeros((0, 2)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="NaN"):
        dtw_distance(np.full((2, 2), np.nan), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="dimensions"):
        pairwise_dtw([np.zeros((3, 2)), np.zeros((3, 3))])
    assert pairwise_dtw([]).shape == (0, 0)


@pytest.mark.parametrize("workers", ["1", "2", "3"])
def test_pairwise_is_the_same_on_any_number_of_threads(monkeypatch, workers):
    """The threads share pairs, never a pair's computation: bitwise the serial values."""
    rng = np.random.default_rng(7)
    seqs = [rng.normal(size=(int(rng.integers(3, 40)), 4)) for _ in range(23)]
    serial = np.array([[dtw_distance(a, b) if a is not b else 0.0 for b in seqs] for a in seqs])
    monkeypatch.setenv("GAVAGAI_WORKERS", workers)
    assert np.array_equal(pairwise_dtw(seqs), serial)
    assert np.array_equal(pairwise_dtw(seqs[:5], seqs), serial[:5])
    assert pairwise_dtw(seqs[:0], seqs).shape == (0, 23)


def test_pairwise_from_several_threads_at_once():
    """The studio learns in background threads: concurrent calls must not abort the
    process (numba's workqueue layer does on concurrent parallel launches)."""
    from concurrent.futures import ThreadPoolExecutor

    rng = np.random.default_rng(3)
    seqs = [rng.normal(size=(int(rng.integers(3, 30)), 3)) for _ in range(30)]
    want = pairwise_dtw(seqs)
    with ThreadPoolExecutor(4) as ex:
        got = list(ex.map(lambda _: pairwise_dtw(seqs), range(8)))
    assert all(np.array_equal(g, want) for g in got)
