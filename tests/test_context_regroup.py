"""Regrouping by the context (gavagai.learning.context_regroup): joining groups whose
contexts no channel tells apart, splitting groups whose movements end in two places
and whose contexts differ."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from gavagai.learning.context_regroup import (
    ContextRegrouping,
    _Overrule,
    _standardised,
    cross_neighbours,
    end_gap,
    end_separation,
    mixing,
    off_path,
    own_trigger,
    path_distances,
    path_separation,
    shared_trigger,
    two_means,
    two_medoids,
)
from gavagai.learning.presets import make_learner

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"


def _contexts(rng, n, word, noise_dims=4):
    """``n`` contexts: a one-hot 'word' of 3 and irrelevant uniform positions."""
    onehot = np.zeros((n, 3))
    onehot[:, word] = 1.0
    onehot += rng.normal(0, 0.05, onehot.shape)
    return np.hstack([onehot, rng.uniform(-1, 1, (n, noise_dims))])


CHANNELS = [slice(0, 3), slice(3, None)]


def test_mixing_closed_form():
    # Sizes 3 and 5: one distribution expects 2 * 3 * 5 / 7 cross neighbours.
    assert mixing(30 / 7, 3, 5) == pytest.approx(1.0)
    assert mixing(3.0, 3, 5) == pytest.approx(3 * 7 / 30)


def test_cross_neighbours_by_hand():
    # 0 and 1 in a, 0.4 in b: both members of a are nearer 0.4 than each other.
    assert cross_neighbours(np.array([[0.0], [1.0]]), np.array([[0.4]])) == 2.0
    # 0 is as near -1 (in b) as 1 (in a): half a count; 1 is nearer 0.
    assert cross_neighbours(np.array([[0.0], [1.0]]), np.array([[-1.0]])) == 0.5


def test_pieces_of_one_context_distribution_are_joined():
    rng = np.random.default_rng(0)
    x = np.vstack([_contexts(rng, 12, 0), _contexts(rng, 8, 1)])
    labels = np.r_[np.zeros(6), np.ones(6), np.full(8, 2)].astype(int)  # word 0 split in two
    m = ContextRegrouping().fit(x, labels, [1, 1, 1], [False] * 3, CHANNELS)
    np.testing.assert_array_equal(m.labels_, np.r_[np.zeros(12), np.ones(8)])
    assert m.n_groups_ == 2 and m.joined_ == [(0, 1)]
    np.testing.assert_array_equal(m.framings_, [1, 1])


@pytest.mark.parametrize("seed", range(5))
def test_groups_that_one_channel_tells_apart_stay_apart_among_noisy_channels(seed):
    """Two adjacent boxes in a 2-D channel, beside 16 dimensions of noise (development
    seed 69: start boxes 0.4 apart, room noise in the speech channel)."""
    rng = np.random.default_rng(seed)
    box = np.vstack([rng.uniform([0, 0], [1, 1], (5, 2)), rng.uniform([0, 1.1], [1, 2.1], (5, 2))])
    x = np.hstack([box, rng.normal(size=(10, 16))])
    labels = np.repeat([0, 1], 5)
    m = ContextRegrouping().fit(x, labels, [0, 0], [False, False], [slice(0, 2), slice(2, None)])
    np.testing.assert_array_equal(m.labels_, labels)
    assert m.joined_ == []


def test_a_channel_where_every_demonstration_looks_the_same_mixes_fully():
    rng = np.random.default_rng(5)
    x = np.vstack([_contexts(rng, 10, 0), _contexts(rng, 6, 1)])
    x[:, 3:] = 0.0  # no gesture anywhere: ties everywhere in that channel
    m = ContextRegrouping().fit(
        x, np.repeat([0, 1, 2], [5, 5, 6]), [0, 0, 0], [False] * 3, CHANNELS
    )
    assert m.joined_ == [(0, 1)]


def test_contexts_that_say_nothing_join_nothing():
    """Every channel alike for all demonstrations (no context at all), or no other
    group to be set apart from: no evidence that two groups are one task."""
    labels = np.repeat([0, 1, 2], 4)
    m = ContextRegrouping().fit(np.zeros((12, 5)), labels, [0, 0, 0], [False] * 3, CHANNELS)
    assert m.joined_ == [] and m.n_groups_ == 3
    x = _contexts(np.random.default_rng(6), 8, 0)
    m = ContextRegrouping().fit(x, np.repeat([0, 1], 4), [0, 0], [False, False], CHANNELS)
    assert m.joined_ == []


@pytest.mark.parametrize(
    ("framings", "contact"), [([0, 1], [False, False]), ([0, 0], [True, False])]
)
def test_only_groups_of_one_framing_and_one_contact_are_joined(framings, contact):
    rng = np.random.default_rng(2)
    x = _contexts(rng, 10, 0)
    labels = np.repeat([0, 1], 5)
    m = ContextRegrouping().fit(x, labels, framings, contact, CHANNELS)
    np.testing.assert_array_equal(m.labels_, labels)


def test_ungrouped_stay_ungrouped_and_groups_are_numbered_by_first_member():
    rng = np.random.default_rng(3)
    x = np.vstack([_contexts(rng, 9, 1), _contexts(rng, 5, 2)])
    labels = np.array([-1, 2, 0, 2, 0, 2, 0, 2, -1, 1, 1, 1, 1, 1])
    m = ContextRegrouping().fit(x, labels, [0, 0, 0], [False] * 3, CHANNELS)
    assert m.labels_[0] == m.labels_[8] == -1
    assert len(set(m.labels_[1:8])) == 1 and m.labels_[1] == 0  # pieces 0 and 2 joined
    assert set(m.labels_[9:]) == {1}


def test_joining_does_not_depend_on_the_order_of_demonstrations():
    rng = np.random.default_rng(4)
    x = np.vstack([_contexts(rng, 10, 0), _contexts(rng, 10, 1)])
    labels = np.repeat([0, 1, 2, 3], 5)
    a = ContextRegrouping().fit(x, labels, [0, 0, 0, 0], [False] * 4, CHANNELS)
    assert a.joined_ == [(0, 1), (2, 3)]
    perm = rng.permutation(20)
    b = ContextRegrouping().fit(x[perm], labels[perm], [0, 0, 0, 0], [False] * 4, CHANNELS)
    same = a.labels_[:, None] == a.labels_[None, :]
    np.testing.assert_array_equal(
        same[np.ix_(perm, perm)], b.labels_[:, None] == b.labels_[None, :]
    )


def test_two_means_finds_two_clusters_whatever_the_order():
    rng = np.random.default_rng(7)
    pts = np.vstack([rng.normal(0, 0.01, (5, 2)), rng.normal([1, 0], 0.01, (4, 2))])
    second = two_means(pts)
    assert len(set(second[:5])) == 1 and len(set(second[5:])) == 1 and second[0] != second[5]
    perm = rng.permutation(9)
    again = two_means(pts[perm])
    same = second[:, None] == second[None, :]
    np.testing.assert_array_equal(same[np.ix_(perm, perm)], again[:, None] == again[None, :])
    assert not two_means(np.ones((4, 2))).any()  # one place: nothing to split


def test_end_separation_closed_form():
    # Parts {0, 0.2} and {1, 1.2} on a line: means 1 apart, RMS spread 0.1 each.
    ends = np.array([[0.0], [0.2], [1.0], [1.2]])
    assert end_separation(ends, np.array([False, False, True, True])) == pytest.approx(10.0)


def _pushes(rng, n, far, near, words):
    """End points of two pushes along one heading (object frame), and contexts."""
    ends = np.vstack([rng.normal([0, far], 0.02, (n, 2)), rng.normal([0, near], 0.02, (n, 2))])
    x = np.vstack([_contexts(rng, n, words[0]), _contexts(rng, n, words[1])])
    return ends, x


def _regroup(x, labels, ends, n_groups=1, **kw):
    return ContextRegrouping(**kw).fit(
        x, labels, [0] * n_groups, [True] * n_groups, CHANNELS, [ends]
    )


def test_a_group_that_ends_in_two_places_with_two_triggers_is_split():
    rng = np.random.default_rng(8)
    ends, x = _pushes(rng, 6, 0.85, 0.31, (0, 1))
    m = _regroup(x, np.zeros(12, int), ends)
    np.testing.assert_array_equal(m.labels_, np.repeat([0, 1], 6))
    assert m.split_ == [(0, 6, 6)] and m.joined_ == []
    (rule,) = m.split_rules_
    assert rule["rule"] == "ends" and rule["separation"] >= 5.0
    assert rule["separation"] == end_separation(ends, m.labels_ == 1)
    assert m.splits_of_ == [[rule], [rule]]
    paths = [np.vstack([np.zeros(2), e]) for e in ends]  # straight from the object
    m = ContextRegrouping().fit(x, np.zeros(12, int), [0], [True], CHANNELS, [ends], [paths])
    assert m.split_ == [(0, 6, 6)]


def test_one_trigger_or_one_place_or_small_parts_split_nothing():
    rng = np.random.default_rng(9)
    ends, x = _pushes(rng, 6, 0.85, 0.31, (0, 0))  # one word for both: one task
    assert _regroup(x, np.zeros(12, int), ends).split_ == []
    ends, x = _pushes(rng, 6, 0.85, 0.31, (0, 1))
    cloud = rng.uniform(-1, 1, (12, 2))  # ends spread over one region (a figure's)
    assert _regroup(x, np.zeros(12, int), cloud).split_ == []
    ends, x = _pushes(rng, 2, 0.85, 0.31, (0, 1))  # parts of two: below min_part
    assert _regroup(x, np.zeros(4, int), ends).split_ == []
    assert _regroup(x, np.zeros(4, int), ends, min_part=2).split_ == [(0, 2, 2)]


def _grid(x0: float, x1: float, nx: int) -> np.ndarray:
    """Cell centres of an ``nx`` x 2 grid over [x0, x1] x [0.5, 1.5]."""
    xs = np.linspace(x0, x1, 2 * nx + 1)[1::2]
    return np.array([(x, y) for y in (0.75, 1.25) for x in xs])


def _sides(rng, others_x=(-1.0, 1.0)):
    """A push split by the side its approach comes from: pieces 0 (8 objects left of
    x = 0) and 1 (8 right of it), one gesture for both; groups 2 and 3 have gestures
    of their own and 16 objects over ``others_x``, in the pieces' two rows and
    between their columns. Channels: object, gesture."""
    xs = np.linspace(*others_x, 17)[1::2] + (others_x[1] - others_x[0]) / 32
    others = np.array([(x, y) for y in (0.75, 1.25) for x in xs])
    obj = np.vstack([_grid(-1, 0, 4), _grid(0, 1, 4), others[0::2], others[1::2]])
    gesture = np.zeros((32, 3))
    gesture[np.arange(32), np.repeat([0, 0, 1, 2], 8)] = 1.0
    # One gesture class looks the same in every member (ties: full mixing), so only
    # the object channel, jittered, is under test.
    x = np.hstack([obj + rng.normal(0, 0.02, obj.shape), gesture])
    return x, np.repeat([0, 1, 2, 3], 8), [slice(0, 2), slice(2, 5)]


@pytest.mark.parametrize("seed", range(3))
def test_pieces_that_differ_only_by_a_side_effect_are_joined(seed):
    """The pieces do not mix in the object channel, but each still mixes there with
    the other groups: no trigger of its own. Their gesture is one they share."""
    x, labels, channels = _sides(np.random.default_rng(seed))
    m = ContextRegrouping().fit(x, labels, [1] * 4, [True] * 4, channels)
    assert m.joined_ == [(0, 1)] and m.n_groups_ == 3
    a, b, rest = (labels == 0), (labels == 1), labels >= 2
    blocks = [_standardised(x[:, c]) for c in channels]
    assert shared_trigger(blocks, a, b, 0.5) and not own_trigger(blocks, a, b, 0.5)
    assert own_trigger(blocks, labels == 2, labels == 3, 0.5)  # two gestures of their own
    assert not shared_trigger(blocks, a, rest, 0.5)


@pytest.mark.parametrize("seed", range(3))
def test_a_piece_set_apart_from_every_other_group_is_not_joined(seed):
    """Every other group's objects lie right of x = 0: the left piece's object
    region is a trigger of its own, whatever the gesture says."""
    x, labels, channels = _sides(np.random.default_rng(seed), others_x=(0.0, 1.0))
    m = ContextRegrouping().fit(x, labels, [1] * 4, [True] * 4, channels)
    assert m.joined_ == [] and m.n_groups_ == 4


def test_with_no_other_group_the_partner_is_what_a_trigger_sets_apart_from():
    x = np.r_[np.zeros(5), np.ones(5)][:, None] + np.random.default_rng(1).normal(0, 0.01, (10, 1))
    a = np.r_[np.ones(5, bool), np.zeros(5, bool)]
    assert own_trigger([x], a, ~a, 0.5) and not shared_trigger([x], a, ~a, 0.5)


@pytest.mark.parametrize(("others_x", "split"), [((-1.0, 1.0), False), ((2.0, 3.0), True)])
def test_a_split_needs_a_part_with_a_trigger_of_its_own(others_x, split):
    """A group ending in two places whose parts differ in a channel: it is split only
    if that channel also sets one part apart from the other groups (a figure whose
    end follows where the hand starts is entered at one of two corners)."""
    rng = np.random.default_rng(10)
    x, labels, channels = _sides(rng, others_x=others_x)
    x[:, 2:] = 0.0  # no gesture: the object channel alone tells the parts apart
    ends = np.vstack(
        [
            rng.normal([0, 1], 0.01, (8, 2)),
            rng.normal([1, 0], 0.01, (8, 2)),
            rng.normal(size=(16, 2)),
        ]
    )
    labels = np.where(labels == 1, 0, labels)  # pieces 0 and 1 as one group
    labels = np.where(labels > 1, labels - 1, labels)
    m = ContextRegrouping().fit(x, labels, [0] * 3, [False] * 3, channels, [ends])
    assert (m.split_ == [(0, 8, 8)]) is split


def _square_outline() -> np.ndarray:
    """A unit square from (0, 0), counter-clockwise, 40 points a side."""
    c = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]], float)
    return np.concatenate([np.linspace(a, b, 40) for a, b in itertools.pairwise(c)])


def _line(length: float, n: int = 50) -> np.ndarray:
    return np.column_stack([np.zeros(n), np.linspace(0.0, length, n)])


def _start_split(rng):
    """One reach split by where the hand starts: pieces 0 (starts left of x = 0) and
    1 (right of it) share an object box no other group uses; groups 2 and 3 have
    object boxes and starts of their own. Channels: object, start."""
    boxes = [
        ((-0.5, 2.0), (0.5, 2.5), 12),
        ((2.0, 0.0), (3.0, 1.0), 6),
        ((-3.0, 0.0), (-2.0, 1.0), 6),
    ]
    obj = np.vstack([rng.uniform(lo, hi, (n, 2)) for lo, hi, n in boxes])
    start = np.vstack(
        [
            rng.uniform((-1.0, -1.0), (0.0, -0.5), (6, 2)),
            rng.uniform((0.0, -1.0), (1.0, -0.5), (6, 2)),
            rng.uniform((2.0, -2.0), (3.0, -1.5), (12, 2)),
        ]
    )
    return np.hstack([obj, start]), np.repeat([0, 1, 2, 3], 6), [slice(0, 2), slice(2, 4)]


def _alike_pieces(value: float):
    """Pair similarities: ``value`` between pieces 0 and 1, 1 inside a group, -1 else."""
    g = np.repeat([0, 1, 2, 3], 6)
    w = np.where(g[:, None] == g[None, :], 1.0, -1.0)
    w[np.ix_(g == 0, g == 1)] = w[np.ix_(g == 1, g == 0)] = value
    return lambda f, rows, cols: w[np.ix_(rows, cols)]


@pytest.mark.parametrize("seed", range(3))
def test_pieces_alike_that_share_a_trigger_are_joined_whatever_their_starts(seed):
    """The start channel sets each piece apart from the others and from every other
    group (a trigger of its own, by the mixing alone); the object box they share
    and their movements, alike on average, join them. Unlike movements do not."""
    x, labels, channels = _start_split(np.random.default_rng(seed))
    blocks = [_standardised(x[:, c]) for c in channels]
    a, b = labels == 0, labels == 1
    assert shared_trigger(blocks, a, b, 0.5) and own_trigger(blocks, a, b, 0.5)
    fit = ContextRegrouping().fit
    assert fit(x, labels, [0] * 4, [False] * 4, channels).joined_ == []
    assert fit(x, labels, [0] * 4, [False] * 4, channels, alike=_alike_pieces(0.2)).joined_ == [
        (0, 1)
    ]
    assert fit(x, labels, [0] * 4, [False] * 4, channels, alike=_alike_pieces(-0.2)).joined_ == []


def test_alike_movements_never_join_back_a_split():
    """Pieces that one of the grouping's groups was split into stay apart."""
    rows = np.arange(4)
    overrule = _Overrule(lambda f, r, c: np.ones((len(r), len(c))), rows, [0, 1, 0])
    a, b = np.array([1, 1, 0, 0], bool), np.array([0, 0, 1, 1], bool)
    assert overrule([0], [1], 0, a, b) and not overrule([0], [2], 0, a, b)
    assert not overrule([1, 2], [0], 0, a, b)


