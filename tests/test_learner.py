"""Learners: blind to labels, invariant to demonstration order and context layout."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from gavagai.experiment import demonstrations
from gavagai.learning.presets import SPEECH_PROTOTYPES, make_learner
from gavagai.perception.context import ContextEncoder

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def contexts(exp1_episodes, exp1_speech_episode, exp1_spec):
    exp1_spec_framings = exp1_spec.framings
    demos, tests = exp1_episodes
    out = {}
    for variant in ("default", "paper"):
        enc = ContextEncoder(SPEECH_PROTOTYPES[variant], 3, exp1_spec_framings, 0)
        enc.fit(exp1_speech_episode, 22050)
        out[variant] = enc.transform(demos), enc.transform(tests)
    return out


def fit(variant, cd, demos, framings=("robot", "object", "robot+object")):
    return make_learner(variant, framings, 0).fit(cd, demonstrations(demos))


def partition(labels):
    return {frozenset(np.flatnonzero(labels == g)) for g in set(labels.tolist()) if g >= 0}


@pytest.mark.parametrize("variant", ["default", "paper"])
def test_learning_never_reads_task_labels(exp1_episodes, contexts, variant):
    demos, _ = exp1_episodes
    cd, ct = contexts[variant]
    a = fit(variant, cd, demos)
    scrambled = copy.deepcopy(demos)
    for ep in scrambled:
        ep.task = "unknown"
    b = fit(variant, cd, scrambled)
    np.testing.assert_array_equal(a.labels_, b.labels_)
    np.testing.assert_array_equal(a.select(ct), b.select(ct))
    assert a.group_framings_ == b.group_framings_


@pytest.mark.parametrize("variant", ["default", "paper"])
def test_grouping_does_not_depend_on_demonstration_order(exp1_episodes, contexts, variant):
    demos, _ = exp1_episodes
    cd, ct = contexts[variant]
    a = fit(variant, cd, demos)
    perm = np.random.default_rng(1).permutation(len(demos))
    b = fit(variant, cd[perm], [demos[i] for i in perm])
    assert partition(a.labels_) == {frozenset(perm[list(s)]) for s in partition(b.labels_)}
    # The same tests select the same demonstrations' group.
    ga = [frozenset(np.flatnonzero(a.labels_ == g)) for g in a.select(ct)]
    gb = [frozenset(perm[np.flatnonzero(b.labels_ == g)]) for g in b.select(ct)]
    assert ga == gb


@pytest.mark.parametrize("variant", ["default", "paper"])
def test_permuting_context_dimensions_changes_nothing(exp1_episodes, contexts, variant):
    """No code path knows which dimension is speech: only the context vector counts."""
    demos, _ = exp1_episodes
    cd, ct = contexts[variant]
    a = fit(variant, cd, demos)
    perm = np.random.default_rng(2).permutation(cd.shape[1])
    b = fit(variant, cd[:, perm], demos)
    np.testing.assert_array_equal(a.labels_, b.labels_)
    np.testing.assert_array_equal(a.select(ct), b.select(ct[:, perm]))


def test_default_selects_better_than_paper_on_same_groups(exp1_episodes, contexts):
    """Both selectors on the true groups (via the paper's grouping of seed 0)."""
    demos, tests = exp1_episodes
    truth = np.array([d.task for d in demos])
    acc = {}
    for variant in ("default", "paper"):
        cd, ct = contexts[variant]
        L = fit(variant, cd, demos)
        task_of = {g: truth[L.labels_ == g][0] for g in range(L.n_groups_)}
        acc[variant] = np.mean(
            [task_of[g] == t.task for g, t in zip(L.select(ct), tests, strict=True)]
        )
    assert acc["default"] >= 0.95
    assert acc["default"] >= acc["paper"]
