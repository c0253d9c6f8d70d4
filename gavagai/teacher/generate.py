"""Random experiments: specs drawn over the whole spec language, for measuring generality.

:func:`random_spec` draws 3-10 tasks. Each task has exactly one trigger, in one
channel: a word (English, or a word of another eSpeak NG voice), a LASA gesture,
an object region or a hand-start region (a box or a ring sector), while its
other channels keep the shared default context (the default object and start
regions, silence, no gesture). Two tasks therefore differ in at least one channel
in every context they can produce, and no context ever holds two triggers. The
responses are any registered kind that can draw itself (the six built-in ones:
each kind's ``draw`` in :mod:`gavagai.teacher.kinds`) with random parameters; the
true framing is the one the response is defined in (a figure about the object: ``object``;
about a fixed point or the origin: ``robot``; about the hand start or a LASA
stroke: ``start``; a push from the start: ``start-object``; a reach to the
origin or the object: ``start-origin`` / ``start-object``).

Whether a draw fits the arm is decided by the loader (:mod:`gavagai.teacher.spec`
and its workspace check): a task the loader refuses is drawn again from the same
seeded stream, so the output depends on the seed alone. The text is TOML that
:func:`~gavagai.teacher.spec.load_spec` reads back to the same spec.

Seeds 0-99 are for development, 1000-1099 for reporting only.
"""

from __future__ import annotations

import json
import math
import tomllib

import numpy as np

from gavagai.errors import InputError
from gavagai.teacher import spec as spec_mod
from gavagai.teacher.kinds import KINDS

__all__ = [
    "ENGLISH_WORDS",
    "FOREIGN_WORDS",
    "kinds",
    "random_spec",
    "random_spec_toml",
    "to_toml",
    "true_framing",
]

#: Trigger words (none of them in speech.INDEPENDENT_WORDS or EXPERIMENT_WORDS, which
#: the learner's independent speech episode uses or avoids).
ENGLISH_WORDS = (
    "banana", "river", "mountain", "candle", "rabbit", "button", "pencil", "orange",
    "tiger", "rocket", "basket", "dragon", "forest", "guitar", "hammer", "island",
    "jacket", "kettle", "ladder", "lemon", "magnet", "needle", "ocean", "pepper",
    "puzzle", "rainbow", "saddle", "shadow", "spider", "summer", "thunder", "tomato",
    "tunnel", "velvet", "wagon", "winter", "zebra", "anchor", "bottle", "camera",
    "desert", "engine", "feather", "garlic", "helmet", "jungle", "lantern", "marble",
    "napkin", "pillow", "planet", "pocket", "robot", "silver", "sugar", "turtle",
    "violin", "wizard", "yogurt", "cactus", "dolphin", "falcon", "goblet", "honey",
)  # fmt: skip

#: Words spoken with other eSpeak NG voices (text, voice).
FOREIGN_WORDS = (
    ("bonjour", "fr"), ("fromage", "fr"), ("doublevé", "fr"), ("hund", "de"),
    ("schmetterling", "de"), ("gato", "es"), ("mariposa", "es"), ("gelato", "it"),
    ("finestra", "it"), ("fiets", "nl"), ("janela", "pt"), ("sjö", "sv"),
)  # fmt: skip

CHANNELS = ("speech", "gesture", "object", "start")

#: Where regions and fixed points are drawn: the paper's workspace
#: (gavagai.body.units.PAPER_WORKSPACE), which the arm reaches with margin.
_AREA = (-2.5, 3.0, -2.0, 3.0)
#: Clearance (units) between the bounding boxes of any two regions: 0.3 units is
#: more than a push's contact offset plus its runway lead-in (0.2 + 0.25 / 2).
_GAP = 0.3
_TRIES = 200
#: Most demonstrations per task a random spec may ask for: the generality sweeps
#: draw 4-12; up to 200 is for the scale study (10 tasks x 100, issue 10).
MAX_DEMOS = 200


def _r(x: float, nd: int = 2) -> float:
    return float(round(float(x), nd))