def test_off_path_closed_form():
    """Pushes of 0.85 and 0.31 along one heading: the long one ends 0.54 beyond the
    short one's path, the short one on the long one's: ratio 0.54 / 0.54 = 1. A
    square entered at one of two corners ends at that corner, on the other's path."""
    paths = [_line(0.85)] * 3 + [_line(0.31)] * 3
    ends = np.array([p[-1] for p in paths])
    second = np.repeat([False, True], 3)
    assert off_path(ends, paths, second) == pytest.approx(1.0)
    outline = _square_outline()
    from_a, from_b = outline, np.roll(outline, 80, axis=0)  # entered at (0, 0) or (1, 1)
    paths = [from_a] * 3 + [from_b] * 3
    ends = np.array([p[-1] for p in paths])
    assert off_path(ends, paths, second) < 0.05


def test_a_figure_that_ends_where_it_was_entered_is_not_split_by_its_entry():
    """Two parts whose ends are two corners of one square and whose trigger channel
    tells them apart: with their paths, no split (each ends on the other's figure);
    with the ends alone, as before, a split."""
    rng = np.random.default_rng(11)
    outline = _square_outline()
    paths = [np.roll(outline, 80 * (i >= 6), axis=0) + rng.normal(0, 0.005, outline.shape)
             for i in range(12)]  # fmt: skip
    ends = np.array([p[-1] for p in paths])
    x = np.vstack([_contexts(rng, 6, 0), _contexts(rng, 6, 1)])
    labels = np.zeros(12, int)
    with_paths = ContextRegrouping().fit(x, labels, [0], [False], CHANNELS, [ends], [paths])
    assert with_paths.split_ == [] and with_paths.n_groups_ == 1
    ends_only = ContextRegrouping().fit(x, labels, [0], [False], CHANNELS, [ends])
    assert ends_only.split_ == [(0, 6, 6)]


