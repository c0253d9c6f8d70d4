"""The experiment spec: exp1.toml is the paper's experiment 1, bad specs fail clearly."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from gavagai.errors import InputError
from gavagai.perception import framings as framings_mod
from gavagai.teacher import spec as spec_mod
from gavagai.teacher.spec import (
    Box,
    Circle,
    Lasa,
    Point,
    Push,
    Reach,
    Speech,
    Square,
    Triangle,
    load_spec,
    parse_spec,
)

ROOT = Path(__file__).resolve().parents[1]
EXP1 = ROOT / "experiments" / "exp1.toml"

BASE = """\
name = "t"
framings = ["robot", "object"]

[[tasks]]
name = "one"
speech = "flower"
response = { kind = "circle", center = "object", radius = 0.5 }
framing = "object"

[[tasks]]
name = "two"
response = { kind = "square", side = 0.5, corner = "bottom-right", at = "object" }
object = { x = [-1.0, -0.25], y = [-1.25, -0.5] }
framing = "object"
"""


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "spec.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_base_fixture_is_valid(tmp_path):
    s = load_spec(write(tmp_path, BASE))
    assert s.task_names == ("one", "two")
    assert s.source == str(tmp_path / "spec.toml")


# -------------------------------------------------------------------- experiment 1


def test_exp1_is_the_papers_experiment_1():
    s = load_spec(EXP1)
    assert s.name == "exp1"
    assert s.framings == ("robot", "object", "robot+object")
    assert (s.demos_per_task, s.tests_per_task, s.seed, s.learner) == (4, 4, 0, "default")
    assert s.task_names == ("a", "b", "c", "d", "e")
    a, b, c, d, e = s.tasks
    assert [t.framing for t in s.tasks] == ["object", "robot", "robot", "object", "robot"]
    assert [t.speech.text if t.speech else None for t in s.tasks] == [
        "flower",
        "triangle",
        "point",
        None,
        None,
    ]
    assert all(t.gesture is None for t in s.tasks)
    # responses as section IV.A.1 describes them
    assert isinstance(a.response, Circle) and a.response.center == Point("object")
    assert a.response.direction == "ccw"
    assert isinstance(b.response, Triangle) and b.response.direction == "cw"
    assert b.response.at.ref == "fixed" and b.response.at.xy[0] < 0  # left of the robot
    assert isinstance(c.response, Square) and c.response.direction == "cw"
    assert isinstance(d.response, Square) and d.response.direction == "ccw"
    assert d.response.corner == "bottom-right" and d.response.at == Point("object")
    assert c.response.side > 2 * d.response.side  # "big" vs "small"
    assert isinstance(e.response, Circle) and e.response.center == Point("origin")
    assert e.response.direction == "ccw"
    # contexts: the paper's boxes
    for t in (a, b, c):
        assert t.object == Box((-1.0, 1.0), (1.0, 2.0))
    assert d.object == Box((-1.0, -0.25), (-1.25, -0.5))
    assert e.object == Box((0.25, 2.0), (-1.25, -0.5))
    assert all(t.start == Box((-0.25, 0.25), (-1.5, -1.25)) for t in s.tasks)


def test_exp1_contexts_never_hold_two_triggers():
    # Every context drawn for a silent task has its object outside the speech tasks'
    # box, and the two silent tasks' boxes are disjoint: no context triggers twice.
    s = load_spec(EXP1)
    spoken = [t for t in s.tasks if t.speech is not None]
    silent = [t for t in s.tasks if t.speech is None]
    rng = np.random.default_rng(0)
    for t in silent:
        for _ in range(200):
            p = t.object.sample(rng)
            assert not any(o.object.contains(p) for o in spoken)
            assert sum(o.object.contains(p) for o in silent) == 1
    assert len({t.speech.text for t in spoken}) == len(spoken)


def test_exp1_figures_are_clear_of_the_object_box_of_their_own_task():
    s = load_spec(EXP1)
    from gavagai.teacher.responses import nominal_shape

    for t in (s.task("b"), s.task("c")):
        fig = nominal_shape(t.response, t.start.center, t.object.center)
        assert fig[:, 1].max() < t.object.y[0] - 0.2


# -------------------------------------------------------------------- parsing


def test_defaults_are_inherited_and_overridden(tmp_path):
    text = BASE.replace(
        'framings = ["robot", "object"]\n',
        'framings = ["robot", "object"]\n\n[defaults]\n'
        "start = { x = [0.0, 0.5], y = [-1.0, -0.5] }\n"
        'gesture = "Sshape"\n',
    )
    s = load_spec(write(tmp_path, text))
    one, two = s.tasks
    assert one.start == two.start == Box((0.0, 0.5), (-1.0, -0.5))
    assert one.gesture == two.gesture == "Sshape"
    assert one.object == spec_mod.Defaults().object  # built-in default box
    assert two.object == Box((-1.0, -0.25), (-1.25, -0.5))
    assert one.speech == Speech("flower", "en") and two.speech is None


def test_every_response_kind_and_point_form_parses():
    data = tomllib.loads(BASE)
    data["tasks"] = [
        {"name": "c", "framing": "object", "response": {"kind": "circle"}},
        {
            "name": "s",
            "framing": "robot",
            "speech": "s",
            "response": {"kind": "square", "at": [0.5, -0.25], "corner": "top-left"},
        },
        {
            "name": "t",
            "framing": "robot",
            "speech": "t",
            "response": {"kind": "triangle", "at": "start", "corner": "top", "laps": 3},
        },
        {
            "name": "l",
            "framing": "start",
            "speech": {"text": "doublevé", "voice": "fr"},
            "response": {"kind": "lasa", "shape": "WShape", "size": 1.5, "rotation": 10},
        },
        {
            "name": "p",
            "framing": "object",
            "gesture": "PShape",
            "response": {"kind": "push", "distance": 0.4, "heading": "from-start"},
        },
        {
            "name": "r",
            "framing": "robot",
            "gesture": "Sshape",
            "response": {"kind": "reach", "target": "origin"},
        },
    ]
    s = parse_spec(data, "dict")
    c, sq, tr, la, pu, re = (t.response for t in s.tasks)
    assert c == Circle()  # every key has a default
    assert c.laps == 2.0 and c.direction == "ccw" and c.center == Point("object")
    assert sq == Square(at=Point("fixed", (0.5, -0.25)), corner="top-left")
    assert tr.at == Point("start") and tr.laps == 3.0
    assert la == Lasa(shape="WShape", size=1.5, rotation=10.0)
    assert pu == Push(distance=0.4, heading="from-start")
    assert re == Reach(target=Point("origin"))
    assert s.tasks[3].speech == Speech("doublevé", "fr")
    assert s.tasks[4].gesture == "PShape"
    assert (s.control_rate_hz, s.video.width, s.video.fps, s.speech_voices) == (
        20.0,
        480,
        20,
        "one",
    )


def test_point_resolve_and_box_sampling():
    start, obj = np.array([0.1, -1.4]), np.array([0.5, 1.5])
    assert np.array_equal(Point("object").resolve(start, obj), obj)
    assert np.array_equal(Point("start").resolve(start, obj), start)
    assert np.array_equal(Point("origin").resolve(start, obj), [0.0, 0.0])
    assert np.array_equal(Point("fixed", (1.0, 2.0)).resolve(start, obj), [1.0, 2.0])
    box = Box((-1.0, -0.25), (-1.25, -0.5))
    pts = np.array([box.sample(np.random.default_rng(i)) for i in range(300)])
    assert all(box.contains(p) for p in pts)
    assert np.ptp(pts[:, 0]) > 0.6 and np.ptp(pts[:, 1]) > 0.6  # fills the box
    assert not box.overlaps(Box((0.25, 2.0), (-1.25, -0.5)))


def test_register_framing_extends_the_one_list(tmp_path):
    path = write(tmp_path, BASE.replace('["robot", "object"]', '["robot", "start-target"]'))
    with pytest.raises(InputError, match="start-target"):
        load_spec(path)
    spec_mod.register_framing(
        "start-target", origin=lambda obj, start: start, complexity=1.0, doc="test framing"
    )
    try:
        assert "start-target" in spec_mod.FRAMINGS
        assert load_spec(path).framings == ("robot", "start-target")
    finally:
        framings_mod.FRAMINGS.remove("start-target")
    assert "start-target" not in spec_mod.FRAMINGS


# -------------------------------------------------------------------- errors

# (replace this, with that, the field the error must name, a word the message must hold)
BAD = [
    ('name = "t"\n', 'name = "t"\ncolour = "red"\n', "colour", "unknown key"),
    ('name = "one"\n', 'name = "one"\ncolour = 1\n', "tasks[0].colour", "unknown key"),
    ("radius = 0.5 }", "radius = 0.5, spin = 2 }", "tasks[0].response.spin", "unknown key"),
    ('kind = "circle"', 'kind = "spiral"', "tasks[0].response.kind", "spiral"),
    ("center = ", "kind2 = 1, center = ", "tasks[0].response.kind2", "unknown key"),
    ("x = [-1.0, -0.25]", "x = [-0.25, -1.0]", "tasks[1].object.x", "below"),
    ("x = [-1.0, -0.25]", "x = [-1.0, -1.0]", "tasks[1].object.x", "below"),
    ("x = [-1.0, -0.25]", "x = [-1.0]", "tasks[1].object.x", "[lo, hi]"),
    ("x = [-1.0, -0.25]", 'x = ["a", -0.25]', "tasks[1].object.x[0]", "number"),
    ("x = [-1.0, -0.25], ", "", "tasks[1].object.x", "missing"),
    ("y = [-1.25, -0.5] }", "y = [-1.25, -0.5], z = [0, 1] }", "tasks[1].object.z", "unknown"),
    ('speech = "flower"', 'speech = ""', "tasks[0].speech", "empty"),
    ('speech = "flower"', 'speech = { voice = "fr" }', "tasks[0].speech.text", "missing"),
    ('speech = "flower"', 'speech = { text = " " }', "tasks[0].speech.text", "empty"),
    ('speech = "flower"', "speech = 3", "tasks[0].speech", "word"),
    (
        'framing = "object"\n\n[[tasks]]',
        'framing = "table"\n\n[[tasks]]',
        "tasks[0].framing",
        "table",
    ),
    ('["robot", "object"]', '["robot", "world"]', "framings[1]", "world"),
    ('["robot", "object"]', '["robot", "robot"]', "framings[1]", "twice"),
    ('["robot", "object"]', "[]", "framings", "non-empty"),
    (
        'kind = "circle", center = "object", radius = 0.5',
        'kind = "lasa", shape = "QShape"',
        "tasks[0].response.shape",
        "QShape",
    ),
    (
        'kind = "circle", center = "object", radius = 0.5',
        'kind = "lasa", size = 1.0',
        "tasks[0].response.shape",
        "missing",
    ),
    ('speech = "flower"', 'gesture = "Zigzag"', "tasks[0].gesture", "unknown LASA shape"),
    ('center = "object"', 'center = "table"', "tasks[0].response.center", "table"),
    ('center = "object"', "center = [1.0]", "tasks[0].response.center", "[x, y]"),
    ("radius = 0.5", "radius = -0.5", "tasks[0].response.radius", ">"),
    ("radius = 0.5", "radius = true", "tasks[0].response.radius", "number"),
    ("radius = 0.5", "radius = 0.5, direction = 'up'", "tasks[0].response.direction", "up"),
    ('corner = "bottom-right"', 'corner = "top"', "tasks[1].response.corner", "top"),
    ('name = "two"', 'name = "one"', "tasks[1].name", "duplicate"),
    ('name = "two"', 'name = ""', "tasks[1].name", "empty"),
    (
        'framings = ["robot", "object"]',
        'framings = ["robot"]\ndemos_per_task = 1',
        "demos_per_task",
        ">= 2",
    ),
    ('name = "t"\n', 'name = "t"\nseed = 1.5\n', "seed", "integer"),
    ('name = "t"\n', 'name = "t"\nlearner = "clever"\n', "learner", "clever"),
    ('name = "t"\n', 'name = "t"\nspeech_voices = "all"\n', "speech_voices", "all"),
    ('name = "t"\n', 'name = "t"\ncontrol_rate_hz = 0\n', "control_rate_hz", ">="),
    ('name = "t"\n', 'name = "t"\nvideo = { width = 481 }\n', "video.width", "even"),
    ('name = "t"\n', 'name = "t"\nvideo = { depth = 3 }\n', "video.depth", "unknown"),
    (
        'framings = ["robot", "object"]\n',
        'framings = ["robot", "object"]\n[defaults]\nsound = 1\n',
        "defaults.sound",
        "unknown",
    ),
    ('name = "t"\n', "", "name", "missing"),
    ('response = { kind = "square"', 'resp = { kind = "square"', "tasks[1].resp", "unknown"),
    (
        "object = { x = [-1.0, -0.25], y = [-1.25, -0.5] }\n",
        "",
        "tasks[1]",
        "same context",
    ),
]


@pytest.mark.parametrize(("old", "new", "field", "word"), BAD, ids=[b[2] for b in BAD])
def test_bad_spec_names_file_and_field(tmp_path, old, new, field, word):
    assert old in BASE
    text = BASE.replace(old, new, 1)
    if field == "tasks[1]":  # the two tasks' contexts now coincide once both are silent
        text = text.replace('speech = "flower"\n', "")
    path = write(tmp_path, text)
    with pytest.raises(InputError) as err:
        load_spec(path)
    e = err.value
    assert e.source == str(path)
    assert e.field == field
    assert str(path) in str(e) and field in str(e)
    assert word.lower() in e.problem.lower()


def test_toml_syntax_error_names_the_line(tmp_path):
    path = write(tmp_path, BASE.replace('name = "one"', 'name = "one', 1))
    with pytest.raises(InputError) as err:
        load_spec(path)
    assert err.value.source == str(path)
    assert err.value.field == "line 5"
    assert "TOML" in err.value.problem


def test_unreadable_file(tmp_path):
    with pytest.raises(InputError) as err:
        load_spec(tmp_path / "missing.toml")
    assert err.value.source == str(tmp_path / "missing.toml")


def test_misspelt_lasa_shape_gets_a_suggestion(tmp_path):
    path = write(tmp_path, BASE.replace('speech = "flower"', 'gesture = "SShape"'))
    with pytest.raises(InputError, match="did you mean 'Sshape'"):
        load_spec(path)


def test_parse_spec_errors_without_a_source():
    data = tomllib.loads(BASE)
    data["tasks"][0]["response"]["kind"] = "spiral"
    with pytest.raises(InputError) as err:
        parse_spec(data)
    assert err.value.field == "tasks[0].response.kind"
    assert "expected one of circle, square, triangle, lasa, push, reach" in err.value.problem


def test_specs_are_frozen():
    s = load_spec(EXP1)
    with pytest.raises(AttributeError):
        s.seed = 3
    with pytest.raises(AttributeError):
        s.tasks[0].response.radius = 1.0


def test_the_examples_in_the_docs_are_valid_specs():
    text = (ROOT / "docs" / "spec.md").read_text(encoding="utf-8")
    blocks = [b.split("```", 1)[0] for b in text.split("```toml\n")[1:]]
    assert len(blocks) >= 2
    for block in blocks:
        assert parse_spec(tomllib.loads(block), "docs/spec.md").tasks


def test_ring_region_parses_samples_inside_and_reports_bad_values(tmp_path):
    import numpy as np

    from gavagai.teacher.spec import Ring, load_spec

    spec = load_spec("experiments/exp2.toml")
    ring = spec.task("7-reach").start
    assert isinstance(ring, Ring)
    rng = np.random.default_rng(0)
    pts = np.array([ring.sample(rng) for _ in range(500)])
    r = np.hypot(*pts.T)
    assert r.min() >= 2.0 and r.max() <= 2.6
    angles = np.degrees(np.arctan2(pts[:, 1], pts[:, 0]))
    assert not ((angles < -60) & (angles > -120)).any()  # the robot's side stays empty
    assert all(ring.contains(p) for p in pts)
    text = open("experiments/exp2.toml").read()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("radius = [2.0, 2.6]", "radius = [2.6, 2.0]"))
    with pytest.raises(InputError, match=r"tasks\[6\]\.start\.radius"):
        load_spec(bad)


def test_a_byte_order_mark_is_read_past(tmp_path):
    """Notepad begins UTF-8 files with a byte-order mark, which TOML calls an invalid
    statement: the spec reads as without it."""
    marked = tmp_path / "marked.toml"
    marked.write_bytes(b"\xef\xbb\xbf" + EXP1.read_bytes())
    assert load_spec(marked).tasks == load_spec(EXP1).tasks


@pytest.mark.parametrize(
    "text", ["می\u200cخواهم", "bonjour\xa0toi", "Donau\xaddampf", "don't", "猫", "well-done"]
)
def test_words_and_names_of_other_scripts_are_text(text):
    """Zero-width joiners (Persian), no-break spaces and soft hyphens are spelling;
    controls and bidirectional overrides are not (``str.isprintable`` refused both)."""
    assert spec_mod.plain_text(text)
    for bad in ("a\u202eb", "a\x00b", "a\nb", "a\u2028b"):
        assert not spec_mod.plain_text(bad)
