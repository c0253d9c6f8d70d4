"""Tests of the grouping estimators (gavagai.learning.grouping)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.metrics import adjusted_rand_score

from gavagai.errors import InputError
from gavagai.learning.grouping import DefaultGrouping, PaperGrouping, tasks_recovered
from gavagai.learning.similarity import similarity_tensor

DT = 0.05
ROBOT, OBJECT = 0, 1


# --------------------------------------------------------------------------------
# Synthetic kinematic demonstrations (20 Hz, paper units)
# --------------------------------------------------------------------------------
def trace(points, rng, noise=0.03):
    """Follow a polyline with a raised-cosine speed profile, rest at both ends, and
    a smooth path-noise field along the arc length."""
    pts = np.asarray(points, float)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    speed = rng.uniform(0.6, 1.4)
    duration = s[-1] / speed + 0.4
    t = np.arange(0.0, duration + DT / 2, DT)
    r = np.clip(np.minimum(t, duration - t) / 0.4, 0.0, 1.0)
    prof = speed * (1 + 0.1 * np.sin(2 * np.pi * 0.3 * t)) * 0.5 * (1 - np.cos(np.pi * r))
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (prof[1:] + prof[:-1]) * DT)])
    sv = np.concatenate([np.zeros(6), cum / cum[-1] * s[-1], np.full(6, s[-1])])
    xy = np.column_stack([np.interp(sv, s, pts[:, 0]), np.interp(sv, s, pts[:, 1])])
    grid = np.arange(-1.0, s[-1] + 1.0, 0.02)
    kernel = np.exp(-0.5 * (np.arange(-45, 46) * 0.02 / 0.3) ** 2)
    white = rng.standard_normal((len(grid), 2))
    field = np.column_stack([np.convolve(white[:, i], kernel, mode="same") for i in (0, 1)])
    field *= noise / np.sqrt(np.sum(kernel**2))
    xy = xy + np.column_stack([np.interp(sv, grid, field[:, i]) for i in (0, 1)])
    xy = xy + 0.002 * rng.standard_normal(xy.shape)
    return xy, np.gradient(xy, DT, axis=0)


def circle_path(center, radius, start, rng, laps=1.5):
    d = np.asarray(start) - center
    a0 = np.arctan2(d[1], d[0]) + rng.uniform(-1.0, 1.0)
    a = a0 + np.linspace(0, 2 * np.pi * laps, int(60 * laps) + 1)
    return np.asarray(center) + radius * np.column_stack([np.cos(a), np.sin(a)])


def polygon_path(vertices, start, rng, laps=2.0):
    v = np.asarray(vertices, float)
    first = int(np.argmin(np.linalg.norm(v - start, axis=1)))
    first = (first + int(rng.integers(0, 2))) % len(v)
    v = np.roll(v, -first, axis=0)
    return v[np.arange(int(len(v) * laps) + 1) % len(v)]


def make_demos(seed, tasks=(0, 1, 2, 3), per_task=4, n_outliers=0):
    """Four demonstrations per task (sizes +-10%, speeds, start phases, noise vary).

    Tasks: 0 circle counter-clockwise around the object (object framing);
    1 circle counter-clockwise around (0, 0) (robot framing); 2 triangle clockwise at
    a fixed place left of the robot (robot framing); 3 small square counter-clockwise
    with its bottom-right corner at the object (object framing). Outliers are
    smooth random wanders at random places, each unlike anything else.
    Returns states and velocities for framings [robot, object], labels (-1 for
    outliers) and the true framing of each task.
    """
    rng = np.random.default_rng(seed)
    demos, labels = [], []
    for task in tasks:
        for _ in range(per_task):
            start = np.array([rng.uniform(-0.25, 0.25), rng.uniform(-1.5, -1.25)])
            size = rng.uniform(0.9, 1.1)
            if task == 0:
                obj = np.array([rng.uniform(-1.2, 1.2), rng.uniform(1.0, 2.0)])
                path = circle_path(obj, 0.6 * size, start, rng)
            elif task == 1:
                obj = np.array([rng.uniform(0.25, 2.0), rng.uniform(-1.25, -0.5)])
                path = circle_path(np.zeros(2), 0.9 * size, start, rng)
            elif task == 2:
                obj = np.array([rng.uniform(-1, 1), rng.uniform(1, 2)])
                ang = np.pi / 2 - np.arange(3) * 2 * np.pi / 3
                verts = np.array([-1.8, 0.3]) + 0.9 * size * np.column_stack(
                    [np.cos(ang), np.sin(ang)]
                )
                path = polygon_path(verts, start, rng)
            else:
                obj = np.array([rng.uniform(-1.0, 0.0), rng.uniform(-1.25, -0.5)])
                side = 0.6 * size
                verts = obj + np.array([[0, 0], [0, side], [-side, side], [-side, 0]])
                path = polygon_path(verts, start, rng)
            xy, vel = trace(np.vstack([start, path]), rng)
            demos.append((xy, vel, obj))
            labels.append(task)
    for _ in range(n_outliers):
        obj = rng.uniform(-2, 2, 2)
        t = np.linspace(0, 1, 120)[:, None]
        freq = rng.uniform(0.5, 3.0, (1, 2, 3))
        amp = rng.uniform(0.3, 1.0, (1, 2, 3))
        phase = rng.uniform(0, 2 * np.pi, (1, 2, 3))
        wander = np.sum(amp * np.sin(2 * np.pi * freq * t[:, :, None] + phase), axis=2)
        xy, vel = trace(rng.uniform(-2.5, 2.5, 2) + wander, rng)
        demos.append((xy, vel, obj))
        labels.append(-1)
    states = [[d[0] for d in demos], [d[0] - d[2] for d in demos]]
    velocities = [[d[1] for d in demos]] * 2
    true_framing = {0: OBJECT, 1: ROBOT, 2: ROBOT, 3: OBJECT}
    return states, velocities, np.array(labels), true_framing


@pytest.fixture(scope="module")
def clear_tasks():
    out = {}
    for seed in (0, 1, 2):
        states, vels, labels, framing = make_demos(seed)
        out[seed] = (
            similarity_tensor(states, vels, "min"),
            similarity_tensor(states, vels, "max"),
            labels,
            framing,
        )
    return out


def partition(labels):
    return {frozenset(np.flatnonzero(labels == g).tolist()) for g in np.unique(labels) if g >= 0}


def framing_of_groups(est):
    return {
        frozenset(np.flatnonzero(est.labels_ == g).tolist()): int(est.framings_[g])
        for g in range(est.n_groups_)
    }


# --------------------------------------------------------------------------------
# Recovery of clearly separated tasks
# --------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_paper_grouping_recovers_clear_tasks(clear_tasks, seed):
    delta_min, _, labels, framing = clear_tasks[seed]
    est = PaperGrouping(random_state=seed).fit(delta_min)
    assert adjusted_rand_score(labels, est.labels_) >= 0.9
    assert tasks_recovered(labels, est.labels_) >= 3
    for members, f in framing_of_groups(est).items():
        tasks = set(labels[list(members)])
        if len(tasks) == 1:
            assert f == framing[tasks.pop()]


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("sym", ["min", "max"])
def test_default_grouping_recovers_clear_tasks(clear_tasks, seed, sym):
    delta_min, delta_max, labels, framing = clear_tasks[seed]
    est = DefaultGrouping().fit(delta_min if sym == "min" else delta_max)
    assert adjusted_rand_score(labels, est.labels_) == 1.0
    assert tasks_recovered(labels, est.labels_) == 4
    for members, f in framing_of_groups(est).items():
        assert f == framing[labels[next(iter(members))]]


def test_true_framing_minimises_within_group_distance(clear_tasks):
    for delta_min, delta_max, labels, framing in clear_tasks.values():
        for delta in (delta_min, delta_max):
            for task, f in framing.items():
                idx = np.flatnonzero(labels == task)
                within = delta[:, idx][:, :, idx].sum(axis=(1, 2))
                assert int(np.argmin(within)) == f


@pytest.mark.parametrize("seed", [3, 7, 9])
def test_default_grouping_leaves_outliers_ungrouped(seed):
    # Seeds 7 and 9 merge the two object-framed tasks when the gap test is off:
    # the outliers raise every background and the criterion on theta turns lenient.
    states, vels, labels, _ = make_demos(seed, n_outliers=4)
    delta = similarity_tensor(states, vels, "max")
    est = DefaultGrouping().fit(delta)
    assert np.all(est.labels_[labels == -1] == -1)
    assert tasks_recovered(labels, est.labels_) == 4


def test_outliers_are_never_left_out_by_the_paper_algorithm():
    # The paper's memberships always sum to 1 and concentrate: an outlier ends up
    # in some group (the reason task 7 of experiment 2 did not come out ungrouped).
    states, vels, labels, _ = make_demos(3, n_outliers=4)
    est = PaperGrouping(random_state=0).fit(similarity_tensor(states, vels, "max"))
    assert np.any(est.labels_[labels == -1] >= 0)


def test_default_grouping_needs_no_number_of_tasks():
    for tasks in [(0, 2), (1, 2, 3), (0, 1, 2, 3)]:
        states, vels, labels, _ = make_demos(4, tasks=tasks)
        est = DefaultGrouping().fit(similarity_tensor(states, vels, "max"))
        assert est.n_groups_ == len(tasks)
        assert tasks_recovered(labels, est.labels_) == len(tasks)


# --------------------------------------------------------------------------------
# Order invariance (property), determinism
# --------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def order_case():
    states, vels, labels, _ = make_demos(5, n_outliers=2)
    return similarity_tensor(states, vels, "max"), labels


@settings(max_examples=15, deadline=None)
@given(data=st.data())
def test_permuting_demonstrations_permutes_labels_only(order_case, data):
    delta, _ = order_case
    n = delta.shape[1]
    p = np.array(data.draw(st.permutations(range(n))))
    permuted = delta[:, p][:, :, p]
    for make in (lambda: PaperGrouping(random_state=7), lambda: DefaultGrouping()):
        ref, got = make().fit(delta), make().fit(permuted)
        # Demonstration i of the permuted input is demonstration p[i] of the original.
        back = np.full(n, -1)
        back[p] = got.labels_
        assert partition(back) == partition(ref.labels_)
        mapped = {frozenset(int(p[i]) for i in g): f for g, f in framing_of_groups(got).items()}
        assert mapped == framing_of_groups(ref)
        if isinstance(ref, PaperGrouping):
            np.testing.assert_array_equal(got.memberships_[:, np.argsort(p)], ref.memberships_)


def test_estimators_are_deterministic(order_case):
    delta, _ = order_case
    a, b = DefaultGrouping().fit(delta), DefaultGrouping().fit(delta)
    np.testing.assert_array_equal(a.labels_, b.labels_)
    np.testing.assert_array_equal(a.weights_, b.weights_)
    p1, p2 = PaperGrouping(random_state=3).fit(delta), PaperGrouping(random_state=3).fit(delta)
    np.testing.assert_array_equal(p1.memberships_, p2.memberships_)


# --------------------------------------------------------------------------------
# Algorithm 1 readings, on a distance tensor with known blocks
# --------------------------------------------------------------------------------
def block_delta(seed, sizes=(4, 4, 4, 4, 4), within=0.2, between=2.0, framings=2):
    """Tasks alternate between framings; in the other framing they look unrelated."""
    rng = np.random.default_rng(seed)
    labels = np.repeat(np.arange(len(sizes)), sizes)
    n = len(labels)
    delta = np.empty((framings, n, n))
    true_f = np.arange(len(sizes)) % framings
    for f in range(framings):
        same = (labels[:, None] == labels[None, :]) & (true_f[labels][:, None] == f)
        d = np.where(same, within, between) * rng.uniform(0.7, 1.3, (n, n))
        d = (d + d.T) / 2
        np.fill_diagonal(d, 0.0)
        delta[f] = d
    return delta, labels, true_f


def test_paper_memberships_are_probabilities():
    delta, labels, true_f = block_delta(0)
    est = PaperGrouping(random_state=0).fit(delta)
    np.testing.assert_allclose(est.memberships_.sum(axis=0), 1.0)
    assert np.all(est.memberships_ > 0)
    assert adjusted_rand_score(labels, est.labels_) == 1.0
    np.testing.assert_array_equal(est.framings_, true_f[labels[[0, 4, 8, 12, 16]]])
    for g, row in enumerate(est.group_rows_):
        assert np.all(est.memberships_[row, est.labels_ == g] >= 0.5)


def test_printed_update_line_flattens_memberships_below_the_cutoff():
    delta, _, _ = block_delta(1)
    est = PaperGrouping(random_state=0, update="printed").fit(delta)
    assert est.memberships_.max() < 0.5
    assert est.n_groups_ == 0
    assert np.all(est.labels_ == -1)


def test_default_grouping_finds_block_framings():
    delta, labels, true_f = block_delta(2)
    est = DefaultGrouping().fit(delta)
    assert adjusted_rand_score(labels, est.labels_) == 1.0
    np.testing.assert_array_equal(est.framings_, true_f[labels[[0, 4, 8, 12, 16]]])


def gap_delta(seed, hanger_on=False):
    """Five tight tasks of four; tasks 0 and 1 are close to each other (or, with
    hanger_on, demonstration 20 is moderately close to task 0 only)."""
    rng = np.random.default_rng(seed)
    labels = np.repeat(np.arange(5), 4)
    if hanger_on:
        labels = np.append(labels, -1)
    n = len(labels)
    d = np.full((n, n), 3.0)
    same = (labels[:, None] == labels[None, :]) & (labels[:, None] >= 0)
    d[same] = 0.2
    if hanger_on:
        d[-1, labels == 0] = d[labels == 0, -1] = 0.9
    else:
        near = (labels[:, None] < 2) & (labels[None, :] < 2) & ~same
        d[near] = 1.0
    d = d * rng.uniform(0.8, 1.2, (n, n))
    d = (d + d.T) / 2
    np.fill_diagonal(d, 0.0)
    return d[None], labels


@pytest.mark.parametrize("seed", [0, 1])
def test_gap_test_keeps_two_tight_nearby_tasks_apart(seed):
    delta, labels = gap_delta(seed)
    assert tasks_recovered(labels, DefaultGrouping().fit(delta).labels_) == 5
    merged = DefaultGrouping(alpha=0.0).fit(delta).labels_
    assert len(set(merged[labels < 2])) == 1  # without the test the two tasks merge


@pytest.mark.parametrize("seed", [0, 1])
def test_gap_test_refuses_a_loose_hanger_on(seed):
    delta, labels = gap_delta(seed, hanger_on=True)
    est = DefaultGrouping().fit(delta)
    assert est.labels_[-1] == -1
    assert tasks_recovered(labels, est.labels_) == 5
    assert DefaultGrouping(alpha=0.0).fit(delta).labels_[-1] >= 0


def test_coincident_framings_tie_break_to_the_simpler_one():
    delta, labels, _ = block_delta(3, framings=1)
    twin = np.concatenate([delta, delta])  # two framings that cannot be told apart
    np.testing.assert_array_equal(DefaultGrouping().fit(twin).framings_, 0)
    simpler_second = DefaultGrouping(framing_complexity=[1, 0]).fit(twin)
    np.testing.assert_array_equal(simpler_second.framings_, 1)
    # A framing that is clearly better wins whatever its complexity.
    better = np.concatenate([delta, delta * np.where(labels[:, None] == labels[None, :], 0.3, 1)])
    np.testing.assert_array_equal(
        DefaultGrouping(framing_complexity=[0, 1]).fit(better).framings_, 1
    )


# --------------------------------------------------------------------------------
# tasks_recovered and input checks
# --------------------------------------------------------------------------------
def test_tasks_recovered_counts_exact_groups_only():
    y = np.array([0, 0, 1, 1, 2, 2])
    assert tasks_recovered(y, np.array([5, 5, 3, 3, 1, 1])) == 3
    assert tasks_recovered(y, np.array([0, 0, 1, 1, 1, 1])) == 1  # tasks 1 and 2 merged
    assert tasks_recovered(y, np.array([0, 0, 1, 2, -1, -1])) == 1  # split and ungrouped
    assert tasks_recovered(y, np.array([0, 0, 0, 1, 1, 1])) == 0
    assert tasks_recovered(y, np.full(6, -1)) == 0


@pytest.mark.parametrize(
    "delta",
    [
        np.zeros((3, 3)),
        np.array([[[0.0, 1.0], [2.0, 0.0]]]),
        np.array([[[0.0, -1.0], [-1.0, 0.0]]]),
        np.array([[[0.0, np.nan], [np.nan, 0.0]]]),
    ],
)
def test_bad_delta_is_an_internal_error(delta):
    """A malformed Delta is our code's bug: a plain ValueError (traceback, exit 1)."""
    for est in (PaperGrouping(), DefaultGrouping()):
        with pytest.raises(ValueError) as err:
            est.fit(delta)
        assert not isinstance(err.value, InputError)


