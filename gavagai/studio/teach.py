"""What the page sends, checked and turned into episodes; demonstrations replayed.

Every request field is checked here, and every refusal is an :class:`InputError`
naming the field, so the page can show one clear line and nothing is stored. The
caps (:data:`LIMITS`) keep one request small and one episode a lesson-sized thing:
a word or two of audio, a minute of hand movement at most.
"""

from __future__ import annotations

import io
import re
import threading
import zlib
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import soundfile as sf

from gavagai.body.physics import MAX_SPEED
from gavagai.errors import InputError
from gavagai.teacher import speech
from gavagai.teacher.demos import Episode, Percept
from gavagai.teacher.pathfile import json_numbers
from gavagai.teacher.spec import MAX_TASK_NAME, MAX_WORD, plain_text

#: Caps on what one request may hold (docs/studio.md says why each).
LIMITS = {
    "max_request_bytes": 2_000_000,  # a 60 s path at 100 Hz is about 0.3 MB of JSON
    "max_upload_bytes": 1_000_000,  # a 5 s recording, 48 kHz 16-bit stereo, is 0.96 MB
    "max_recording_s": 5.0,  # a word or two, not a session
    "min_recording_s": 0.2,
    "max_demo_s": 60.0,
    "min_demo_s": 0.3,
    "max_path_samples": 12_000,  # 60 s at 200 Hz
    "min_rate_hz": 50.0,  # the pointer is sampled at least this often
    "max_gap_s": 0.25,
    "max_gesture_points": 4000,
    "max_word_chars": MAX_WORD,  # as a spec's words and task names
    "max_label_chars": MAX_TASK_NAME,
    "start_tolerance": 0.05,  # units between the path's first point and the hand start
    "max_tracking_error": 0.25,  # units: a replay the arm cannot follow is refused
    "still": 0.02,  # units (1 mm, about 2 pixels of the page): closer is no movement
    "max_pending_recordings": 16,
}

#: The policy rate of the studio's body (the paper's time step).
CONTROL_RATE_HZ = 20.0


def _xy(value, field: str) -> np.ndarray:
    try:
        a = json_numbers(value)
    except ValueError:
        a = None
    if a is None or a.shape != (2,) or not np.isfinite(a).all():
        raise InputError(None, field, f"expected [x, y] numbers, got {value!r:.60}")
    return a


#: The keys each kind of speech and gesture takes besides ``kind``.
KIND_KEYS = {
    "none": (),
    "word": ("text", "voice"),
    "recording": ("recording",),
    "drawn": ("points",),
    "lasa": ("shape",),
}
#: The keys of a demonstration's or test's context (``path`` and ``learner`` are the
#: endpoints' own).
CONTEXT_KEYS = ("object", "start", "speech", "gesture", "label", "contact")


def known_keys(value: dict, field: str | None, allowed: tuple[str, ...]) -> None:
    """Refuse a key the request format does not have: a misspelt ``"lable"`` or
    ``"voise"`` would otherwise be ignored and the default stored in its place."""
    extra = sorted(str(k) for k in value if k not in allowed)
    if extra:
        where = f"{field}.{extra[0]}" if field else extra[0]
        raise InputError(None, where, f"unknown key; expected {', '.join(allowed)}")


def _table(value, field: str, kinds: tuple[str, ...]) -> dict:
    if value is None:
        return {"kind": "none"}
    if not isinstance(value, dict) or value.get("kind") not in kinds:
        raise InputError(None, field, f"expected an object with kind one of {', '.join(kinds)}")
    known_keys(value, field, ("kind", *KIND_KEYS[value["kind"]]))
    return value


