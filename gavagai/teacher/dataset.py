"""Demonstration datasets on disk (format documented in ``docs/dataset.md``).

A dataset is a folder::

    manifest.json          format, version, sample rate, one record per episode
    audio/<id>.wav         what the microphone heard (16-bit PCM)
    paths/<id>.npz         demonstrations: the hand path t, xy; and, once replayed,
                           what the body did (perceived_t, perceived_hand,
                           perceived_velocity, perceived_object)
    gestures/<id>.npy      the gesture's 2-D path, when there is one

Records hold ``id``, ``role`` ("demo" or "test"), ``object`` and ``start`` (paper
units), ``object_contact`` (did the teacher's hand touch the object), file names,
and ``task`` (ground truth: read by the evaluation only). A user can bring their
own demonstrations (their WAV files and hand paths) by writing this layout.
"""

from __future__ import annotations

import io
import json
import os
import shutil
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import soundfile as sf

from gavagai.errors import InputError
from gavagai.teacher.demos import Episode, Percept
from gavagai.teacher.pathfile import validate_path
from gavagai.teacher.spec import MAX_TASK_NAME, plain_text
from gavagai.teacher.speech import SAMPLE_RATE

FORMAT = "gavagai-demonstrations"
VERSION = 1


#: The member folders: what the microphone heard, the hand paths, the gestures.
MEMBERS = ("audio", "paths", "gestures")


def wav_bytes(wave: np.ndarray, sample_rate: int = SAMPLE_RATE) -> bytes:
    """Mono 16-bit PCM WAV of a float wave in [-1, 1] (what the dataset stores)."""
    pcm = np.round(np.clip(wave, -1, 1) * 32767).astype(np.int16)
    buf = io.BytesIO()
    sf.write(buf, pcm, sample_rate, subtype="PCM_16", format="WAV")
    return buf.getvalue()


def _npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """What ``np.savez_compressed`` writes, with a fixed member date: the same
    episode gives the same bytes on every run (numpy stamps the current time)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for name, a in arrays.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            with z.open(info, "w", force_zip64=True) as f:
                np.lib.format.write_array(f, np.asanyarray(a), allow_pickle=False)
    return buf.getvalue()


def _npy_bytes(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, np.asarray(a, float))
    return buf.getvalue()


def episode_record(ep: Episode) -> tuple[dict, dict[str, bytes]]:
    """``ep``'s manifest record and its member files' bytes, by path relative to the folder.

    The one place a record is made: :func:`save_dataset` and the studio's lesson
    (:mod:`gavagai.studio.lesson`) write the same record and the same bytes for
    the same episode, so a lesson is a dataset like any other.
    """
    rec = {
        "id": ep.id,
        "role": ep.role,
        "task": ep.task,
        "object": [float(v) for v in ep.object],
        "start": [float(v) for v in ep.start],
        "object_contact": bool(ep.object_contact),
        "audio": f"audio/{ep.id}.wav",
        "path": None,
        "gesture": None,
    }
    files = {rec["audio"]: wav_bytes(ep.audio, ep.sample_rate)}
    if ep.path_t is not None:
        rec["path"] = f"paths/{ep.id}.npz"
        arrays = {"t": ep.path_t, "xy": ep.path_xy}
        if ep.perceived is not None:
            arrays.update(ep.perceived.arrays())
        files[rec["path"]] = _npz_bytes(arrays)
    if ep.gesture is not None:
        rec["gesture"] = f"gestures/{ep.id}.npy"
        files[rec["gesture"]] = _npy_bytes(ep.gesture)
    return rec, files


def manifest_text(records: list[dict], sample_rate: int | None) -> str:
    """``manifest.json``'s text for ``records`` (``sample_rate`` None: they differ)."""
    manifest = {
        "format": FORMAT,
        "version": VERSION,
        "sample_rate": sample_rate,
        "records": records,
    }
    return json.dumps(manifest, indent=1)