def test_end_gap_closed_form():
    """Pushes of 0.85 and 0.31 along one heading: mean ends 0.54 apart, path lengths
    0.85 (three) and 0.31 (three): median 0.58."""
    paths = [_line(0.85)] * 3 + [_line(0.31)] * 3
    ends = np.array([p[-1] for p in paths])
    second = np.repeat([False, True], 3)
    assert end_gap(ends, paths, second) == pytest.approx(0.54 / 0.58)


def test_a_reach_whose_ends_differ_by_noise_alone_is_not_split():
    """Every reach ends on its target within 0.1 mm: two-means still finds two
    "places" far apart in units of their tiny spread, and the parts' contexts
    differ (two triggers, as a chance split of one task's demonstrations can
    look). Over a path of 2 m the gap is nothing: no split, neither by end nor by
    route (the two bundles of paths are as far apart, a ratio above 4 as well).
    Scaled up to 20 cm apart, the same ends are split."""
    rng = np.random.default_rng(12)
    target = np.array([-1.8, 2.0])
    origin = target + np.array([2.0, 0.0])  # each path a 2 m reach
    ends = target + np.vstack([rng.normal(0, 1e-5, (6, 2)), rng.normal(1e-4, 1e-5, (6, 2))])
    paths = [np.linspace(origin, e, 60) for e in ends]
    x = np.vstack([_contexts(rng, 6, 0), _contexts(rng, 6, 1)])
    labels = np.zeros(12, int)
    assert end_separation(ends, two_means(ends)) > 8
    m = ContextRegrouping().fit(x, labels, [0], [False], CHANNELS, [ends], [paths])
    assert m.split_ == [] and m.n_groups_ == 1
    far = target + (ends - target) * 2000  # the same two clusters, 0.2 m apart
    paths = [np.linspace(origin, e, 60) for e in far]
    m = ContextRegrouping().fit(x, labels, [0], [False], CHANNELS, [far], [paths])
    assert m.split_ == [(0, 6, 6)]


