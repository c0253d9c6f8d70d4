"""The loader refuses what the arm cannot do: figures out of reach, rates, voices."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from gavagai.body import units
from gavagai.errors import InputError
from gavagai.teacher import workspace
from gavagai.teacher.demos import _whole_periods, make_episodes
from gavagai.teacher.spec import load_spec
from tests.test_spec import BASE, write

ROOT = Path(__file__).resolve().parents[1]


def test_reachable_is_where_the_body_places_the_hand():
    """The loader's check is the body's: Physics.reachable (box and inverse kinematics)."""
    from gavagai.body.physics import Physics

    physics = Physics.load()
    rng = np.random.default_rng(0)
    pts = rng.uniform(-6, 6, (300, 2))  # the workspace and around it
    ours = workspace.reachable(pts)
    assert 0.2 < ours.mean() < 0.8  # the sample tests both answers
    np.testing.assert_array_equal(ours, [physics.reachable(p) for p in pts])


def test_the_guaranteed_box_is_reachable_and_far_points_are_not():
    x0, x1, y0, y1 = units.reachable_box()
    xs, ys = np.meshgrid(np.linspace(x0, x1, 15), np.linspace(y0, y1, 15))
    assert workspace.reachable(np.column_stack([xs.ravel(), ys.ravel()])).all()
    assert not workspace.reachable(np.array([[40.0, 0.0], [np.nan, 0.0], [0.25, 6.5]])).any()


OUT_OF_REACH = [
    (
        "object = { x = [-1.0, -0.25], y = [-1.25, -0.5] }",
        "object = { x = [50.0, 60.0], y = [-1.25, -0.5] }",
        "tasks[1].object",
    ),
    (
        'response = { kind = "circle", center = "object", radius = 0.5 }',
        'response = { kind = "reach", target = [100.0, 100.0] }',
        "tasks[0].response.target",
    ),
    ('center = "object"', "center = [40.0, 0.0]", "tasks[0].response.center"),
    ("radius = 0.5", "radius = 1e9", "tasks[0].response.radius"),
    (
        'framings = ["robot", "object"]\n',
        'framings = ["robot", "object"]\n'
        "[defaults]\nstart = { x = [20.0, 21.0], y = [0.0, 1.0] }\n",
        "defaults.start",
    ),
    (
        'response = { kind = "circle", center = "object", radius = 0.5 }',
        'response = { kind = "lasa", shape = "LShape", size = 30.0 }',
        "tasks[0].response.size",
    ),
    (
        'response = { kind = "circle", center = "object", radius = 0.5 }',
        'response = { kind = "push", distance = 30.0 }',
        "tasks[0].response.distance",
    ),
    (
        "object = { x = [-1.0, -0.25], y = [-1.25, -0.5] }",
        "object = { center = [0.0, 0.0], radius = [1.0, 40.0] }",
        "tasks[1].object",
    ),
]


@pytest.mark.parametrize(("old", "new", "field"), OUT_OF_REACH, ids=[c[2] for c in OUT_OF_REACH])
def test_out_of_reach_is_refused_naming_file_field_and_range(tmp_path, old, new, field):
    assert old in BASE
    path = write(tmp_path, BASE.replace(old, new, 1))
    with pytest.raises(InputError) as err:
        load_spec(path)
    e = err.value
    assert (e.source, e.field) == (str(path), field)
    assert "out of the arm's reach" in e.problem
    assert workspace.reach_description() in e.problem


def test_a_figure_just_inside_the_reach_is_accepted_and_just_outside_refused(tmp_path):
    """The check is as tight as the teacher's variation: a circle about a fixed centre
    is accepted up to the radius where its grown envelope leaves the reach."""
    x0, x1, y0, y1 = units.reachable_box()
    centre, half = [(x0 + x1) / 2, (y0 + y1) / 2], min(x1 - x0, y1 - y0) / 2
    base = BASE.replace('center = "object"', f"center = {centre}")
    ok = load_spec(write(tmp_path, base.replace("radius = 0.5", f"radius = {half / 2}")))
    assert ok.tasks[0].response.radius == half / 2
    with pytest.raises(InputError, match=r"response\.radius"):
        load_spec(write(tmp_path, base.replace("radius = 0.5", f"radius = {0.99 * half}")))


def test_the_experiments_load():
    for name in ("exp1", "exp2", "exp2_beyond"):
        assert load_spec(ROOT / "experiments" / f"{name}.toml").tasks


@pytest.mark.parametrize("rate", [1001, 0.5, 0])
def test_control_rates_outside_the_documented_range_are_refused(tmp_path, rate):
    path = write(tmp_path, f"control_rate_hz = {rate}\n" + BASE)
    with pytest.raises(InputError) as err:
        load_spec(path)
    assert err.value.field == "control_rate_hz"


@pytest.mark.parametrize("rate", [1, 30, 500, 1000])
def test_control_rates_in_the_documented_range_load(tmp_path, rate):
    assert load_spec(write(tmp_path, f"control_rate_hz = {rate}\n" + BASE)).control_rate_hz == rate


@pytest.mark.parametrize("voice", ["klingon", "en+/etc/passwd", "en+../../voices/x"])
def test_unknown_voice_is_refused_naming_file_and_field(tmp_path, voice):
    """A variant is a plain name: eSpeak NG would read a variant with a path as a file."""
    text = BASE.replace('speech = "flower"', f'speech = {{ text = "flower", voice = "{voice}" }}')
    path = write(tmp_path, text)
    with pytest.raises(InputError) as err:
        load_spec(path)
    assert (err.value.source, err.value.field) == (str(path), "tasks[0].speech.voice")
    ok = BASE.replace('speech = "flower"', 'speech = { text = "fleur", voice = "fr" }')
    assert load_spec(write(tmp_path, ok)).tasks[0].speech.voice == "fr"


def test_empty_task_list_says_empty(tmp_path):
    path = write(tmp_path, 'name = "t"\nframings = ["robot"]\ntasks = []\n')
    with pytest.raises(InputError, match="empty") as err:
        load_spec(path)
    assert err.value.field == "tasks"


def test_largest_seed_gives_finite_demonstrations(tmp_path):
    spec = load_spec(write(tmp_path, "seed = 9223372036854775807\n" + BASE))
    spec = dataclasses.replace(spec, demos_per_task=2, tests_per_task=1)
    demos, tests = make_episodes(spec)
    for ep in demos:
        assert np.isfinite(ep.path_xy).all()
        assert workspace.reachable(ep.path_xy).all()
        assert np.isfinite(ep.audio).all()
    assert all(np.isfinite(ep.start).all() for ep in tests)


def test_low_control_rates_keep_the_end_of_the_path():
    t = np.arange(0, 351) / 100.0  # 3.5 s
    xy = np.column_stack([t, np.zeros_like(t)])  # moving until its end
    t1, xy1 = _whole_periods(t, xy, 1.0)
    assert t1[-1] == pytest.approx(4.0) and np.allclose(xy1[-1], xy[-1])
    assert np.allclose(np.diff(t1), 0.01)
    t20, xy20 = _whole_periods(t, xy, 20.0)  # 3.5 s is whole periods at 20 Hz
    assert t20 is t and xy20 is xy
    rest = np.column_stack([np.minimum(t, 3.0), np.zeros_like(t)])  # at rest from 3 s
    assert _whole_periods(t, rest, 1.0)[0] is t