def track_set(labels, spreads, seed=0, n_s=20):
    """Tracks per framing: each task's own path plus a per-demonstration offset
    of the given size (how far the demonstrations lie apart in that framing)."""
    rng = np.random.default_rng(seed)
    base = {t: rng.normal(size=(n_s, 2)) * 3 for t in np.unique(labels)}
    out = []
    for spread in spreads:
        offsets = rng.normal(size=(len(labels), 1, 2)) * spread
        out.append(np.stack([base[t] for t in labels]) + offsets)
    return out


def test_tracks_choose_among_framings_directions_cannot_tell_apart():
    delta, labels, _ = block_delta(3, framings=1)
    twin = np.concatenate([delta, delta])  # directions: no difference
    # The second framing makes the demonstrations lie ten times closer: it wins
    # although it is the more complex one.
    tight = track_set(labels, [1.0, 0.1])
    est = DefaultGrouping(framing_complexity=[0, 1]).fit(twin, tracks=tight)
    np.testing.assert_array_equal(est.framings_, 1)
    assert np.all(est.track_error_[:, 1] < est.track_error_[:, 0])
    # Less than 1 / theta = 2 times tighter: the tie-break to the simpler stays.
    close = track_set(labels, [1.0, 0.8])
    est = DefaultGrouping(framing_complexity=[0, 1]).fit(twin, tracks=close)
    np.testing.assert_array_equal(est.framings_, 0)
    # Without tracks the grouping is what it was, and the labels never change.
    plain = DefaultGrouping(framing_complexity=[0, 1]).fit(twin)
    np.testing.assert_array_equal(plain.framings_, 0)
    np.testing.assert_array_equal(plain.labels_, est.labels_)
    assert np.isnan(plain.track_error_).all()


