"""The experiment spec: a TOML file that says what the teacher demonstrates.

A spec names the tasks, what triggers each (a word, a gesture, where the object or
the hand start is), how the teacher responds (a circle around the object, a square,
a LASA letter, a push, ...) and in which framing the task is defined (ground truth,
used only to score the learner). The schema is documented in ``docs/spec.md``;
this module is its implementation, with the response kinds' keys read from their
typed dataclass fields (:mod:`gavagai.teacher.kinds`), so every check on a spec
fails with an :class:`~gavagai.errors.InputError` that names the file and the field
(``tasks[2].response.kind``) before any work starts.

All coordinates are paper units in the robot frame: x to the right, y away from
the robot (whose base is at negative y).
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass
from os import PathLike
from typing import Any

import numpy as np

from gavagai.errors import InputError
from gavagai.perception import framings as _framings
from gavagai.perception.framings import register_framing
from gavagai.teacher.kinds import (
    KINDS,
    MAX_SPEED,
    POINT_NAMES,
    Circle,
    Lasa,
    Point,
    Push,
    Reach,
    Response,
    Square,
    Triangle,
    register_kind,
)
from gavagai.teacher.kinds.figures import DIRECTIONS
from gavagai.teacher.kinds.polygon import SQUARE_CORNERS, TRIANGLE_CORNERS
from gavagai.teacher.kinds.push import PUSH_HEADINGS

__all__ = [
    "DIRECTIONS",
    "FRAMINGS",
    "MAX_SPEED",
    "POINT_NAMES",
    "PUSH_HEADINGS",
    "RESPONSE_KINDS",
    "SQUARE_CORNERS",
    "TRIANGLE_CORNERS",
    "Box",
    "Circle",
    "Defaults",
    "ExperimentSpec",
    "Lasa",
    "Point",
    "Push",
    "Reach",
    "Response",
    "Ring",
    "Speech",
    "Square",
    "Task",
    "Triangle",
    "Video",
    "estimate_run_seconds",
    "load_spec",
    "parse_spec",
    "register_framing",
    "register_kind",
]

#: Framings a spec may name: a live view of the names in the one registry,
#: :data:`gavagai.perception.framings.FRAMINGS` (name, maths, complexity, doc; the
#: table in docs/spec.md). A framing registered there with :func:`register_framing`
#: (or ``@FRAMINGS.add``) is in it at once; always read it as ``spec.FRAMINGS``.
FRAMINGS = _framings.NAMES

#: Response kind -> its class: the one registry of response kinds
#: (:data:`gavagai.teacher.kinds.KINDS`, live: a kind registered there with
#: :func:`register_kind` is in it at once). The classes (``Circle``, ``Square``,
#: ..., ``Point``), ``DIRECTIONS``, ``POINT_NAMES``, ``MAX_SPEED`` and the corner and
#: heading names are re-exported from ``gavagai.teacher.kinds``.
RESPONSE_KINDS = KINDS

SPEECH_VOICES: tuple[str, ...] = ("one", "many")


# --------------------------------------------------------------------------- values


@dataclass(frozen=True)
class Ring:
    """An annulus ``radius[0] <= |p - center| <= radius[1]``, optionally limited to
    the angles ``angle`` (degrees, counter-clockwise from +x), sampled uniformly in
    area. For contexts such as "the hand starts far from (0, 0)", reached from any
    side, which no box can express without covering the region near the robot."""

    center: tuple[float, float]
    radius: tuple[float, float]
    angle: tuple[float, float] = (-180.0, 180.0)

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """One point drawn uniformly (by area) in the ring sector."""
        r0, r1 = self.radius
        r = np.sqrt(rng.uniform(r0**2, r1**2))
        a = np.deg2rad(rng.uniform(*self.angle))
        return np.asarray(self.center) + r * np.array([np.cos(a), np.sin(a)])

    def contains(self, p) -> bool:
        d = np.asarray(p, float) - self.center
        r = float(np.hypot(*d))
        a = float(np.degrees(np.arctan2(d[1], d[0])))
        lo, hi = self.angle
        in_angle = any(lo <= a + k * 360.0 <= hi for k in (-1, 0, 1))
        return bool(self.radius[0] <= r <= self.radius[1] and in_angle)

    def overlaps(self, other) -> bool:
        """Conservative: the point sets may share points (checked on a fine sample)."""
        return _regions_overlap(self, other)


def _regions_overlap(a, b, n: int = 4000) -> bool:
    """Whether two regions share area, by a deterministic dense sample of each of them."""
    rng = np.random.default_rng(0)
    return bool(_contains_many(b, _sample_many(a, rng, n)).any()) or bool(
        _contains_many(a, _sample_many(b, rng, n)).any()
    )


def _sample_many(region, rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` points drawn uniformly (by area) in a Box or Ring, as an (n, 2) array."""
    if isinstance(region, Box):
        return np.column_stack([rng.uniform(*region.x, n), rng.uniform(*region.y, n)])
    r = np.sqrt(rng.uniform(region.radius[0] ** 2, region.radius[1] ** 2, n))
    a = np.deg2rad(rng.uniform(*region.angle, n))
    return np.asarray(region.center) + r[:, None] * np.column_stack([np.cos(a), np.sin(a)])


