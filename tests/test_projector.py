"""Prototype projector (k-medoids under DTW, exp kernel) and gesture normalisation."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gavagai.perception.dtw import dtw_distance, pairwise_dtw
from gavagai.perception.projector import (
    NEIGHBOUR_FLOOR,
    PrototypeProjector,
    gesture_features,
    k_medoids,
)


def shape_family(kind: str, rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Noisy 2-D paths of one kind, with varying length, position and size."""
    out = []
    for _ in range(n):
        t = np.linspace(0, 1, int(rng.integers(40, 90)))
        if kind == "circle":
            p = np.column_stack([np.cos(2 * np.pi * t), np.sin(2 * np.pi * t)])
        elif kind == "line":
            p = np.column_stack([t, 0.3 * t])
        else:  # zigzag
            p = np.column_stack([t, np.abs(((4 * t) % 2) - 1)])
        p = p * rng.uniform(0.5, 2.0) + rng.uniform(-3, 3, 2)
        out.append(gesture_features(p + 0.01 * rng.standard_normal(p.shape)))
    return out


@pytest.fixture(scope="module")
def episode() -> tuple[list[np.ndarray], np.ndarray]:
    rng = np.random.default_rng(0)
    seqs, labels = [], []
    for k, kind in enumerate(("circle", "line", "zigzag")):
        seqs += shape_family(kind, rng, 6)
        labels += [k] * 6
    return seqs, np.array(labels)


def brute_force_medoids(d: np.ndarray, k: int) -> float:
    return min(d[:, list(c)].min(axis=1).sum() for c in itertools.combinations(range(len(d)), k))


@pytest.mark.parametrize("seed", range(5))
def test_k_medoids_reaches_the_brute_force_optimum_on_small_sets(seed):
    rng = np.random.default_rng(seed)
    pts = rng.standard_normal((9, 2))
    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    medoids, inertia = k_medoids(d, 3, np.random.default_rng(seed), n_init=20)
    assert len(set(medoids.tolist())) == 3
    assert inertia == pytest.approx(d[:, medoids].min(axis=1).sum())
    assert inertia == pytest.approx(brute_force_medoids(d, 3))


def test_one_prototype_per_cluster_of_separated_shapes(episode):
    seqs, labels = episode
    proj = PrototypeProjector(n_prototypes=3, random_state=0).fit(seqs)
    assert sorted(labels[proj.prototype_indices_].tolist()) == [0, 1, 2]
    for p, i in zip(proj.prototypes_, proj.prototype_indices_, strict=True):
        np.testing.assert_array_equal(p, seqs[i])
    z = proj.transform(seqs)
    assert z.shape == (len(seqs), 3)
    assert np.all((z > 0) & (z <= 1))
    # each prototype is at distance 0 of itself
    np.testing.assert_allclose(z[proj.prototype_indices_, np.arange(3)], 1.0)
    # the projection separates the shapes: 1-NN in feature space is perfect
    dz = np.linalg.norm(z[:, None] - z[None], axis=-1)
    np.fill_diagonal(dz, np.inf)
    assert np.all(labels[np.argmin(dz, axis=1)] == labels)


def test_sigma_is_the_median_distance_to_the_nearest_prototype(episode):
    seqs, _ = episode
    proj = PrototypeProjector(n_prototypes=3, random_state=1).fit(seqs)
    others = [s for i, s in enumerate(seqs) if i not in set(proj.prototype_indices_)]
    nearest = [min(dtw_distance(s, p) for p in proj.prototypes_) for s in others]
    assert proj.sigma_ == pytest.approx(float(np.median(nearest)))
    fixed = PrototypeProjector(n_prototypes=3, sigma=0.5, random_state=1).fit(seqs)
    assert fixed.sigma_ == 0.5
    d = pairwise_dtw(seqs[:4], fixed.prototypes_)
    np.testing.assert_allclose(fixed.transform(seqs[:4]), np.exp(-d / 0.5))


def test_deterministic_given_random_state(episode):
    seqs, _ = episode
    a = PrototypeProjector(n_prototypes=4, random_state=7).fit(seqs)
    b = PrototypeProjector(n_prototypes=4, random_state=7).fit(seqs)
    np.testing.assert_array_equal(a.prototype_indices_, b.prototype_indices_)
    np.testing.assert_array_equal(a.transform(seqs), b.transform(seqs))
    assert a.sigma_ == b.sigma_


