"""The default learner's perception: prototypes from what it perceived, so unseen kinds stay apart.

Gestures of LASA shapes outside the independent prototype episode (the paper
learner's fixed prototypes) are made as the teacher makes them; the default
encoder is fitted on four "demonstration" gestures of each shape of a pair and
projects four other gestures of each. The bound: each shape's projections fit
in a ball about their centre of radius the largest member-to-centre distance
(the within-class spread); the two balls must not overlap (distance of the
centres > sum of the radii), so a linear rule tells the shapes apart.

That ratio is scale-free, so it does not see the collapse the issue saw: with
the fixed prototypes the same pairs are apart by the ratio (measured 2.0-13.5)
but every feature of every gesture is small (largest 0.09-0.37: "far from all
prototypes"), so "no gesture" points drawn in the unit cube swamp them. The
default's width (the largest nearest-neighbour distance among the perceived
gestures) puts a new gesture of a demonstrated kind within about one width of a
prototype: its largest feature is >= exp(-1) (measured 0.40-0.88; fixed: 31 of 32 below).
"""

from __future__ import annotations

import numpy as np
import pytest

from gavagai.experiment import gesture_prototype_episode
from gavagai.learning.presets import default_encoder
from gavagai.perception.projector import PrototypeProjector, gesture_features
from gavagai.teacher.demos import make_gesture
from gavagai.teacher.spec import load_spec

#: Pairs of shapes none of which is in experiment 2's independent gesture episode.
PAIRS = [("Snake", "Worm"), ("Zshape", "NShape"), ("Spoon", "Sharpc"), ("Sine", "heee")]


def gestures(shape: str, seed: int, n: int = 4) -> list[np.ndarray]:
    rng = np.random.default_rng([seed, sum(map(ord, shape))])
    return [make_gesture(shape, rng) for _ in range(n)]


def separation(za: np.ndarray, zb: np.ndarray) -> float:
    """Distance of the centres over the sum of the within-class radii (> 1: apart)."""
    ca, cb = za.mean(0), zb.mean(0)
    ra = np.linalg.norm(za - ca, axis=1).max()
    rb = np.linalg.norm(zb - cb, axis=1).max()
    return float(np.linalg.norm(ca - cb) / (ra + rb + 1e-300))


def noise_waves(n: int = 4, rate: int = 16000) -> list[np.ndarray]:
    rng = np.random.default_rng(0)
    return [0.01 * rng.standard_normal(rate // 2) for _ in range(n)]


def exp2_fixed_shapes() -> set[str]:
    spec = load_spec("experiments/exp2.toml")
    from gavagai.teacher.lasa import lasa_shapes

    used = {t.gesture for t in spec.tasks if t.gesture}
    return set([s for s in lasa_shapes() if s not in used][:10])


@pytest.mark.parametrize(("a", "b"), PAIRS)
def test_unseen_gestures_stay_apart_in_the_default_projection(a, b):
    assert not {a, b} & exp2_fixed_shapes()
    demo_a, demo_b = gestures(a, 0), gestures(b, 0)
    enc = default_encoder(("robot",), 0).fit(noise_waves(), 16000, demo_a + demo_b)
    project = lambda gs: enc.gesture_.transform([gesture_features(g) for g in gs])  # noqa: E731
    za, zb = project(gestures(a, 1)), project(gestures(b, 1))
    assert separation(za, zb) > 1.0, (a, b, separation(za, zb))
    assert np.all(np.vstack([za, zb]).max(axis=1) >= np.exp(-1))
    # Held-out gestures: their nearest demonstration gesture is of their own shape.
    zd = project(demo_a + demo_b)
    truth = np.array([0] * len(demo_a) + [1] * len(demo_b))
    for z, k in ((za, 0), (zb, 1)):
        nearest = np.argmin(np.linalg.norm(z[:, None] - zd[None], axis=-1), axis=1)
        assert np.all(truth[nearest] == k)
    # A still hand ("no gesture") is apart from both shapes too.
    still = project([np.zeros((1, 2))])
    assert separation(still, za) > 1.0 and separation(still, zb) > 1.0


def test_the_fixed_prototypes_leave_unseen_gestures_far_from_all_prototypes():
    """The kernel bound can fail: the paper learner's 3 prototypes on the independent episode."""
    spec = load_spec("experiments/exp2.toml")
    proj = PrototypeProjector(3, random_state=0).fit(
        [gesture_features(g) for g in gesture_prototype_episode(spec)]
    )
    near = []
    for a, b in PAIRS:
        z = proj.transform([gesture_features(g) for g in gestures(a, 1) + gestures(b, 1)])
        near += (z.max(axis=1) >= np.exp(-1)).tolist()
    # measured: 1 gesture of 32 (a Worm at 0.37); the default: all 32
    assert np.mean(near) < 0.5


@pytest.fixture(scope="module")
def exp2_episodes():
    from gavagai.teacher.demos import make_episodes

    return make_episodes(load_spec("experiments/exp2.toml"))


def fit_default(demos):
    spec = load_spec("experiments/exp2.toml")
    return default_encoder(spec.framings, 0).fit(
        [ep.audio for ep in demos],
        demos[0].sample_rate,
        [ep.gesture for ep in demos if ep.gesture is not None],
    )


@pytest.mark.slow
def test_default_perception_is_blind_to_labels_and_fitted_on_demonstrations(exp2_episodes):
    import copy

    demos, tests = exp2_episodes
    enc = fit_default(demos)
    n_gestures = sum(ep.gesture is not None for ep in demos)
    # every perceived gesture is a prototype (16 is an upper bound); no test is
    assert len(enc.gesture_.prototypes_) == n_gestures == 8
    assert len(enc.speech_.prototypes_) == 16
    scrambled = copy.deepcopy(demos)
    for ep in scrambled:
        ep.task = "unknown"
    other = fit_default(scrambled)
    np.testing.assert_array_equal(enc.transform(demos), other.transform(scrambled))
    np.testing.assert_array_equal(enc.transform(tests), other.transform(tests))
    # "no gesture" is one point (a still hand), whatever the episode
    cols = [i for i, n in enumerate(enc.names_) if n.startswith("gesture.")]
    z = enc.transform(demos + tests)[:, cols]
    none = [i for i, ep in enumerate(demos + tests) if ep.gesture is None]
    np.testing.assert_array_equal(z[none], np.repeat(z[none[:1]], len(none), axis=0))
    # and every gesture made is nearer a prototype than the still hand is (measured:
    # seed 0: gestures' largest feature 0.35-1, the still hand's 7e-7)
    made = [i for i, ep in enumerate(demos + tests) if ep.gesture is not None]
    assert z[made].max(axis=1).min() > 100 * z[none[0]].max()