def _contains_many(region, p: np.ndarray) -> np.ndarray:
    """:meth:`contains` over an (n, 2) array of points."""
    if isinstance(region, Box):
        x, y = p[:, 0], p[:, 1]
        return (region.x[0] <= x) & (x <= region.x[1]) & (region.y[0] <= y) & (y <= region.y[1])
    d = p - np.asarray(region.center)
    r = np.hypot(d[:, 0], d[:, 1])
    a = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
    lo, hi = region.angle
    in_angle = np.zeros(len(p), bool)
    for k in (-1, 0, 1):
        in_angle |= (lo <= a + k * 360.0) & (a + k * 360.0 <= hi)
    return (region.radius[0] <= r) & (r <= region.radius[1]) & in_angle


@dataclass(frozen=True)
class Box:
    """An axis-aligned region ``x[0] <= x <= x[1]``, ``y[0] <= y <= y[1]``, sampled uniformly."""

    x: tuple[float, float]
    y: tuple[float, float]

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """One point drawn uniformly in the box."""
        return np.array([rng.uniform(*self.x), rng.uniform(*self.y)])

    def contains(self, p) -> bool:
        """Whether point ``p`` lies in the (closed) box."""
        return bool(self.x[0] <= p[0] <= self.x[1] and self.y[0] <= p[1] <= self.y[1])

    def overlaps(self, other) -> bool:
        """Whether the two regions share more than a boundary."""
        if not isinstance(other, Box):
            return _regions_overlap(self, other)
        return (
            self.x[0] < other.x[1]
            and other.x[0] < self.x[1]
            and self.y[0] < other.y[1]
            and other.y[0] < self.y[1]
        )

    @property
    def center(self) -> np.ndarray:
        return np.array([(self.x[0] + self.x[1]) / 2, (self.y[0] + self.y[1]) / 2])


@dataclass(frozen=True)
class Speech:
    """A word the teacher says (``voice`` is an eSpeak NG voice name, "en" by default)."""

    text: str
    voice: str = "en"

    def to_word(self) -> dict[str, str]:
        """The word in the form :func:`gavagai.teacher.speech.utterance` takes."""
        return {"text": self.text, "voice": self.voice}


@dataclass(frozen=True)
class Defaults:
    """Context of tasks that do not set their own (the ``[defaults]`` table)."""

    object: Box = Box((-1.0, 1.0), (1.0, 2.0))
    start: Box = Box((-0.25, 0.25), (-1.5, -1.25))
    speech: Speech | None = None
    gesture: str | None = None