def test_a_concatenation_fits_tracks_as_well_as_its_best_part():
    delta, labels, _ = block_delta(4, framings=1)
    three = np.concatenate([delta, delta, delta])
    robot, obj = track_set(labels, [1.0, 0.1])
    tracks = [robot, obj, np.concatenate([robot, obj], axis=2)]
    est = DefaultGrouping(framing_complexity=[0, 1, 2]).fit(three, tracks=tracks)
    np.testing.assert_allclose(est.track_error_[:, 2], est.track_error_[:, 1])
    np.testing.assert_array_equal(est.framings_, 1)  # the simpler of the two that fit


def test_bad_tracks_raise():
    delta, labels, _ = block_delta(0, framings=1)
    with pytest.raises(ValueError, match="tracks"):
        DefaultGrouping().fit(delta, tracks=track_set(labels, [1.0, 1.0]))
    with pytest.raises(ValueError, match="tracks"):
        DefaultGrouping().fit(delta, tracks=[np.zeros((len(labels), 5, 3))])


# --------------------------------------------------------------------------------
# The fast (numba) step of Algorithm 1 against the numpy reference
# --------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("seed", "per_task", "n_outliers", "update"),
    [(0, 4, 0, "multiplicative"), (1, 8, 3, "multiplicative"), (2, 4, 2, "printed")],
)
def test_fast_paper_step_matches_the_reference(seed, per_task, n_outliers, update):
    states, vels, _, _ = make_demos(seed, per_task=per_task, n_outliers=n_outliers)
    delta = similarity_tensor(states, vels, "min")
    fast = PaperGrouping(random_state=seed, update=update).fit(delta)
    ref = PaperGrouping(random_state=seed, update=update, implementation="reference").fit(delta)
    np.testing.assert_array_equal(fast.labels_, ref.labels_)
    np.testing.assert_array_equal(fast.framings_, ref.framings_)
    # Rounding only: the product over k in blocks instead of one logaddexp per term
    # (measured differences 3e-13 at N = 100, experiment-1 data).
    np.testing.assert_allclose(fast.memberships_, ref.memberships_, rtol=1e-9, atol=1e-12)