def save_dataset(episodes: list[Episode], folder: str | Path) -> Path:
    """Write ``episodes`` to ``folder`` atomically (built aside, then moved in)."""
    folder = Path(folder)
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=folder.parent, prefix=f".{folder.name}."))
    try:
        for sub in MEMBERS:
            (tmp / sub).mkdir()
        records = []
        for ep in episodes:
            rec, files = episode_record(ep)
            for rel, data in files.items():
                (tmp / rel).write_bytes(data)
            records.append(rec)
        rates = {ep.sample_rate for ep in episodes}
        sample_rate = rates.pop() if len(rates) == 1 else None
        (tmp / "manifest.json").write_text(manifest_text(records, sample_rate))
        if folder.exists():
            shutil.rmtree(folder)
        os.replace(tmp, folder)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return folder


def _xy(value, src, field, reachable=None) -> np.ndarray:
    """A point ``[x, y]`` of numbers (not true/false), inside the workspace if asked."""
    from gavagai.teacher.pathfile import json_numbers

    try:
        a = json_numbers(value) if isinstance(value, list) else None
    except ValueError:
        a = None
    if a is None or a.shape != (2,) or not np.isfinite(a).all():
        raise InputError(src, field, f"expected [x, y] numbers, got {value!r:.60}")
    if reachable is not None and not reachable(a[None])[0]:
        raise InputError(
            src, field, f"({a[0]:g}, {a[1]:g}) is out of the arm's reach (paper units)"
        )
    return a


#: Longest utterance a record may hold (seconds): a word or two, not a recording session.
MAX_AUDIO_S = 30.0

#: Shortest: one MFCC window (512 samples at 22 050 Hz, 23 ms); a shorter sound is
#: padded by librosa with a warning and heard as nothing.
MIN_AUDIO_S = 0.025


def _read_manifest(folder: Path) -> tuple[Path, list]:
    if not folder.is_dir():
        raise InputError(folder, None, "not a folder: a dataset is a folder with manifest.json")
    mpath = folder / "manifest.json"
    try:
        manifest = json.loads(mpath.read_bytes().decode("utf-8"))
    except FileNotFoundError:
        raise InputError(mpath, None, "no such file: not a dataset folder") from None
    except UnicodeDecodeError:
        raise InputError(mpath, None, "not UTF-8 text") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise InputError(mpath, None, f"not valid JSON ({exc})") from None
    if not isinstance(manifest, dict):
        raise InputError(mpath, None, f"expected a JSON object, got {type(manifest).__name__}")
    if manifest.get("format") != FORMAT:
        raise InputError(mpath, "format", f"expected {FORMAT!r}, got {manifest.get('format')!r}")
    if manifest.get("version") != VERSION:
        raise InputError(mpath, "version", f"unsupported version {manifest.get('version')!r}")
    records = manifest.get("records")
    if not isinstance(records, list) or not records:
        raise InputError(mpath, "records", "expected a non-empty list")
    rate = manifest.get("sample_rate")
    if rate is not None and (isinstance(rate, bool) or not isinstance(rate, int) or rate <= 0):
        raise InputError(
            mpath, "sample_rate", f"expected a whole number of Hz or null, got {rate!r}"
        )
    return mpath, records


def _member(folder: Path, value, mpath: Path, field: str, suffix: str) -> Path:
    """A file named by the manifest: relative, inside the dataset folder, the right suffix."""
    if not isinstance(value, str) or not value:
        raise InputError(
            mpath, field, f"expected a file name relative to the folder, got {value!r}"
        )
    path = (folder / value).resolve()
    if Path(value).is_absolute() or folder.resolve() not in path.parents:
        raise InputError(mpath, field, f"{value!r} is outside the dataset folder")
    if path.suffix.lower() != suffix:
        raise InputError(mpath, field, f"{value!r}: expected a {suffix} file")
    return path