@dataclass(frozen=True)
class Task:
    """One task: its triggering context, the teacher's response and its true framing.

    ``speech`` None means the teacher is silent (the room's noise is heard);
    ``gesture`` None means no gesture. ``object`` and ``start`` are the regions the
    object and the hand start are drawn from. ``framing`` is the ground truth,
    used by the evaluation only.
    """

    name: str
    response: Response
    framing: str
    speech: Speech | None
    gesture: str | None
    object: Box
    start: Box


@dataclass(frozen=True)
class Video:
    """Size and frame rate of rendered videos (even sizes: H.264 yuv420p needs them)."""

    width: int = 480
    height: int = 480
    fps: int = 20


@dataclass(frozen=True)
class ExperimentSpec:
    """A parsed, checked experiment spec (see ``docs/spec.md``)."""

    name: str
    tasks: tuple[Task, ...]
    framings: tuple[str, ...]
    seed: int = 0
    demos_per_task: int = 4
    tests_per_task: int = 4
    learner: str = "default"
    speech_voices: str = "one"
    control_rate_hz: float = 20.0
    video: Video = Video()
    defaults: Defaults = Defaults()
    description: str = ""
    source: str | None = None

    @property
    def task_names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.tasks)

    def task(self, name: str) -> Task:
        """The task called ``name`` (KeyError if none)."""
        for t in self.tasks:
            if t.name == name:
                return t
        raise KeyError(name)


# --------------------------------------------------------------------------- parsing

_TOP_KEYS = {
    "name",
    "description",
    "seed",
    "framings",
    "demos_per_task",
    "tests_per_task",
    "learner",
    "speech_voices",
    "control_rate_hz",
    "video",
    "defaults",
    "tasks",
}
_DEFAULT_KEYS = {"object", "start", "speech", "gesture"}

#: The longest task name and spoken word, as the studio allows: reports, figures and
#: video titles show a task's name in full, and a word is an utterance of a second
#: or two, not a speech (a 12 000-character "word" kept eSpeak NG busy for minutes).
MAX_TASK_NAME = 40

#: The largest positive number a response takes (lengths, laps): far past any
#: workspace (the arm reaches about 3 units), whose reach check then says where the
#: figure lands, in floating point; a radius of 1e308 overflowed before that (1e300
#: said "reaches (nan, nan)").
MAX_LENGTH = 1e100
MAX_WORD = 40

#: Bidirectional controls: they reorder what a report shows (``"a\u202eb"``).
_BIDI = frozenset("\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069")


def plain_text(text: str) -> bool:
    """Whether a name or word shows as written in a report: no control characters
    (a NUL, a bell, a line break), no line or paragraph separators and no
    bidirectional controls. Zero-width joiners and non-joiners (Persian and
    Indic spelling, emoji), no-break spaces and soft hyphens are text
    (``str.isprintable`` refused them)."""
    import unicodedata

    return not any(
        c in _BIDI or unicodedata.category(c) in ("Cc", "Zl", "Zp", "Cs", "Co", "Cn") for c in text
    )


_TASK_KEYS = {"name", "speech", "gesture", "object", "start", "response", "framing"}