def test_transform_is_row_wise_and_order_invariant(episode):
    seqs, _ = episode
    proj = PrototypeProjector(n_prototypes=3, random_state=0).fit(seqs)
    z = proj.transform(seqs)
    perm = np.random.default_rng(3).permutation(len(seqs))
    np.testing.assert_array_equal(proj.transform([seqs[i] for i in perm]), z[perm])
    np.testing.assert_array_equal(proj.transform(seqs[5:6]), z[5:6])


def test_works_on_mfcc_like_sequences():
    rng = np.random.default_rng(2)
    seqs = [rng.standard_normal((int(rng.integers(20, 50)), 13)) for _ in range(10)]
    z = PrototypeProjector(n_prototypes=3, random_state=0).fit_transform(seqs)
    assert z.shape == (10, 3)


def test_projector_input_errors(episode):
    seqs, _ = episode
    with pytest.raises(RuntimeError, match="not fitted"):
        PrototypeProjector().transform(seqs)
    with pytest.raises(ValueError, match="at least"):
        PrototypeProjector(n_prototypes=5).fit(seqs[:3])
    with pytest.raises(ValueError, match="positive"):
        PrototypeProjector(sigma=0.0).fit(seqs)
    proj = PrototypeProjector(random_state=0).fit(seqs)
    with pytest.raises(ValueError, match="dimensions"):
        proj.transform([np.zeros((5, 3))])


@settings(max_examples=40, deadline=None)
@given(
    st.integers(0, 10_000),
    st.floats(0.01, 100.0),
    st.floats(-50.0, 50.0),
    st.integers(100, 300),
)
def test_gesture_features_ignore_position_size_and_sampling(seed, scale, shift, n):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, 300)
    c = rng.uniform(-1, 1)
    base = np.column_stack([t, np.sin(3 * t) + c * t**2])
    ref = gesture_features(base)
    assert ref.shape == (64, 2)
    np.testing.assert_allclose(ref.mean(axis=0), 0.0, atol=1e-12)
    assert np.sqrt(np.mean(np.sum(ref**2, axis=1))) == pytest.approx(1.0)
    moved = gesture_features(base * scale + shift)
    np.testing.assert_allclose(moved, ref, atol=1e-9)
    # drawn at another speed profile and sampling rate: the same shape
    s = np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0, 1, n)]))
    resampled = np.column_stack([s, np.sin(3 * s) + c * s**2])
    assert np.max(np.abs(gesture_features(resampled) - ref)) < 0.1


def test_gesture_features_direction_and_degenerate_paths():
    t = np.linspace(0, 1, 50)
    path = np.column_stack([t, t**2])
    forward, backward = gesture_features(path), gesture_features(path[::-1])
    np.testing.assert_allclose(forward, backward[::-1], atol=1e-12)
    assert np.abs(forward - backward).max() > 0.5  # direction of travel is kept
    np.testing.assert_array_equal(gesture_features(np.ones((1, 2))), np.zeros((64, 2)))
    np.testing.assert_array_equal(gesture_features(np.ones((10, 2))), np.zeros((64, 2)))
    assert gesture_features(path, n_points=16).shape == (16, 2)
    with pytest.raises(ValueError):
        gesture_features(np.zeros(5))


@pytest.mark.parametrize("q", [0.5, 1.0])
def test_neighbour_width_is_a_quantile_of_nearest_neighbour_distances(episode, q):
    seqs, _ = episode
    proj = PrototypeProjector(3, width="neighbour", quantile=q, random_state=0).fit(seqs)
    d = pairwise_dtw(seqs)
    np.fill_diagonal(d, np.inf)
    assert proj.sigma_ == pytest.approx(float(np.quantile(d.min(axis=1), q)))


def near_copies(rng: np.random.Generator, noise: float) -> list[np.ndarray]:
    """Three copies each of a circle and a zigzag, ``noise`` apart: one recording
    replayed, as a fake microphone does."""
    out = []
    for kind in ("circle", "zigzag"):
        base = shape_family(kind, rng, 1)[0]
        out += [base + noise * rng.standard_normal(base.shape) for _ in range(3)]
    return out