class _Draw:
    """One seeded stream and the regions drawn so far."""

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(np.random.SeedSequence([int(seed), 9]))
        self.taken: list[tuple[float, float, float, float]] = []

    def choice(self, items):
        return items[int(self.rng.integers(len(items)))]

    def uniform(self, lo: float, hi: float, nd: int = 2) -> float:
        return _r(self.rng.uniform(lo, hi), nd)

    def region(self, ring_p: float = 0.35) -> dict:
        """A box or ring sector clear of every region drawn so far (grown by the gap)."""
        for _ in range(_TRIES):
            d = self._ring() if self.rng.random() < ring_p else self._box()
            bb = _bbox(d)
            x0, x1, y0, y1 = _AREA
            inside = x0 <= bb[0] and bb[1] <= x1 and y0 <= bb[2] and bb[3] <= y1
            if inside and not any(_near(bb, t) for t in self.taken):
                self.taken.append(bb)
                return d
        raise _Retry("no room for another region")

    def _box(self) -> dict:
        w, h = self.uniform(0.4, 1.2), self.uniform(0.3, 0.9)
        x, y = self.uniform(_AREA[0], _AREA[1] - w), self.uniform(_AREA[2], _AREA[3] - h)
        return {"x": [x, _r(x + w)], "y": [y, _r(y + h)]}

    def _ring(self) -> dict:
        c = [self.uniform(_AREA[0], _AREA[1]), self.uniform(_AREA[2], _AREA[3])]
        r0 = self.uniform(0.2, 0.7)
        a0 = float(self.rng.integers(-12, 12) * 15)
        a1 = a0 + float(self.rng.integers(6, 19) * 15)
        return {"center": c, "radius": [r0, _r(r0 + self.uniform(0.3, 0.6))], "angle": [a0, a1]}

    def point(self) -> list[float]:
        return [self.uniform(-2.0, 2.5), self.uniform(-1.5, 2.5)]

    def anchor(self, allowed=("object", "start", "origin", "fixed")):
        """A response point: one of ``allowed``, a drawn ``[x, y]`` for "fixed"."""
        ref = self.choice(allowed)
        return self.point() if ref == "fixed" else ref


class _Retry(Exception):
    """This draw does not fit: draw again from the same stream."""


class NoValidSpec(ValueError):
    """No draw of this seed fits the ranges asked for (the loader refused every one)."""


def _region(d: dict):
    return spec_mod._Parser(None).box(d, "region")


def _bbox(d: dict) -> tuple[float, float, float, float]:
    from gavagai.teacher.workspace import region_points

    p = region_points(_region(d), 15)
    return (p[:, 0].min(), p[:, 0].max(), p[:, 1].min(), p[:, 1].max())


def _near(a, b) -> bool:
    return not (
        a[1] + _GAP <= b[0] or b[1] + _GAP <= a[0] or a[3] + _GAP <= b[2] or b[3] + _GAP <= a[2]
    )


# ------------------------------------------------------------------ responses


def kinds() -> tuple[str, ...]:
    """The response kinds the generator draws: every registered kind with a ``draw``."""
    return tuple(name for name, cls in KINDS.items() if cls.drawable())


def true_framing(response: dict) -> str:
    """The framing a drawn response is defined in (see the module docstring)."""
    return KINDS[response["kind"]].true_framing(response)


# ------------------------------------------------------------------ the spec


def _trigger(draw: _Draw, channel: str, used: dict) -> dict:
    """The task's keys that differ from the default context: its one trigger."""
    if channel == "speech":
        if draw.rng.random() < 0.25:
            text, voice = draw.choice([w for w in FOREIGN_WORDS if w[0] not in used["words"]])
            used["words"].append(text)
            return {"speech": {"text": text, "voice": voice}}
        word = draw.choice([w for w in ENGLISH_WORDS if w not in used["words"]])
        used["words"].append(word)
        return {"speech": word}
    if channel == "gesture":
        shape = draw.choice([s for s in used["all_shapes"] if s not in used["gestures"]])
        used["gestures"].append(shape)
        return {"gesture": shape}
    return {channel: draw.region()}


def _check_one(defaults: dict, task: dict) -> None:
    """Let the loader decide whether ``task`` fits (reach, caps) in the default context."""
    data = {"name": "draw", "framings": list(spec_mod.FRAMINGS), "defaults": defaults,
            "tasks": [task]}  # fmt: skip
    try:
        spec_mod.parse_spec(tomllib.loads(to_toml(data)))
    except InputError as exc:
        raise _Retry(str(exc)) from None


def _draw_task(draw: _Draw, i: int, defaults: dict, used: dict) -> dict:
    """Task ``i``: a trigger and a response the loader accepts (redrawn until it does)."""
    for _ in range(_TRIES):
        n_taken, n_words, n_gestures = len(draw.taken), len(used["words"]), len(used["gestures"])
        channel = draw.choice(CHANNELS)
        kind = draw.choice(kinds())
        try:
            task = {"name": f"{i + 1}-{kind}", **_trigger(draw, channel, used)}
            response = KINDS[kind].draw(draw, used["all_shapes"])
            task["response"] = response
            task["framing"] = true_framing(response)
            _check_one(defaults, task)
            return task
        except _Retry:
            del draw.taken[n_taken:], used["words"][n_words:], used["gestures"][n_gestures:]
    raise _Retry(f"task {i + 1}: no draw fits")


#: The fewest tasks a random experiment has: the default learner groups
#: demonstrations more alike than the rest, so one task alone forms no group ("found
#: no group", after the whole teacher's work), as `gavagai run` says of such a spec.
MIN_TASKS = 2


def _parse_range(value, name: str, lo: int, hi: int) -> tuple[int, int]:
    a, b = (value, value) if isinstance(value, int) else tuple(value)
    if not (isinstance(a, int) and isinstance(b, int) and lo <= a <= b <= hi):
        raise ValueError(f"{name} must be a count or (min, max) within [{lo}, {hi}], got {value!r}")
    return a, b