class _Parser:
    def __init__(self, source: str | None) -> None:
        self.source = source

    def fail(self, where: str | None, problem: str) -> InputError:
        return InputError(self.source, where, problem)

    # -- primitives
    def table(self, value: Any, where: str) -> dict:
        if not isinstance(value, dict):
            raise self.fail(where, f"expected a table, got {_show(value)}")
        return value

    def keys(self, d: dict, where: str | None, allowed, required=()) -> None:
        prefix = f"{where}." if where else ""
        for key in d:
            if key not in allowed:
                raise self.fail(
                    f"{prefix}{key}",
                    f"unknown key {key!r}; expected one of {', '.join(sorted(allowed))}",
                )
        for key in required:
            if key not in d:
                raise self.fail(f"{prefix}{key}", "missing (required)")

    def string(self, value: Any, where: str, choices=None) -> str:
        if not isinstance(value, str):
            raise self.fail(where, f"expected a string, got {_show(value)}")
        if choices is not None and value not in choices:
            raise self.fail(
                where, f"unknown value {value!r}; expected one of {', '.join(map(repr, choices))}"
            )
        return value

    def name(self, value: Any, where: str) -> str:
        text = self.string(value, where)
        if not text.strip():
            raise self.fail(where, "must not be empty")
        return text

    def file_name(self, value: Any, where: str) -> str:
        """A name that becomes a folder name (``renders/<name>/``): no path tricks."""
        from gavagai.io import is_safe_name

        text = self.name(value, where)
        if not is_safe_name(text):
            raise self.fail(
                where,
                f"{text!r} is not a plain name: use letters, digits and _ . + - "
                "(no separators, no '..', not starting with a dot)",
            )
        return text

    def number(self, value: Any, where: str, *, lo=None, hi=None, lo_open=False) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(where, f"expected a number, got {_show(value)}")
        x = float(value)
        if not math.isfinite(x):
            raise self.fail(where, f"expected a finite number, got {value!r}")
        if lo is not None and (x <= lo if lo_open else x < lo):
            raise self.fail(where, f"must be {'>' if lo_open else '>='} {lo}, got {value!r}")
        if hi is not None and x > hi:
            raise self.fail(where, f"must be <= {hi}, got {value!r}")
        return x

    def integer(self, value: Any, where: str, *, lo=None, hi=None) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(where, f"expected an integer, got {_show(value)}")
        if lo is not None and value < lo:
            raise self.fail(where, f"must be >= {lo}, got {value}")
        if hi is not None and value > hi:  # no float: tomllib reads integers of any size
            raise self.fail(where, f"must be <= {hi}, got a number of {len(str(value))} digits")
        return value

    def positive(self, value: Any, where: str) -> float:
        return self.number(value, where, lo=0.0, lo_open=True, hi=MAX_LENGTH)

    # -- composites
    def box(self, value: Any, where: str) -> Box | Ring:
        d = self.table(value, where)
        if "radius" in d or "center" in d:
            return self.ring(d, where)
        self.keys(d, where, {"x", "y"}, required=("x", "y"))
        bounds = []
        for axis in ("x", "y"):
            w = f"{where}.{axis}"
            pair = d[axis]
            if not isinstance(pair, list) or len(pair) != 2:
                raise self.fail(w, f"expected [lo, hi], got {_show(pair)}")
            lo = self.number(pair[0], f"{w}[0]")
            hi = self.number(pair[1], f"{w}[1]")
            if not lo < hi:
                raise self.fail(w, f"lo must be below hi, got [{pair[0]}, {pair[1]}]")
            bounds.append((lo, hi))
        return Box(*bounds)

    def ring(self, d: dict, where: str) -> Ring:
        self.keys(d, where, {"center", "radius", "angle"}, required=("center", "radius"))
        pairs = {}
        for key in ("center", "radius", "angle"):
            if key not in d:
                continue
            w = f"{where}.{key}"
            pair = d[key]
            if not isinstance(pair, list) or len(pair) != 2:
                raise self.fail(w, f"expected two numbers, got {_show(pair)}")
            pairs[key] = (self.number(pair[0], f"{w}[0]"), self.number(pair[1], f"{w}[1]"))
        r0, r1 = pairs["radius"]
        if not 0 <= r0 < r1:
            raise self.fail(f"{where}.radius", f"need 0 <= inner < outer, got [{r0}, {r1}]")
        a0, a1 = pairs.get("angle", (-180.0, 180.0))
        if not a0 < a1 or a1 - a0 > 360:
            raise self.fail(f"{where}.angle", f"need lo < hi within 360 degrees, got [{a0}, {a1}]")
        return Ring(pairs["center"], (r0, r1), (a0, a1))

    def point(self, value: Any, where: str) -> Point:
        if isinstance(value, str):
            return Point(self.string(value, where, POINT_NAMES))
        if isinstance(value, list) and len(value) == 2:
            return Point(
                "fixed",
                (self.number(value[0], f"{where}[0]"), self.number(value[1], f"{where}[1]")),
            )
        raise self.fail(
            where, f"expected 'origin', 'object', 'start' or [x, y], got {_show(value)}"
        )

    def speech(self, value: Any, where: str) -> Speech | None:
        if isinstance(value, str):
            if value == "none":
                return None
            if not value.strip():
                raise self.fail(
                    where, 'empty word; write "none" for a silent teacher, or the word to say'
                )
            return Speech(self.spoken_word(value, where))
        if isinstance(value, dict):
            self.keys(value, where, {"text", "voice"}, required=("text",))
            text = self.string(value["text"], f"{where}.text")
            if not text.strip():
                raise self.fail(f"{where}.text", "empty word")
            self.spoken_word(text, f"{where}.text")
            voice = self.name(value.get("voice", "en"), f"{where}.voice")
            from gavagai.teacher.speech import voice_problem

            problem = voice_problem(voice)
            if problem is not None:
                raise self.fail(f"{where}.voice", problem)
            return Speech(text, voice)
        raise self.fail(
            where, f'expected a word, {{ text = ..., voice = ... }} or "none", got {_show(value)}'
        )

    def spoken_word(self, text: str, where: str) -> str:
        """A word to say: at most :data:`MAX_WORD` printable characters, one of them a
        letter or digit (eSpeak NG says nothing for "..." or "?", which failed after
        the teacher had begun)."""
        if len(text) > MAX_WORD:
            raise self.fail(
                where, f"at most {MAX_WORD} characters (a word or two), got {len(text)}"
            )
        if not plain_text(text):
            raise self.fail(where, f"only printable characters, got {text!r:.60}")
        if not any(c.isalnum() for c in text):
            raise self.fail(where, f"{text!r} has no letter or digit to say")
        return text

    def gesture(self, value: Any, where: str) -> str | None:
        if value == "none":
            return None
        self.string(value, where)
        from gavagai.teacher.lasa import check_shape

        return check_shape(value, self.source, where)

    def framing(self, value: Any, where: str) -> str:
        return self.string(value, where, FRAMINGS)

    def response(self, value: Any, where: str) -> Response:
        d = self.table(value, where)
        if "kind" not in d:
            raise self.fail(
                f"{where}.kind", f"missing; expected one of {', '.join(RESPONSE_KINDS)}"
            )
        kind = d["kind"]
        if not isinstance(kind, str) or kind not in RESPONSE_KINDS:
            raise self.fail(
                f"{where}.kind",
                f"unknown response kind {kind!r}; expected one of {', '.join(RESPONSE_KINDS)}",
            )
        types = KINDS.fields(kind)  # each key's FieldType, read from the dataclass
        required = tuple(key for key, t in types.items() if t.required)
        self.keys(d, where, {"kind", *types}, required=required)
        args = {
            key: types[key].parse(self, raw, f"{where}.{key}")
            for key, raw in d.items()
            if key != "kind"
        }
        return KINDS[kind](**args)


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _control_rate(p: _Parser, data: dict) -> float:
    """Any rate in [1, 1000] Hz: the body fits whole physics steps into each period
    (``gavagai.body.env.make_environment``)."""
    return p.number(data.get("control_rate_hz", 20.0), "control_rate_hz", lo=1.0, hi=1000.0)