def test_unknown_paper_implementation_is_refused():
    with pytest.raises(ValueError, match=r"^implementation: ") as err:
        PaperGrouping(implementation="gpu").fit(np.ones((1, 3, 3)) - np.eye(3))
    assert not isinstance(err.value, InputError)


def test_fast_paper_step_matches_the_reference_with_duplicated_demonstrations():
    # Copies are at distance 0, so gamma reaches its 1e12 ceiling.
    states, vels, _, _ = make_demos(3)
    dup = [0, 5, 9]
    states = [s + [s[i].copy() for i in dup] for s in states]
    vels = [v + [v[i].copy() for i in dup] for v in vels]
    delta = similarity_tensor(states, vels, "min")
    fast = PaperGrouping(random_state=3).fit(delta)
    ref = PaperGrouping(random_state=3, implementation="reference").fit(delta)
    np.testing.assert_array_equal(fast.labels_, ref.labels_)
    np.testing.assert_allclose(fast.memberships_, ref.memberships_, rtol=1e-9, atol=1e-12)


def _mean_pair(w_f: np.ndarray, part: list[int]) -> float:
    return float(w_f[np.ix_(part, part)][np.triu_indices(len(part), 1)].mean())


def _incohesive_brute(grouping, w, f, a, b) -> bool:
    """The cohesion rule from the members' pair similarities themselves."""
    if grouping.cohesion is None or min(len(a), len(b)) < grouping.cohesion_min_part:
        return False
    own = min(max(_mean_pair(w_f, p) for w_f in w) for p in (a, b))
    return float(w[f][np.ix_(a, b)].mean()) < grouping.cohesion * own