def _circle(radius: float, phase: float = 0.0, laps: float = 1.5, n: int = 270) -> np.ndarray:
    """A circle about the origin, drawn from ``phase`` for ``laps`` laps."""
    a = phase + np.linspace(0.0, 2 * np.pi * laps, n)
    return radius * np.c_[np.cos(a), np.sin(a)]


def test_path_distances_against_brute_force():
    """Median nearest-state distance both ways, averaged: against cdist on every
    state (``max_queries`` large), and on the evenly picked states."""
    from scipy.spatial.distance import cdist

    rng = np.random.default_rng(20)
    paths = [rng.normal(0, 1, (n, 2)).cumsum(0) * 0.05 for n in (30, 47, 12, 80)]

    def brute(q):
        d = np.array([[np.median(cdist(a, b).min(1)) for b in paths] for a in q])
        np.fill_diagonal(d, 0.0)
        return (d + d.T) / 2

    np.testing.assert_allclose(path_distances(paths, max_queries=100), brute(paths), rtol=1e-12)
    picks = [p[np.unique(np.linspace(0, len(p) - 1, 16).astype(int))] for p in paths]
    d = np.array([[np.median(cdist(a, b).min(1)) for b in paths] for a in picks])
    np.fill_diagonal(d, 0.0)
    np.testing.assert_allclose(path_distances(paths, max_queries=16), (d + d.T) / 2, rtol=1e-12)