def _framings(p: _Parser, raw) -> tuple[str, ...]:
    if not isinstance(raw, list) or not raw:
        raise p.fail("framings", f"expected a non-empty list of framings, got {_show(raw)}")
    framings = tuple(p.framing(f, f"framings[{i}]") for i, f in enumerate(raw))
    for i, f in enumerate(framings):
        if f in framings[:i]:
            raise p.fail(f"framings[{i}]", f"framing {f!r} listed twice")
    return framings


def _video(p: _Parser, raw) -> Video:
    v = p.table(raw, "video")
    p.keys(v, "video", {"width", "height", "fps"})
    size = {}
    for key in ("width", "height"):
        if key in v:
            size[key] = p.integer(v[key], f"video.{key}", lo=16)
            if size[key] % 2:
                raise p.fail(f"video.{key}", f"must be even, got {size[key]}")
    return Video(**size, fps=p.integer(v.get("fps", 20), "video.fps", lo=1))


def _defaults(p: _Parser, raw) -> Defaults:
    d = p.table(raw, "defaults")
    p.keys(d, "defaults", _DEFAULT_KEYS)
    base = Defaults()
    return Defaults(
        object=p.box(d["object"], "defaults.object") if "object" in d else base.object,
        start=p.box(d["start"], "defaults.start") if "start" in d else base.start,
        speech=p.speech(d["speech"], "defaults.speech") if "speech" in d else None,
        gesture=p.gesture(d["gesture"], "defaults.gesture") if "gesture" in d else None,
    )