def _agglomerate_full(grouping: DefaultGrouping, w: np.ndarray) -> list[np.ndarray]:
    """The merging loop as first written: every pair's scores recomputed at every merge
    (the oracle for the incremental version)."""
    n_f, n, _ = w.shape
    cross, within = w.copy(), np.zeros((n_f, n))
    size, alive = np.ones(n), np.ones(n, dtype=bool)
    refused = np.eye(n, dtype=bool)
    members: list[list[int]] = [[i] for i in range(n)]
    while True:
        best_self = within.max(axis=0)
        total = within[:, :, None] + within[:, None, :] + cross
        f_star = total.argmax(axis=0)
        gain = total.max(axis=0) - best_self[:, None] - best_self[None, :]
        link = np.take_along_axis(cross, f_star[None], axis=0)[0] / np.outer(size, size)
        ok = ~refused & alive[:, None] & alive[None, :] & (gain > 0) & (link > 0)
        if not ok.any():
            break
        a, b = divmod(int(np.argmax(np.where(ok, link, -np.inf))), n)
        a, b = min(a, b), max(a, b)
        w_f = w[f_star[a, b]]
        if _incohesive_brute(grouping, w, f_star[a, b], members[a], members[b]) or (
            grouping._separated(lambda r, c, w_f=w_f: w_f[np.ix_(r, c)], members[a], members[b])
        ):
            refused[a, b] = refused[b, a] = True
            continue
        within[:, a] += within[:, b] + cross[:, a, b]
        cross[:, a, :] += cross[:, b, :]
        cross[:, :, a] += cross[:, :, b]
        cross[:, a, a] = 0.0
        size[a] += size[b]
        alive[b] = False
        members[a] += members[b]
        members[b] = []
        refused[a, :] = refused[:, a] = False
        refused[a, a] = True
    return [np.array(sorted(members[c])) for c in np.flatnonzero(alive)]