def test_path_separation_closed_form_for_concentric_circles():
    """Circles about one centre, sampled at the same angles: a state's nearest state
    on another circle lies on its radius, so a path distance is the difference of
    radii. Radii 1, 1.01, 1.02 and 1.5, 1.51, 1.52: inside medians 0.01, across
    0.5 (median of 0.48-0.52): ratio 50, whatever the phase each is drawn from."""
    radii = [1.0, 1.01, 1.02, 1.5, 1.51, 1.52]
    paths = [_circle(r, laps=1.0, n=360)[:-1] for r in radii]
    d = path_distances(paths, max_queries=360)
    np.testing.assert_allclose(d, np.abs(np.subtract.outer(radii, radii)), atol=1e-12)
    second = two_medoids(d)
    assert second[0] != second[3] and len(set(second[:3])) == 1 and len(set(second[3:])) == 1
    assert path_separation(d, second) == pytest.approx(50.0)


def test_two_medoids_does_not_depend_on_the_order():
    rng = np.random.default_rng(21)
    pts = np.vstack([rng.normal(0, 0.3, (6, 2)), rng.normal([1, 0], 0.3, (5, 2))])
    d = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    second = two_medoids(d)
    perm = rng.permutation(11)
    again = two_medoids(d[np.ix_(perm, perm)])
    same = second[:, None] == second[None, :]
    np.testing.assert_array_equal(same[np.ix_(perm, perm)], again[:, None] == again[None, :])