def random_spec_dict(seed: int, *, tasks=(3, 10), demos_per_task=(4, 12)) -> dict:
    """The tables of a random spec (see :func:`random_spec`), before TOML."""
    from gavagai.teacher.lasa import lasa_shapes

    t_lo, t_hi = _parse_range(tasks, "tasks", MIN_TASKS, 10)
    d_lo, d_hi = _parse_range(demos_per_task, "demos_per_task", 2, MAX_DEMOS)
    draw = _Draw(seed)
    last = ""
    for _ in range(_TRIES):
        draw.taken.clear()
        try:
            return _draw_spec(draw, seed, (t_lo, t_hi), (d_lo, d_hi), tuple(lasa_shapes()))
        except _Retry as exc:
            last = str(exc)
    raise NoValidSpec(f"seed {seed}: no valid spec in {_TRIES} draws (the last: {last})")


def _draw_spec(draw: _Draw, seed: int, tasks, demos, shapes) -> dict:
    n = int(draw.rng.integers(tasks[0], tasks[1] + 1))
    defaults = {"object": draw.region(), "start": draw.region(), "speech": "none",
                "gesture": "none"}  # fmt: skip
    used: dict = {"words": [], "gestures": [], "all_shapes": shapes}
    drawn = [_draw_task(draw, i, defaults, used) for i in range(n)]
    truths = {t["framing"] for t in drawn}
    extra = [f for f in ("robot", "object", "robot+object") if draw.rng.random() < 0.5]
    framings = [f for f in spec_mod.FRAMINGS if f in truths or f in extra]
    data = {
        "name": f"random_{seed}",
        "description": f"Random experiment drawn by gavagai.teacher.random_spec({seed})",
        "seed": int(seed),
        "framings": framings,
        "demos_per_task": int(draw.rng.integers(demos[0], demos[1] + 1)),
        "tests_per_task": 4,
        "learner": "default",
        "speech_voices": draw.choice(spec_mod.SPEECH_VOICES),
        "control_rate_hz": 20,
        "defaults": defaults,
        "tasks": drawn,
    }
    try:
        spec_mod.parse_spec(tomllib.loads(to_toml(data)))
    except InputError as exc:
        raise _Retry(str(exc)) from None
    return data


def random_spec_toml(seed: int, *, tasks=(3, 10), demos_per_task=(4, 12)) -> str:
    """The TOML text of :func:`random_spec` (what ``gavagai generate`` prints)."""
    ranges = {
        "tasks": _parse_range(tasks, "tasks", MIN_TASKS, 10),
        "demos_per_task": _parse_range(demos_per_task, "demos_per_task", 2, MAX_DEMOS),
    }
    return to_toml(random_spec_dict(seed, **ranges), header=_header(seed, ranges))


def random_spec(seed: int, **ranges) -> spec_mod.ExperimentSpec:
    """A random experiment spec, as :func:`~gavagai.teacher.spec.load_spec` reads its TOML.

    Parameters
    ----------
    seed : int
        Everything is drawn from it; the same seed gives byte-identical TOML.
        Seeds 0-99 are for development, 1000-1099 for reported results.
    tasks : int or (int, int)
        Number of tasks, or its range (default 3-10).
    demos_per_task : int or (int, int)
        Demonstrations per task, or their range (default 4-12).
    """
    text = random_spec_toml(seed, **ranges)
    return spec_mod.parse_spec(tomllib.loads(text), f"<random_spec({seed})>")


def _header(seed: int, ranges: dict) -> str:
    args = "".join(f", {k}={v!r}" for k, v in ranges.items())
    return (
        f"# Random experiment: gavagai.teacher.random_spec({seed}{args}).\n"
        "# Schema: docs/spec.md. Each task has one trigger; the rest is the default context.\n"
    )


# ------------------------------------------------------------------ TOML


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"TOML here has no non-finite numbers: {v!r}")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)  # JSON's escapes are TOML's
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"no TOML form for {v!r}")


def to_toml(data: dict, header: str = "") -> str:
    """TOML text of a spec's tables: top-level keys, then ``[defaults]``, then ``[[tasks]]``.

    Enough TOML for specs (strings, numbers, lists, inline tables); keys are bare.
    """
    lines = [header] if header else []
    tables = {k: v for k, v in data.items() if k in ("defaults", "tasks", "video")}
    lines += [f"{k} = {_value(v)}" for k, v in data.items() if k not in tables]
    if "video" in tables:
        lines.append(f"video = {_value(tables['video'])}")
    if "defaults" in tables:
        lines += ["", "[defaults]"] + [f"{k} = {_value(v)}" for k, v in tables["defaults"].items()]
    for task in tables.get("tasks", []):
        lines += ["", "[[tasks]]"] + [f"{k} = {_value(v)}" for k, v in task.items()]
    return "\n".join(lines) + "\n"