def _riff_truncated(path: Path) -> bool:
    """Whether a RIFF/WAVE file's data chunk claims more bytes than the file holds.

    libsndfile silently reads what is there, so a half-copied file would pass.
    """
    import struct

    with open(path, "rb") as f:
        head = f.read(12)
        if head[:4] != b"RIFF" or head[8:12] != b"WAVE":
            return False
        size = path.stat().st_size
        while True:
            chunk = f.read(8)
            if len(chunk) < 8:
                return False
            cid, n = chunk[:4], struct.unpack("<I", chunk[4:])[0]
            if cid == b"data":
                return f.tell() + n > size
            f.seek(n + (n & 1), 1)


def _read_audio(path: Path) -> np.ndarray:
    """Any common WAV layout (8-32-bit PCM or float, mono or more channels, any rate),
    mixed to mono and resampled to the teacher's rate; anything else refused."""
    import librosa

    from gavagai.teacher.speech import SAMPLE_RATE

    try:
        info = sf.info(path)
        if info.subtype == "PCM_16":  # as save_dataset wrote it: exact round trip
            pcm, sr = sf.read(path, dtype="int16", always_2d=True)
            audio = pcm.astype(np.float32) / 32767
        else:
            audio, sr = sf.read(path, dtype="float32", always_2d=True)
    except Exception as exc:
        raise InputError(path, None, f"cannot read audio ({exc})") from None
    if len(audio) < info.frames or _riff_truncated(path):
        raise InputError(path, None, "truncated: the file is shorter than its header says")
    if not len(audio) or not np.isfinite(audio).all():
        raise InputError(path, None, "empty, or holds NaN or infinite samples")
    if len(audio) > MAX_AUDIO_S * sr:
        raise InputError(path, None, f"{len(audio) / sr:.1f} s long; at most {MAX_AUDIO_S:g} s")
    if len(audio) < MIN_AUDIO_S * sr:
        raise InputError(
            path, None, f"{len(audio) / sr * 1000:.0f} ms long; at least {MIN_AUDIO_S * 1000:g} ms"
        )
    wave = np.clip(audio.mean(axis=1), -1.0, 1.0)
    if sr != SAMPLE_RATE:
        wave = librosa.resample(wave, orig_sr=sr, target_sr=SAMPLE_RATE)
    return wave.astype(np.float32)


def _array(z, key: str, path: Path, shape: tuple) -> np.ndarray:
    """Array ``key`` of an ``.npz``: finite floats of the given shape (-1: any length)."""
    from gavagai.teacher.pathfile import real_array

    if key not in z:
        raise InputError(path, key, "missing array")
    try:
        a = real_array(z[key], path, key)
    except (TypeError, ValueError) as exc:
        raise InputError(path, key, f"not numbers ({exc})") from None
    if a.ndim != len(shape) or any(s not in (-1, n) for s, n in zip(shape, a.shape, strict=True)):
        raise InputError(path, key, f"shape {a.shape}: expected {shape} (-1: any)")
    if not np.isfinite(a).all():
        raise InputError(path, key, "holds NaN or infinite values")
    return a


def _read_path(ep: Episode, ppath: Path, reachable) -> None:
    from gavagai.teacher.pathfile import check_npz

    check_npz(ppath)
    try:
        z = np.load(ppath, allow_pickle=False)
    except Exception as exc:
        raise InputError(ppath, None, f"cannot read ({exc})") from None
    with z:
        ep.path_t = _array(z, "t", ppath, (-1,))
        ep.path_xy = _array(z, "xy", ppath, (len(ep.path_t), 2))
        if any(f"perceived_{k}" in z for k in Percept.names()):
            n = len(_array(z, "perceived_t", ppath, (-1,)))
            ep.perceived = Percept(
                **{
                    k: _array(z, f"perceived_{k}", ppath, (n,) if k == "t" else (n, 2))
                    for k in Percept.names()
                }
            )
    validate_path(ep.path_t, ep.path_xy, ppath)
    if ep.perceived is not None:  # what the body did: a sampled movement as well
        t = ep.perceived.t
        if len(t) < 2 or not (np.diff(t) > 0).all():
            raise InputError(
                ppath, "perceived_t", f"{len(t)} samples: expected 2 or more at increasing times"
            )
    bad = np.flatnonzero(~reachable(ep.path_xy))
    if len(bad):
        x, y = ep.path_xy[bad[0]]
        raise InputError(
            ppath, f"xy[{bad[0]}]", f"({x:g}, {y:g}) is out of the arm's reach (paper units)"
        )