def test_paths_of_one_state_are_not_split_by_route():
    """Six "paths" of one state each, in two places (a route ratio of 14 without the
    guard): no route to compare (the median path length is 0), so no split by
    route; the end split, at its own ratio of 5, decides such a group."""
    points = np.array([[0, 0], [0, 0.1], [0.1, 0], [1, 1], [1, 1.1], [1.1, 1]], float)
    assert ContextRegrouping()._two_routes([p[None] for p in points]) is None


def _two_circle_tasks(rng, inner: float, words=(0, 1), n: int = 6):
    """Cw circles about the origin of radius 0.48 and ``inner`` (development seed 57:
    0.48 and 0.27), each from a random phase with the body's jitter: their
    directions agree wherever they come close and their ends lie anywhere on them."""
    paths = [
        _circle(r, rng.uniform(0, 2 * np.pi)) + rng.normal(0, 0.003, (270, 2))
        for r in [0.48] * n + [inner] * n
    ]
    x = np.vstack([_contexts(rng, n, words[0]), _contexts(rng, n, words[1])])
    return paths, np.array([p[-1] for p in paths]), x


def test_concentric_circles_with_two_triggers_are_split_by_route():
    rng = np.random.default_rng(22)
    paths, ends, x = _two_circle_tasks(rng, 0.27)
    labels = np.zeros(12, int)
    fit = ContextRegrouping().fit
    m = fit(x, labels, [0], [False], CHANNELS, [ends], [paths])
    np.testing.assert_array_equal(m.labels_, np.repeat([0, 1], 6))
    assert m.split_ == [(0, 6, 6)]
    assert m.split_rules_[0]["rule"] == "route" and m.split_rules_[0]["separation"] >= 4.0
    assert m.splits_of_ == [m.split_rules_] * 2
    off = ContextRegrouping(path_separation=None).fit
    assert off(x, labels, [0], [False], CHANNELS, [ends], [paths]).split_ == []
    # The ends alone say nothing: they lie anywhere on the two circles.
    assert fit(x, labels, [0], [False], CHANNELS, [ends]).split_ == []


def test_one_circle_or_one_trigger_is_not_split_by_route():
    rng = np.random.default_rng(23)
    paths, ends, x = _two_circle_tasks(rng, 0.48)  # one circle, two words: one route
    labels = np.zeros(12, int)
    assert ContextRegrouping().fit(x, labels, [0], [False], CHANNELS, [ends], [paths]).split_ == []
    paths, ends, x = _two_circle_tasks(rng, 0.27, words=(0, 0))  # two routes, one word
    assert ContextRegrouping().fit(x, labels, [0], [False], CHANNELS, [ends], [paths]).split_ == []


def test_reaches_to_one_target_from_two_start_regions_are_not_split_by_route():
    """Reaches to one fixed target from starts left and right of it (a start box
    split in two, as the start channel then tells the parts apart: reporting seed
    1007): two clear routes, but every movement ends in one place, so no split.
    The same routes ending 5 % of their length apart are two routes."""
    rng = np.random.default_rng(24)
    target = np.array([0.5, 1.5])
    starts = np.vstack(
        [rng.normal([-0.5, 0.5], 0.03, (6, 2)), rng.normal([1.5, 0.5], 0.03, (6, 2))]
    )
    paths = [np.linspace(s, target, 90) + rng.normal(0, 1e-4, (90, 2)) for s in starts]
    ends = np.array([p[-1] for p in paths])
    x = np.vstack([_contexts(rng, 6, 0), _contexts(rng, 6, 1)])
    m = ContextRegrouping().fit(x, np.zeros(12, int), [0], [False], CHANNELS, [ends], [paths])
    assert m.split_ == [] and m.n_groups_ == 1
    spread = [np.linspace(s, target + rng.normal(0, 0.05 * 1.4, 2), 90) for s in starts]
    found = ContextRegrouping()._two_routes(spread)
    assert found is not None
    second, separation = found
    assert len(set(second[:6])) == 1 and second[0] != second[6] and separation >= 4


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), True, "0.5"])
def test_bad_min_mixing_is_refused_when_the_learner_is_built(bad):
    with pytest.raises(ValueError, match="min_mixing"):
        make_learner("default", ("robot",), 0, min_mixing=bad)
    with pytest.raises(ValueError, match="end_separation"):
        make_learner("default", ("robot",), 0, end_separation=bad)
    with pytest.raises(ValueError, match="path_separation"):
        make_learner("default", ("robot",), 0, path_separation=bad)


