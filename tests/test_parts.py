"""The learner's extension points: parts, presets, context channels, blindness by type."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from gavagai.experiment import learn
from gavagai.learning.grouping import DefaultGrouping, PaperGrouping
from gavagai.learning.policy import PolicyRecipe
from gavagai.learning.presets import (
    LEARNERS,
    default_perceive,
    get_learner,
    make_learner,
    register_learner,
)
from gavagai.learning.selection import DiscriminantSelector, GaussianSelector
from gavagai.perception.channels import CHANNELS, Observation
from gavagai.perception.context import ContextEncoder


def test_presets_are_parts():
    paper = make_learner("paper", ("robot", "object"), 3)
    assert paper.similarity.symmetrize == "min" and paper.similarity.max_gap is None
    assert isinstance(paper.grouping, PaperGrouping)
    assert isinstance(paper.selector, GaussianSelector)
    assert paper.policy == PolicyRecipe.paper()
    default = make_learner("default", ("robot", "object"), 3, reg=0.1, theta=0.4)
    assert default.similarity.symmetrize == "max" and default.similarity.max_gap == 0.5
    assert isinstance(default.grouping, DefaultGrouping) and default.grouping.theta == 0.4
    assert isinstance(default.selector, DiscriminantSelector)
    assert default.policy.reg == 0.1 and default.policy.trim_rest


@pytest.mark.parametrize("param", ["reg", "max_gap", "duration_margin", "colour"])
def test_a_parameter_a_learner_does_not_use_is_refused(param):
    """The paper's learner has no ridge, gap or margin: setting one is an error,
    not a silent no-op (it used to be ignored)."""
    assert param not in get_learner("paper").params()
    with pytest.raises(TypeError, match=param):
        make_learner("paper", ("robot",), 0, **{param: 0.1})


@pytest.mark.parametrize(
    ("params", "match"),
    [
        ({"reg": -1.0}, "reg"),
        ({"n_neighbors": 0}, "n_neighbors"),
        ({"max_gap": 0.0}, "max_gap"),
        ({"duration_margin": 0.0}, "duration_margin"),
        ({"policy": "other"}, "policy"),
    ],
)
def test_bad_values_are_refused_when_the_learner_is_built(params, match):
    with pytest.raises(ValueError, match=match):
        make_learner("default", ("robot",), 0, **params)


def test_every_default_parameter_is_documented_in_the_sweep_docs():
    text = open("docs/sweeps.md", encoding="utf-8").read()
    for name in get_learner("default").params():
        assert f"`{name}`" in text, name


@pytest.fixture
def spy_learner():
    """A learner registered from this file that records what perception was given."""
    seen = {}

    def perceive(framings, seed, demos, tests, speech_waves, gesture_episode):
        seen["demos"], seen["tests"] = list(demos), list(tests)
        return default_perceive(framings, seed, demos, tests, speech_waves, gesture_episode)

    @register_learner("spy", "the default learner, recording its inputs", perceive)
    def spy(framings, random_state=None) -> object:
        return make_learner("default", framings, random_state)

    yield seen
    del LEARNERS["spy"]


@pytest.mark.slow
def test_perception_and_learning_get_no_task_field(exp1_spec, exp1_episodes, spy_learner):
    """Blindness to labels holds by type: perception receives Observations, which
    have no task field, and the learner Demonstration records, which have none."""
    demos, tests = exp1_episodes
    result = learn(exp1_spec, demos, tests, "spy", [demos[0].audio], None)
    for obs in [*spy_learner["demos"], *spy_learner["tests"]]:
        assert type(obs) is Observation
    fields = {f.name for f in dataclasses.fields(Observation)}
    assert "task" not in fields and "path_xy" not in fields
    assert result.learner.n_groups_ >= 1


def _obs(i, obj, start):
    rng = np.random.default_rng(i)
    return Observation(
        f"o{i}", np.array(obj, float), np.array(start, float), rng.normal(0, 0.1, 4000), 16000
    )


@pytest.fixture
def distance_channel():
    """A new context channel registered from this file alone: the distance from
    the hand's start to the object (one column)."""

    class Distance:
        names_ = ("start-object.distance",)

        def fit(self, reference):
            return self

        def transform(self, observations):
            return np.array([[np.linalg.norm(o.object - o.start)] for o in observations])

    CHANNELS.add("distance", "how far the hand starts from the object")(lambda enc, ref: Distance())
    yield
    CHANNELS.remove("distance")


def test_a_channel_registered_from_a_test_reaches_the_context(distance_channel):
    obs = [_obs(i, (1.0, 0.0), (1.0, 2.0 + i)) for i in range(3)]
    enc = ContextEncoder(2, 2, ("robot", "object")).fit([o.audio for o in obs], 16000)
    cols = enc.columns_["distance"]
    assert enc.names_[cols] == ["start-object.distance"]
    z = enc.transform(obs)
    np.testing.assert_allclose(z[:, cols].ravel(), [2.0, 3.0, 4.0])
    assert list(enc.columns_) == ["object", "start", "speech", "distance"]


def test_columns_partition_the_context_in_registration_order():
    obs = [_obs(i, (1.0, 0.5 * i), (0.0, 1.0)) for i in range(4)]
    enc = ContextEncoder(3, 3, ("robot", "object", "robot+object"), 0)
    gestures = [np.c_[np.arange(9.0), np.arange(9.0) ** k] for k in (1, 2, 3)]
    enc.fit([o.audio for o in obs], 16000, gestures)
    spans = list(enc.columns_.values())
    assert spans[0].start == 0 and spans[-1].stop == len(enc.names_)
    assert all(a.stop == b.start for a, b in itertools.pairwise(spans))
    assert list(enc.columns_) == [c for c in CHANNELS.names() if c in enc.columns_]
    assert "gesture" in enc.columns_
    assert "gesture" not in ContextEncoder(3, 3).fit([o.audio for o in obs], 16000).columns_