class Recordings:
    """Uploaded microphone recordings waiting for a demonstration, in memory only.

    An upload is checked and resampled at once; only a demonstration that uses it
    writes it to the lesson. The oldest are forgotten beyond a few.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._waves: OrderedDict[str, np.ndarray] = OrderedDict()
        self._n = 0

    def add(self, data: bytes) -> dict:
        wave, info = read_wav_upload(data)
        with self._lock:
            self._n += 1
            rid = f"r{self._n:04d}{zlib.crc32(data) & 0xFFFF:04x}"
            self._waves[rid] = wave
            while len(self._waves) > LIMITS["max_pending_recordings"]:
                self._waves.popitem(last=False)
        return {"recording": rid, **info}

    def get(self, rid) -> np.ndarray:
        with self._lock:
            wave = self._waves.get(rid) if isinstance(rid, str) else None
        if wave is None:
            raise InputError(None, "speech.recording", "unknown recording: record the word again")
        return wave


def read_wav_upload(data: bytes) -> tuple[np.ndarray, dict]:
    """A WAV upload, mono at the learner's rate and quantised to 16 bits, or a refusal."""
    import librosa

    if len(data) > LIMITS["max_upload_bytes"]:
        raise InputError(
            None, "recording", f"{len(data)} bytes; at most {LIMITS['max_upload_bytes']}"
        )
    if len(data) < 44 or data[:4] != b"RIFF" or data[8:12] != b"WAVE":
        raise InputError(None, "recording", "not a WAV file (RIFF/WAVE header missing)")
    try:
        audio, sr = sf.read(io.BytesIO(data), dtype="float32", always_2d=True)
    except Exception as exc:
        raise InputError(None, "recording", f"unreadable WAV ({exc})") from None
    if not 8000 <= sr <= 192_000:
        raise InputError(None, "recording", f"sample rate {sr} Hz; expected 8-192 kHz")
    seconds = len(audio) / sr
    lo, hi = LIMITS["min_recording_s"], LIMITS["max_recording_s"]
    if not lo <= seconds <= hi:
        raise InputError(None, "recording", f"{seconds:.2f} s long; expected {lo:g}-{hi:g} s")
    if not np.isfinite(audio).all():
        raise InputError(None, "recording", "holds NaN or infinite samples")
    wave = np.clip(audio.mean(axis=1), -1, 1)
    if sr != speech.SAMPLE_RATE:
        wave = librosa.resample(wave, orig_sr=sr, target_sr=speech.SAMPLE_RATE)
    wave = (np.round(np.clip(wave, -1, 1) * 32767) / 32767).astype(np.float32)
    rms = float(np.sqrt(np.mean(wave.astype(float) ** 2)))
    return wave, {
        "duration_s": round(seconds, 3),
        "sample_rate": sr,
        "rms": round(rms, 5),
        "cut_off": cut_off(wave, speech.SAMPLE_RATE),
    }