def _tasks(p: _Parser, raw_tasks, defaults: Defaults) -> tuple[list[Task], list[tuple]]:
    """The tasks, and for each the fields that name its response, object and start regions."""
    if not isinstance(raw_tasks, list):
        raise p.fail("tasks", f"expected [[tasks]] tables, got {_show(raw_tasks)}")
    if not raw_tasks:
        raise p.fail("tasks", "empty: expected at least one [[tasks]] table")
    tasks: list[Task] = []
    fields: list[tuple[str, str, str]] = []
    for i, raw in enumerate(raw_tasks):
        w = f"tasks[{i}]"
        t = p.table(raw, w)
        p.keys(t, w, _TASK_KEYS, required=("name", "response", "framing"))
        tname = p.name(t["name"], f"{w}.name")
        if len(tname) > MAX_TASK_NAME:
            raise p.fail(f"{w}.name", f"at most {MAX_TASK_NAME} characters, got {len(tname)}")
        if not plain_text(tname):
            raise p.fail(f"{w}.name", f"only printable characters, got {tname!r:.60}")
        if any(other.name == tname for other in tasks):
            raise p.fail(f"{w}.name", f"duplicate task name {tname!r}")
        tasks.append(_task(p, t, w, tname, defaults))
        fields.append(
            tuple(
                f"{w}.{k}" if k in t or k == "response" else f"defaults.{k}"
                for k in ("response", "object", "start")
            )
        )
    return tasks, fields


def _task(p: _Parser, t: dict, w: str, name: str, defaults: Defaults) -> Task:
    return Task(
        name=name,
        response=p.response(t["response"], f"{w}.response"),
        framing=p.framing(t["framing"], f"{w}.framing"),
        speech=p.speech(t["speech"], f"{w}.speech") if "speech" in t else defaults.speech,
        gesture=p.gesture(t["gesture"], f"{w}.gesture") if "gesture" in t else defaults.gesture,
        object=p.box(t["object"], f"{w}.object") if "object" in t else defaults.object,
        start=p.box(t["start"], f"{w}.start") if "start" in t else defaults.start,
    )