@pytest.mark.parametrize("cohesion", [None, 0.4, 0.9])
@pytest.mark.parametrize("seed", range(6))
def test_incremental_agglomeration_equals_the_full_recomputation(seed, cohesion):
    """Same merges, same clusters, on weights of grouped structure plus noise."""
    from gavagai.learning.grouping import _background_weights, _PairWeights

    rng = np.random.default_rng(seed)
    n, n_f = 40, 3
    labels = rng.integers(0, 5, n)
    delta = rng.uniform(0.5, 1.5, (n_f, n, n))
    for f in range(n_f):
        same = labels[:, None] == labels[None, :]
        delta[f][same & (rng.random((n, n)) < 0.8)] *= 0.05 * (f + 1)
    delta = (delta + delta.transpose(0, 2, 1)) / 2
    for f in range(n_f):
        np.fill_diagonal(delta[f], 0.0)
    g = DefaultGrouping(cohesion=cohesion)
    w = _background_weights(delta, g.theta)
    got, want = g._agglomerate(_PairWeights(delta, g.theta)), _agglomerate_full(g, w)
    assert len(want) > 1
    assert [c.tolist() for c in got] == [c.tolist() for c in want]


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_pair_weight_blocks_are_the_tensor_s_entries_bit_for_bit(dtype):
    """The grouping computes w block by block (no (F, N, N) copy): every block, in any
    numbering, must equal the same entries of the whole tensor exactly, and the whole
    tensor the formula (docs: w = log(theta min(beta_i, beta_j) / Delta_ij))."""
    from gavagai.learning.grouping import _PairWeights

    rng = np.random.default_rng(0)
    n, n_f, theta = 37, 3, 0.5
    d = rng.uniform(0.01, 3.0, (n_f, n, n))
    d = ((d + d.transpose(0, 2, 1)) / 2).astype(dtype)
    for f in range(n_f):
        np.fill_diagonal(d[f], 0.0)
    pw = _PairWeights(d, theta)
    full = pw.tensor()
    for f in range(n_f):
        off = d[f].astype(float)[~np.eye(n, dtype=bool)].reshape(n, n - 1)
        scale = np.minimum.outer(*[np.median(off, axis=1)] * 2)
        want = np.log(theta * scale / np.maximum(d[f], 1e-3 * scale))
        np.fill_diagonal(want, 0.0)
        np.testing.assert_allclose(full[f], want, rtol=1e-12, atol=1e-12)
    order = rng.permutation(n)
    canon = pw.in_order(order)
    for _ in range(20):
        f = int(rng.integers(n_f))
        rows = rng.choice(n, int(rng.integers(1, n)), replace=False)
        cols = rng.choice(n, int(rng.integers(1, n)), replace=False)
        np.testing.assert_array_equal(pw.block(f, rows, cols), full[f][np.ix_(rows, cols)])
        want = full[f][np.ix_(order[rows], order[cols])]
        np.testing.assert_array_equal(canon.block(f, rows, cols), want)
    members = np.sort(rng.choice(n, 9, replace=False))
    np.testing.assert_array_equal(pw.members(members), full[:, members][:, :, members])