def _read_gesture(gpath: Path) -> np.ndarray:
    try:
        g = np.asarray(np.load(gpath, allow_pickle=False), float)
    except Exception as exc:
        raise InputError(gpath, None, f"cannot read ({exc})") from None
    if g.ndim != 2 or g.shape[1] != 2 or len(g) < 2 or not np.isfinite(g).all():
        raise InputError(gpath, None, f"gesture shape {g.shape}: expected finite (N>=2, 2)")
    return g


def _record(folder: Path, mpath: Path, rec, i: int, reachable) -> Episode:
    from gavagai.io import is_safe_name
    from gavagai.teacher.speech import SAMPLE_RATE

    where = f"records[{i}]"
    if not isinstance(rec, dict):
        raise InputError(mpath, where, f"expected an object, got {type(rec).__name__}")
    for key in ("id", "role", "object", "start", "audio"):
        if key not in rec:
            raise InputError(mpath, f"{where}.{key}", "missing")
    if not isinstance(rec["id"], str) or not is_safe_name(rec["id"]):
        raise InputError(
            mpath, f"{where}.id", f"{rec['id']!r}: use letters, digits and _ . + - (at most 128)"
        )
    if rec["role"] not in ("demo", "test"):
        raise InputError(mpath, f"{where}.role", f"expected 'demo' or 'test', got {rec['role']!r}")
    if not isinstance(rec.get("object_contact", False), bool):
        raise InputError(
            mpath,
            f"{where}.object_contact",
            f"expected true or false, got {rec['object_contact']!r}",
        )
    task = rec.get("task", "")
    if not isinstance(task, str) or len(task) > MAX_TASK_NAME or not plain_text(task):
        raise InputError(
            mpath,
            f"{where}.task",
            f"a task label is text of 0-{MAX_TASK_NAME} printable characters, got {task!r:.60}",
        )
    ep = Episode(
        id=rec["id"],
        role=rec["role"],
        task=task,
        object=_xy(rec["object"], mpath, f"{where}.object", reachable),
        start=_xy(rec["start"], mpath, f"{where}.start", reachable),
        audio=_read_audio(_member(folder, rec["audio"], mpath, f"{where}.audio", ".wav")),
        sample_rate=SAMPLE_RATE,
        object_contact=bool(rec.get("object_contact", False)),
    )
    if rec.get("path"):
        _read_path(ep, _member(folder, rec["path"], mpath, f"{where}.path", ".npz"), reachable)
    elif ep.role == "demo":
        raise InputError(mpath, f"{where}.path", "a demonstration needs a hand path")
    if rec.get("gesture"):
        ep.gesture = _read_gesture(
            _member(folder, rec["gesture"], mpath, f"{where}.gesture", ".npy")
        )
    return ep


def load_dataset(folder: str | Path) -> list[Episode]:
    """Read and check a whole dataset folder; every problem names the file and field.

    Audio comes back mono at the teacher's sample rate, whatever the WAV's layout.
    """
    folder = Path(folder)
    mpath, records = _read_manifest(folder)
    from gavagai.teacher.workspace import reachable

    episodes = [_record(folder, mpath, rec, i, reachable) for i, rec in enumerate(records)]
    seen: dict[str, int] = {}
    for i, ep in enumerate(episodes):
        if ep.id in seen:
            raise InputError(mpath, f"records[{i}].id", f"duplicate id {ep.id!r}")
        seen[ep.id] = i
    if not any(ep.role == "demo" for ep in episodes):
        raise InputError(mpath, "records", "no demonstration (role 'demo') to learn from")
    return episodes