def parse_spec(data: dict, source: str | PathLike | None = None) -> ExperimentSpec:
    """Check a spec given as a dict (as :mod:`tomllib` reads it) and build it.

    Parameters
    ----------
    data : dict
        The spec's tables and keys.
    source : str or path-like, optional
        Where the dict came from, named in every error.

    Raises
    ------
    InputError
        For the first unknown key, missing key or bad value, naming its field.
    """
    src = None if source is None else str(source)
    p = _Parser(src)
    if not isinstance(data, dict):
        raise p.fail(None, f"a spec is a table of keys, got {_show(data)}")
    p.keys(data, None, _TOP_KEYS, required=("name", "framings", "tasks"))

    name = p.file_name(data["name"], "name")
    description = p.string(data.get("description", ""), "description")
    # TOML's integers are 64-bit (Python's tomllib reads more), as --seed takes.
    seed = p.integer(data.get("seed", 0), "seed", lo=0, hi=2**63 - 1)
    demos = p.integer(data.get("demos_per_task", 4), "demos_per_task", lo=2)
    tests = p.integer(data.get("tests_per_task", 4), "tests_per_task", lo=0)
    from gavagai.learning.presets import LEARNERS  # the one registry of learners

    learner = p.string(data.get("learner", "default"), "learner", tuple(LEARNERS))
    voices = p.string(data.get("speech_voices", "one"), "speech_voices", SPEECH_VOICES)
    rate = _control_rate(p, data)
    framings = _framings(p, data["framings"])
    video = _video(p, data["video"]) if "video" in data else Video()
    defaults = _defaults(p, data["defaults"]) if "defaults" in data else Defaults()
    tasks, fields = _tasks(p, data["tasks"], defaults)
    _check_triggers_distinct(p, tasks)
    from gavagai.teacher.workspace import check_tasks_reachable

    check_tasks_reachable(tasks, fields, src)

    spec = ExperimentSpec(
        name=name,
        tasks=tuple(tasks),
        framings=framings,
        seed=seed,
        demos_per_task=demos,
        tests_per_task=tests,
        learner=learner,
        speech_voices=voices,
        control_rate_hz=rate,
        video=video,
        defaults=defaults,
        description=description,
        source=src,
    )
    from gavagai.teacher.resources import check_resources

    check_resources(spec, src)
    return spec


def estimate_run_seconds(spec: ExperimentSpec, video: bool) -> float:
    """Estimated wall time (s) of ``gavagai run`` on ``spec`` (for a warning on long runs).

    See :func:`gavagai.teacher.resources.estimate_run_seconds` for the measured
    stage costs it adds up.
    """
    from gavagai.teacher import resources

    return resources.estimate_run_seconds(spec, video)


def _check_triggers_distinct(p: _Parser, tasks: list[Task]) -> None:
    """Refuse two tasks whose contexts can coincide: the teacher would contradict itself.

    Two contexts can coincide when the same word (or silence) and the same gesture
    (or none) go with overlapping object regions and overlapping start regions.
    """
    for j, b in enumerate(tasks):
        for a in tasks[:j]:
            same_word = (a.speech is None) == (b.speech is None) and (
                a.speech is None or a.speech.text.strip().lower() == b.speech.text.strip().lower()
            )
            if (
                same_word
                and a.gesture == b.gesture
                and a.object.overlaps(b.object)
                and a.start.overlaps(b.start)
            ):
                raise p.fail(
                    f"tasks[{j}]",
                    f"task {b.name!r} can have the same context as task {a.name!r} "
                    "(same speech and gesture, overlapping object and start regions): "
                    "give one of them a different trigger",
                )


_LINE = re.compile(r"line (\d+)")


def spec_text(raw: bytes) -> str:
    """A spec file's bytes as text: UTF-8, past the byte-order mark Notepad writes
    (TOML calls it an invalid statement). Raises UnicodeDecodeError."""
    return raw.removeprefix(b"\xef\xbb\xbf").decode("utf-8")


def load_spec(path: str | PathLike) -> ExperimentSpec:
    """Read and check a TOML spec file.

    Raises
    ------
    InputError
        If the file cannot be read, is not valid TOML (the field names the line)
        or breaks the schema of ``docs/spec.md``.
    """
    try:
        with open(path, "rb") as fh:
            data = tomllib.loads(spec_text(fh.read()))
    except OSError as exc:
        raise InputError(path, None, f"cannot read the spec: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        m = _LINE.search(str(exc))
        raise InputError(
            path, f"line {m.group(1)}" if m else None, f"not valid TOML: {exc}"
        ) from None
    except UnicodeDecodeError as exc:
        raise InputError(path, None, f"not UTF-8 text: {exc}") from None
    return parse_spec(data, path)