def circle_tracks(radii, n_each=5, noise=0.01, n_s=50, seed=0):
    """Tracks of demonstrations drawing circles of the given radii round (0, 0)."""
    rng = np.random.default_rng(seed)
    u = np.linspace(0, 2 * np.pi, n_s)
    out = [
        np.c_[r * np.cos(u), r * np.sin(u)] + rng.normal(size=(n_s, 2)) * noise
        for r in radii
        for _ in range(n_each)
    ]
    return np.stack(out)


def test_tracks_apart_separates_concentric_circles_not_one_circle():
    """Concentric circles agree in direction wherever they come close; where they go
    differs. Two halves of one noisy circle are not apart."""
    from gavagai.learning.grouping import _tracks_apart

    two = circle_tracks([0.62, 0.77])
    a, b = list(range(5)), list(range(5, 10))
    assert _tracks_apart([two], a, b, 4.0)
    one = circle_tracks([0.7, 0.7])
    assert not _tracks_apart([one], a, b, 4.0)
    # The framing where both parts are tightest decides: a second framing in which
    # the demonstrations scatter cannot hide the gap.
    scattered = two + np.random.default_rng(1).normal(size=(10, 1, 2))
    assert _tracks_apart([scattered, two], a, b, 4.0)


def test_track_separation_keeps_concentric_circles_apart_in_the_grouping():
    """Two circle tasks whose directions look alike, beside two unrelated tasks (the
    background): merged on directions alone, apart with the track test."""
    labels = np.repeat([0, 1, 2, 3], 5)
    rng = np.random.default_rng(2)
    alike = (labels[:, None] < 2) & (labels[None, :] < 2)
    same = labels[:, None] == labels[None, :]
    # Same-task pairs a little closer (as measured ones are), so each circle's
    # demonstrations merge among themselves first and the parts become testable.
    d = np.where(same, 0.2, np.where(alike, 0.3, 2.0)) * rng.uniform(0.9, 1.1, (20, 20))
    delta = ((d + d.T) / 2)[None]
    np.fill_diagonal(delta[0], 0.0)
    far = circle_tracks([3.0, 5.0], seed=3) + 10.0
    tracks = [np.concatenate([circle_tracks([0.62, 0.77]), far])]
    merged = DefaultGrouping().fit(delta, tracks=tracks)
    assert adjusted_rand_score(labels, merged.labels_) < 1.0
    assert len(set(merged.labels_[:10])) == 1
    apart = DefaultGrouping(track_separation=4.0).fit(delta, tracks=tracks)
    assert adjusted_rand_score(labels, apart.labels_) == 1.0