def test_neighbour_width_is_floored_against_near_copies():
    rng = np.random.default_rng(3)
    seqs = near_copies(rng, 1e-4)
    proj = PrototypeProjector(16, width="neighbour", quantile=1.0, at_most=True).fit(seqs)
    d = pairwise_dtw(seqs)
    median = float(np.median(d[np.triu_indices(6, 1)]))
    np.fill_diagonal(d, np.inf)
    assert d.min(axis=1).max() < 0.01 * NEIGHBOUR_FLOOR * median  # the rule alone collapses
    assert proj.sigma_ == pytest.approx(NEIGHBOUR_FLOOR * median)
    # A new circle, as unlike the copies as a circle of the fixture's family,
    # keeps a feature for its own kind and none for the other.
    new = shape_family("circle", rng, 1)[0]
    z = proj.transform([new])[0]
    assert z[:3].max() > 0.1 and z[3:].max() < 1e-6, z


def test_neighbour_width_with_twins_and_with_one_sequence_repeated():
    rng = np.random.default_rng(4)
    twins = near_copies(rng, 0.0)  # each sequence has an identical twin
    proj = PrototypeProjector(16, width="neighbour", quantile=1.0, at_most=True).fit(twins)
    d = pairwise_dtw(twins)
    pairs = d[np.triu_indices(6, 1)]
    assert proj.sigma_ == pytest.approx(NEIGHBOUR_FLOOR * float(np.median(pairs[pairs > 0])))
    same = [twins[0]] * 4
    assert PrototypeProjector(3, width="neighbour").fit(same).sigma_ == 1.0


def test_at_most_makes_every_sequence_a_prototype_when_there_are_few(episode):
    seqs, _ = episode
    proj = PrototypeProjector(16, width="neighbour", quantile=1.0, at_most=True).fit(seqs[:5])
    assert sorted(proj.prototype_indices_.tolist()) == [0, 1, 2, 3, 4]
    z = proj.transform(seqs[:5])
    np.testing.assert_allclose(np.diag(z), 1.0)
    # width = the largest nearest-neighbour distance: each sequence has a feature
    # >= exp(-1) for another prototype than its own
    off = z - np.eye(5)
    assert np.all(off.max(axis=1) >= np.exp(-1) - 1e-12)
    with pytest.raises(ValueError, match="at least 16"):
        PrototypeProjector(16).fit(seqs[:5])
    with pytest.raises(ValueError, match="width"):
        PrototypeProjector(3, width="median").fit(seqs)


def test_max_fit_at_or_above_the_count_changes_nothing(episode):
    seqs, _ = episode
    full = PrototypeProjector(3, width="neighbour", random_state=4).fit(seqs)
    capped = PrototypeProjector(3, width="neighbour", random_state=4, max_fit=len(seqs)).fit(seqs)
    np.testing.assert_array_equal(capped.prototype_indices_, full.prototype_indices_)
    assert capped.sigma_ == full.sigma_
    np.testing.assert_array_equal(capped.fit_indices_, np.arange(len(seqs)))


def test_max_fit_finds_prototypes_among_a_seeded_draw(episode):
    seqs, labels = episode
    proj = PrototypeProjector(3, width="neighbour", random_state=1, max_fit=9).fit(seqs)
    drawn = proj.fit_indices_
    assert len(drawn) == 9 and np.all(np.diff(drawn) > 0)
    assert set(proj.prototype_indices_) <= set(drawn)
    # The same as fitting on the drawn sequences alone, for the width ...
    # (here the median nearest distance is under the floor: 0.030 against 0.031)
    d = pairwise_dtw([seqs[i] for i in drawn])
    floor = NEIGHBOUR_FLOOR * float(np.median(d[np.triu_indices(9, 1)]))
    np.fill_diagonal(d, np.inf)
    assert proj.sigma_ == pytest.approx(max(float(np.median(d.min(axis=1))), floor))
    # ... and the three separated shapes still get one prototype each.
    assert sorted(labels[proj.prototype_indices_]) == [0, 1, 2]
    again = PrototypeProjector(3, width="neighbour", random_state=1, max_fit=9).fit(seqs)
    np.testing.assert_array_equal(again.fit_indices_, drawn)
    np.testing.assert_array_equal(again.transform(seqs), proj.transform(seqs))
    with pytest.raises(ValueError, match="max_fit"):
        PrototypeProjector(3, max_fit=2).fit(seqs)