@pytest.mark.parametrize("bad", [1, 0, 2.5, True])
def test_bad_split_min_part_is_refused(bad):
    with pytest.raises(ValueError, match="min_part"):
        make_learner("default", ("robot",), 0, split_min_part=bad)


def test_the_paper_learner_does_not_regroup_and_the_default_can_turn_it_off():
    assert make_learner("paper", ("robot",), 0).regroup is None
    assert make_learner("default", ("robot",), 0, regroup=False).regroup is None
    assert make_learner("default", ("robot",), 0).regroup.min_mixing == 0.5


@pytest.mark.slow
def test_a_lasa_shape_split_by_its_two_routes_is_joined_end_to_end():
    """Development seed 44 of ``gavagai generate``: task 7-lasa draws Multi_Models_2,
    whose human demonstrations take two routes; the grouping splits it 4 + 3, the
    context (one word for both pieces) joins it, and nothing else changes."""
    from gavagai.experiment import collect, gesture_prototype_episode, learn, speech_episode
    from gavagai.teacher.generate import random_spec

    spec = random_spec(44)
    data = collect(spec)
    args = (spec, data.demos, data.tests, "default", speech_episode(spec))
    on = learn(*args, gesture_prototype_episode(spec)).learner
    off = learn(*args, gesture_prototype_episode(spec), regroup=False).learner
    lasa = np.array([ep.task == "7-lasa" for ep in data.demos])
    assert len(set(off.labels_[lasa])) == 2
    assert len(set(on.labels_[lasa])) == 1 and on.labels_[lasa][0] >= 0
    assert set(on.labels_[~lasa]).isdisjoint(on.labels_[lasa])
    assert len(on.regroup_.joined_) == 1 and on.n_groups_ == off.n_groups_ - 1
    same = off.labels_[:, None] == off.labels_[None, :]
    np.testing.assert_array_equal(
        same[np.ix_(~lasa, ~lasa)],
        (on.labels_[:, None] == on.labels_[None, :])[np.ix_(~lasa, ~lasa)],
    )


@pytest.mark.slow
def test_a_reach_split_by_its_starts_is_joined_end_to_end():
    """Development seed 76 of ``gavagai generate``: 6-reach (an object box triggers a
    reach to a fixed point) is split 6 + 3 by where the hand starts. The start
    channel, which holds the start seen from the object too, sets each piece apart;
    the object box they share and movements alike on average join them."""
    from gavagai.experiment import collect, gesture_prototype_episode, learn, speech_episode
    from gavagai.teacher.generate import random_spec

    spec = random_spec(76)
    data = collect(spec)
    args = (spec, data.demos, data.tests, "default", speech_episode(spec))
    on = learn(*args, gesture_prototype_episode(spec)).learner
    reach = np.array([ep.task == "6-reach" for ep in data.demos])
    assert len(set(on.grouping_.labels_[reach])) == 2
    assert len(set(on.labels_[reach])) == 1 and on.labels_[reach][0] >= 0
    assert set(on.labels_[~reach]).isdisjoint(on.labels_[reach])
    assert on.regroup_.split_ == [] and len(on.regroup_.joined_) == 1


@pytest.mark.slow
def test_a_push_split_by_its_approach_side_is_joined_end_to_end():
    """exp2_beyond, seed 1, 10 demonstrations per task: the grouping splits 6-push 6 + 4
    by the side its approach comes from (the object lies left or right of the hand
    start, so the pieces do not mix in the object channel); one gesture triggers both."""
    import dataclasses

    from gavagai.experiment import collect, gesture_prototype_episode, learn, speech_episode
    from gavagai.teacher.spec import load_spec

    spec = dataclasses.replace(load_spec(EXPERIMENTS / "exp2_beyond.toml"), seed=1)
    spec = dataclasses.replace(spec, demos_per_task=10)
    data = collect(spec)
    args = (spec, data.demos, data.tests, "default", speech_episode(spec))
    on = learn(*args, gesture_prototype_episode(spec)).learner
    task = np.array([ep.task for ep in data.demos])
    push = task == "6-push"
    assert len(set(on.grouping_.labels_[push])) == 2
    assert len(set(on.labels_[push])) == 1 and set(task[on.labels_ == on.labels_[push][0]]) == {
        "6-push"
    }
    assert on.regroup_.joined_ and on.regroup_.split_ == []