def _nearest_other_brute(tracks):
    m = len(tracks)
    out = np.empty(tracks.shape[:2])
    for i in range(m):
        rest = np.concatenate([tracks[j] for j in range(m) if j != i])
        out[i] = np.sqrt(((tracks[i][:, None, :] - rest[None]) ** 2).sum(-1)).min(axis=1)
    return out


@pytest.mark.parametrize("seed", range(4))
def test_nearest_other_track_point_equals_brute_force(seed):
    from gavagai.learning.grouping import _nearest_other

    rng = np.random.default_rng(seed)
    m = int(rng.integers(2, 30))
    # Tracks of two kinds: a bundle of noisy lines, and far-off ones whose own
    # points are all nearer than any other track's (the fallback path).
    base = np.linspace(0, 1, 50)[:, None] * rng.normal(size=2)
    tracks = base + 0.02 * rng.standard_normal((m, 50, 2))
    tracks[: m // 4] += rng.uniform(5, 50, (m // 4, 1, 2))
    np.testing.assert_allclose(_nearest_other(tracks), _nearest_other_brute(tracks), atol=1e-12)
    np.testing.assert_allclose(
        _nearest_other(tracks, k=3), _nearest_other_brute(tracks), atol=1e-12
    )


def alike_tasks_delta(per_task: int, seed: int = 0) -> np.ndarray:
    """Four tasks in one framing; tasks 0 and 1 alike (cross pairs 5x closer than
    the background, so the gap test does not apply) but far less than inside."""
    labels = np.repeat(np.arange(4), per_task)
    same = labels[:, None] == labels[None, :]
    alike = (labels[:, None] < 2) & (labels[None, :] < 2)
    rng = np.random.default_rng(seed)
    d = np.where(same, 0.02, np.where(alike, 0.2, 1.0)) * rng.uniform(0.9, 1.1, same.shape)
    delta = ((d + d.T) / 2)[None]
    np.fill_diagonal(delta[0], 0.0)
    return delta


@pytest.mark.parametrize("seed", range(3))
def test_cohesion_keeps_two_large_alike_tasks_apart(seed):
    """w inside log(25) = 3.2, across log(2.5) = 0.92 > log 2: merged on summed
    evidence without the rule, apart with it (ratio 0.29 < 0.4)."""
    labels = np.repeat(np.arange(4), 8)
    delta = alike_tasks_delta(8, seed)
    merged = DefaultGrouping(cohesion=None).fit(delta)
    assert len(set(merged.labels_[:16])) == 1
    apart = DefaultGrouping().fit(delta)
    assert adjusted_rand_score(labels, apart.labels_) == 1.0


def test_cohesion_spares_parts_smaller_than_its_minimum():
    """With four demonstrations per task the parts never reach five members, so the
    same two tasks merge: the rule's known limit (docs/learners.md, "Cohesion")."""
    delta = alike_tasks_delta(4)
    assert len(set(DefaultGrouping().fit(delta).labels_[:8])) == 1
    low = DefaultGrouping(cohesion_min_part=4).fit(delta)
    assert adjusted_rand_score(np.repeat(np.arange(4), 4), low.labels_) == 1.0


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"cohesion": 1.5}, "cohesion"),
        ({"cohesion": 0}, "cohesion"),
        ({"cohesion": "half"}, "cohesion"),
        ({"cohesion_min_part": 1}, "cohesion_min_part"),
        ({"cohesion_min_part": 2.5}, "cohesion_min_part"),
        ({"cohesion_min_part": True}, "cohesion_min_part"),
    ],
)
def test_bad_cohesion_parameters_are_refused(kwargs, field):
    with pytest.raises(ValueError, match=field):
        DefaultGrouping(**kwargs).fit(alike_tasks_delta(4))