def cut_off(wave: np.ndarray, sr: int, frame_s: float = 0.02, level: float = 0.1) -> list[str]:
    """The ends of a recording where sound is still loud: the word was cut off.

    A word pressed Record on late, or stopped early, starts or ends at a tenth or
    more of its loudest 20 ms frame; one said between pauses starts and ends near
    silence. The DTW of a clipped word can lie nearer another word than its own
    (a "flower" that lost its first 0.35 s of 0.42 s was nearer "point"), so the
    page asks for it again. Relative to the loudest frame, so the room's level and
    the microphone's gain do not matter.
    """
    n = int(frame_s * sr)
    frames = wave[: len(wave) // n * n].astype(float).reshape(-1, n)
    loud = np.sqrt(np.mean(frames**2, axis=1))
    if len(loud) < 3 or loud.max() <= 0:
        return []
    hot = loud >= level * loud.max()
    return [end for end, i in (("start", 0), ("end", -1)) if hot[i]]


@dataclass
class Context:
    """A context as the page set it: where things are, what was said and gestured."""

    object: np.ndarray
    start: np.ndarray
    audio: np.ndarray
    gesture: np.ndarray | None
    label: str
    contact: bool
    notes: dict


def _seed(*parts) -> np.random.Generator:
    """A generator fixed by the request's content: the same request, the same episode."""
    return np.random.default_rng(zlib.crc32(repr(parts).encode()))


def _speech(value, recordings: Recordings, rng) -> tuple[np.ndarray, dict, str]:
    s = _table(value, "speech", ("none", "word", "recording"))
    if s["kind"] == "none":
        return speech.utterance(None, speech.Speaker(), rng), {"kind": "none"}, "silent"
    if s["kind"] == "recording":
        wave = recordings.get(s.get("recording"))
        return wave, {"kind": "recording", "duration_s": len(wave) / speech.SAMPLE_RATE}, "recorded"
    text, voice = word_text(s.get("text"), "speech.text"), s.get("voice", "en")
    if problem := voice_problem(voice):
        raise InputError(None, "speech.voice", problem)
    word = {"text": text, "voice": voice}
    try:
        audio = speech.utterance(word, speech.Speaker(), rng)
    except InputError as exc:
        if exc.field != "wave":
            raise
        raise InputError(None, "speech.text", f"eSpeak NG says nothing for {text!r}") from None
    audio = (np.round(np.clip(audio, -1, 1) * 32767) / 32767).astype(np.float32)
    return audio, {"kind": "word", **word}, text


def word_text(value, field: str) -> str:
    """A typed word: 1-40 printable characters (no control or direction marks), trimmed."""
    n = LIMITS["max_word_chars"]
    if not isinstance(value, str) or not value.strip() or len(value) > n:
        raise InputError(None, field, f"type a word of 1-{n} characters")
    if not plain_text(value):
        raise InputError(None, field, f"only printable characters, got {value!r:.60}")
    return value.strip()


_VOICE = re.compile(r"[A-Za-z0-9_-]{1,20}(\+[A-Za-z0-9_-]{1,20})?")


def voice_problem(voice) -> str | None:
    """Why ``voice`` is refused, or None: a language and an optional variant name, each
    a plain name (eSpeak NG reads a variant as a file: a path must never get there)."""
    if not isinstance(voice, str) or not _VOICE.fullmatch(voice):
        return f"not a voice name such as en or en+f2: {voice!r:.40}"
    return speech.voice_problem(voice)


def _gesture(value, rng) -> tuple[np.ndarray | None, dict]:
    g = _table(value, "gesture", ("none", "drawn", "lasa"))
    if g["kind"] == "none":
        return None, {"kind": "none"}
    if g["kind"] == "lasa":
        from gavagai.teacher.demos import make_gesture
        from gavagai.teacher.lasa import lasa_shapes

        shape = g.get("shape")
        if shape not in lasa_shapes():
            raise InputError(None, "gesture.shape", f"unknown LASA shape {shape!r:.40}")
        return make_gesture(shape, rng), {"kind": "lasa", "shape": shape}
    pts = g.get("points")
    n = LIMITS["max_gesture_points"]
    if not isinstance(pts, list) or not 10 <= len(pts) <= n:
        raise InputError(None, "gesture.points", f"draw a gesture: 10-{n} points")
    try:
        p = json_numbers(pts)
    except ValueError:
        p = np.zeros(0)
    if p.shape != (len(pts), 2) or not np.isfinite(p).all() or np.abs(p).max() > 10:
        raise InputError(None, "gesture.points", "expected [x, y] pad coordinates in [-1, 1]")
    if np.linalg.norm(p.max(0) - p.min(0)) < 0.1:
        raise InputError(None, "gesture.points", "the gesture is too small to have a shape")
    return p, {"kind": "drawn", "points": len(p)}


def parse_context(body, recordings: Recordings, physics, extra: tuple[str, ...] = ()) -> Context:
    """The context part of a demonstration or test request (``extra``: the endpoint's
    other keys)."""
    if not isinstance(body, dict):
        raise InputError(None, None, "expected a JSON object")
    known_keys(body, None, (*CONTEXT_KEYS, *extra))
    obj, start = _xy(body.get("object"), "object"), _xy(body.get("start"), "start")
    if not physics.reachable_mask(obj):
        raise InputError(None, "object", f"({obj[0]:g}, {obj[1]:g}) is off the table")
    if not physics.reachable(start):
        raise InputError(None, "start", f"({start[0]:g}, {start[1]:g}) is out of the arm's reach")
    rng = _seed(body.get("object"), body.get("start"), body.get("speech"), body.get("gesture"))
    audio, said, label = _speech(body.get("speech"), recordings, rng)
    gesture, gest = _gesture(body.get("gesture"), rng)
    if label == "silent" and gest["kind"] != "none":
        label = f"gesture-{gest.get('shape', 'drawn')}"
    given = body.get("label")
    if given is not None and not (isinstance(given, str) and not given.strip()):
        n = LIMITS["max_label_chars"]
        if not isinstance(given, str) or len(given) > n or not plain_text(given):
            raise InputError(None, "label", f"a task label is 1-{n} printable characters")
        label = given.strip()
    contact = body.get("contact", False)
    if not isinstance(contact, bool):
        raise InputError(None, "contact", "expected true or false")
    return Context(obj, start, audio, gesture, label, contact, {"speech": said, "gesture": gest})


def episode(ctx: Context, role: str) -> Episode:
    return Episode(
        id="",
        role=role,
        task=ctx.label,
        object=ctx.object,
        start=ctx.start,
        audio=ctx.audio,
        sample_rate=speech.SAMPLE_RATE,
        gesture=ctx.gesture,
        object_contact=ctx.contact,
    )


def parse_path(value, start: np.ndarray, physics) -> tuple[np.ndarray, np.ndarray, float]:
    """The drawn hand path: times from the pointer events' timestamps, paper units,
    the movement only (:func:`movement`); and the seconds of rest left out.

    Refused when it is not a sampled movement (too few samples, times that do not
    increase, sampled below 50 Hz, no movement), does not begin at the hand start,
    leaves the arm's reach, or is faster than the arm's hand can move.
    """
    from gavagai.teacher.pathfile import validate_path
    from gavagai.teacher.workspace import reach_description

    if not isinstance(value, dict):
        raise InputError(None, "path", "expected {t: [...], xy: [[x, y], ...]}")
    known_keys(value, "path", ("t", "xy"))
    t, xy = value.get("t"), value.get("xy")
    n = LIMITS["max_path_samples"]
    if not isinstance(t, list) or not isinstance(xy, list) or not 2 <= len(t) <= n:
        raise InputError(None, "path", f"draw a movement: 2-{n} samples of t and xy")
    try:
        t, xy = json_numbers(t), json_numbers(xy)
    except ValueError:
        raise InputError(None, "path", "t and xy must hold numbers") from None
    if t.shape != (len(xy),) or xy.shape != (len(t), 2):
        raise InputError(None, "path", "one [x, y] per time")
    t = t - t[0]
    validate_path(t, xy, "path")
    drawn_s = t[-1]
    t, xy = movement(t, xy)
    _check_timing(t)
    if np.linalg.norm(xy[0] - start) > LIMITS["start_tolerance"]:
        raise InputError(None, "path.xy[0]", "the movement must begin at the hand start")
    bad = np.flatnonzero(~physics.reachable_mask(xy))
    if len(bad):
        x, y = xy[bad[0]]
        raise InputError(
            None,
            "path",
            f"out of reach at ({x:.2f}, {y:.2f}), {t[bad[0]]:.2f} s in: {reach_description()}",
        )
    _check_speed(t, xy)
    return t, xy, round(float(drawn_s - t[-1]), 3)


def movement(t: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The path from the last rest sample before the hand moves to its arrival.

    How long the teacher rests before moving or before releasing the button is
    not part of the demonstration, and the learner must not get it: a rest at the
    end of a closed figure teaches the policy "stop here" on the figure
    (measured: three squares drawn with a 0.5 s rest before the release, and the
    reproduced hand stops at the first corner it reaches, coverage 0.07; 0.2 s
    rests still pass). On a loaded machine the release event itself comes late,
    so the rest's length depends on the machine. Samples within ``still`` of the
    first (last) position are the rest. So the path ends where the hand comes
    to rest, as the scripted teacher's paths do (``response_path``), and the end
    is held, as theirs is, up to the next whole control period, so that the
    body's replay reaches it.
    """
    from gavagai.teacher.demos import _whole_periods

    tol = LIMITS["still"]
    left = np.flatnonzero(np.linalg.norm(xy - xy[0], axis=1) > tol)
    away = np.flatnonzero(np.linalg.norm(xy - xy[-1], axis=1) > tol)
    if not len(left) or not len(away):
        raise InputError(None, "path", f"no movement: the hand stayed within {tol:g} units")
    first, last = left[0] - 1, away[-1] + 1
    t, xy = t[first : last + 1] - t[first], xy[first : last + 1]
    return _whole_periods(t, xy, CONTROL_RATE_HZ)


def _check_timing(t: np.ndarray) -> None:
    lo, hi = LIMITS["min_demo_s"], LIMITS["max_demo_s"]
    if not lo <= t[-1] <= hi:
        raise InputError(None, "path.t", f"the movement lasts {t[-1]:.2f} s; {lo:g}-{hi:g} s")
    rate = (len(t) - 1) / t[-1]
    gap = float(np.diff(t).max())
    if rate < LIMITS["min_rate_hz"] or gap > LIMITS["max_gap_s"]:
        raise InputError(
            None,
            "path.t",
            f"sampled at {rate:.0f} Hz with gaps up to {gap * 1000:.0f} ms; the studio needs "
            f">= {LIMITS['min_rate_hz']:g} Hz and gaps <= {LIMITS['max_gap_s'] * 1000:.0f} ms",
        )


def _check_speed(t: np.ndarray, xy: np.ndarray) -> None:
    """The hand's speed as the body replays it (chords of the policy periods)."""
    h = 1.0 / CONTROL_RATE_HZ
    tk = np.arange(int(np.floor(t[-1] / h + 1e-9)) + 1) * h
    nodes = np.stack([np.interp(tk, t, xy[:, i]) for i in range(2)], 1)
    speed = np.linalg.norm(np.diff(nodes, axis=0), axis=1) / h
    if len(speed) and speed.max() > MAX_SPEED:
        k = int(np.argmax(speed))
        raise InputError(
            None,
            "path",
            f"too fast for the arm: {speed[k]:.1f} units/s at {tk[k]:.2f} s; its hand moves "
            f"at most {MAX_SPEED:g} units/s",
        )


def replay_demonstration(ep: Episode, env) -> dict:
    """Kinesthetic replay of ``ep``'s path; fills ``ep.perceived``; refuses a failed one.

    Returns the achieved path and the tracking error (the hand against the drawn
    path at the policy rate, paper units) for the page.
    """
    from gavagai.body.run import replay

    run = replay(ep.path_t, ep.path_xy, ep.object, env=env, object_contact=ep.object_contact)
    if run.failure is not None:
        raise InputError(None, "path", f"the body could not replay it: {run.failure}")
    drawn = np.stack([np.interp(run.times, ep.path_t, ep.path_xy[:, i]) for i in range(2)], 1)
    err = np.linalg.norm(run.hand - drawn, axis=1)
    if err.max() > LIMITS["max_tracking_error"]:
        raise InputError(
            None,
            "path",
            f"the arm could not follow it: {err.max():.2f} units off at "
            f"{run.times[int(err.argmax())]:.2f} s",
        )
    ep.perceived = Percept.of_run(run)
    return {
        "tracking_rms": float(f"{np.sqrt(np.mean(err**2)):.3g}"),
        "tracking_max": float(f"{err.max():.3g}"),
        "duration_s": round(float(run.duration), 3),
    }