@pytest.mark.slow
def test_a_square_entered_at_one_of_two_corners_stays_whole_end_to_end():
    """exp1, seed 1, 40 demonstrations per task: task d (a small square at the object,
    two laps) ends at the corner it was entered at, one of two as the object lies
    from the hand start; its object box tells the two parts apart and is set apart
    from the other tasks' objects. Each part ends on the other part's square."""
    import dataclasses

    from gavagai.experiment import collect, gesture_prototype_episode, learn, speech_episode
    from gavagai.teacher.spec import load_spec

    spec = dataclasses.replace(load_spec(EXPERIMENTS / "exp1.toml"), seed=1, demos_per_task=40)
    data = collect(spec)
    args = (spec, data.demos, data.tests, "default", speech_episode(spec))
    learner = learn(*args, gesture_prototype_episode(spec)).learner
    d = np.array([ep.task == "d" for ep in data.demos])
    assert len(set(learner.labels_[d])) == 1 and learner.labels_[d][0] >= 0
    assert learner.regroup_.split_ == []


@pytest.mark.slow
def test_two_pushes_that_stop_at_different_distances_are_split_end_to_end():
    """Development seed 8: pushes "away" of 0.85 and 0.31 units, both object-framed,
    one triggered by a word and one by a gesture. Their directions agree wherever
    they come close, so the grouping merges them; their ends and triggers differ."""
    from gavagai.experiment import collect, gesture_prototype_episode, learn, speech_episode
    from gavagai.teacher.generate import random_spec

    spec = random_spec(8)
    data = collect(spec)
    args = (spec, data.demos, data.tests, "default", speech_episode(spec))
    on = learn(*args, gesture_prototype_episode(spec)).learner
    off = learn(*args, gesture_prototype_episode(spec), regroup=False).learner
    task = np.array([ep.task for ep in data.demos])
    pushes = np.isin(task, ["1-push", "2-push"])
    assert len(set(off.labels_[pushes])) == 1
    for name in ("1-push", "2-push"):
        group = set(on.labels_[task == name])
        assert len(group) == 1 and set(task[on.labels_ == group.pop()]) == {name}
    assert len(on.regroup_.split_) == 1 and on.regroup_.joined_ == []


def test_the_report_says_which_groups_were_joined_or_split():
    from types import SimpleNamespace

    from gavagai.evaluation.report import _groups, _groups_markdown

    # The grouping found groups 0 (demos 0-3) and 1 (4-5) and 2 (6-7); the regrouping
    # split group 0 in two and joined 1 and 2.
    learner = SimpleNamespace(
        labels_=np.array([0, 0, 1, 1, 2, 2, 2, 2]),
        n_groups_=3,
        group_framings_=["object", "object", "start"],
        grouping_=SimpleNamespace(labels_=np.array([0, 0, 0, 0, 1, 1, 2, 2])),
        regroup_=object(),
    )
    demos = [SimpleNamespace(id=f"d{i}", task="t") for i in range(8)]
    out = _groups(SimpleNamespace(learner=learner), demos)
    assert [(g.pieces, g.split) for g in out] == [(1, True), (1, True), (2, False)]
    # With the rule of the split, a member marked as moved in by reassignment (d1)
    # and one adopted (d7, which the grouping left out): neither counts as a piece
    # joined (with d7, group 2 would count the grouping's "-1" as a third piece).
    learner.grouping_.labels_ = np.array([0, 0, 0, 0, 1, 1, 2, -1])
    learner.reassigned_, learner.adopted_ = np.array([1]), np.array([7])
    rule = {"rule": "route", "separation": 6.4412}
    learner.regroup_ = SimpleNamespace(splits_of_=[[rule], [rule], []])
    out = _groups(SimpleNamespace(learner=learner), demos)
    assert [(g.pieces, g.split) for g in out] == [(1, True), (1, True), (2, False)]
    assert out[0].split_by == [{"rule": "route", "separation": 6.441}] and out[2].split_by == []
    assert [(g.reassigned, g.adopted) for g in out] == [(["d1"], []), ([], []), ([], ["d7"])]
    text = "\n".join(_groups_markdown("default", [g.to_json() for g in out]))
    assert "0 (split by context: route, separation 6.44)" in text
    assert "d1 (t moved in)" in text and "d7 (t adopted)" in text and "d6 (t)," in text
    learner.regroup_ = None
    assert [(g.pieces, g.split) for g in _groups(SimpleNamespace(learner=learner), demos)] == [
        (1, False)
    ] * 3
