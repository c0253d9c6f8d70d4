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

import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import soundfile as sf

from gavagai.errors import InputError
from gavagai.teacher.demos import Episode
from gavagai.teacher.pathfile import validate_path

FORMAT = "gavagai-demonstrations"
VERSION = 1
_PERCEIVED = ("t", "hand", "velocity", "object")


def save_dataset(episodes: list[Episode], folder: str | Path) -> Path:
    """Write ``episodes`` to ``folder`` atomically (built aside, then moved in)."""
    folder = Path(folder)
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=folder.parent, prefix=f".{folder.name}."))
    try:
        for sub in ("audio", "paths", "gestures"):
            (tmp / sub).mkdir()
        records = []
        rates = {ep.sample_rate for ep in episodes}
        for ep in episodes:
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
            pcm = np.round(np.clip(ep.audio, -1, 1) * 32767).astype(np.int16)
            sf.write(tmp / rec["audio"], pcm, ep.sample_rate, subtype="PCM_16")
            if ep.path_t is not None:
                rec["path"] = f"paths/{ep.id}.npz"
                arrays = {"t": ep.path_t, "xy": ep.path_xy}
                arrays.update({f"perceived_{k}": v for k, v in ep.perceived.items()})
                np.savez_compressed(tmp / rec["path"], **arrays)
            if ep.gesture is not None:
                rec["gesture"] = f"gestures/{ep.id}.npy"
                np.save(tmp / rec["gesture"], ep.gesture)
            records.append(rec)
        manifest = {
            "format": FORMAT,
            "version": VERSION,
            "sample_rate": rates.pop() if len(rates) == 1 else None,
            "records": records,
        }
        (tmp / "manifest.json").write_text(json.dumps(manifest, indent=1))
        if folder.exists():
            shutil.rmtree(folder)
        os.replace(tmp, folder)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return folder


def _xy(value, src, field) -> np.ndarray:
    a = np.asarray(value, float) if isinstance(value, list) else None
    if a is None or a.shape != (2,) or not np.isfinite(a).all():
        raise InputError(src, field, f"expected [x, y] numbers, got {value!r}")
    return a


def load_dataset(folder: str | Path) -> list[Episode]:
    """Read a dataset folder; every problem names the file and field."""
    folder = Path(folder)
    mpath = folder / "manifest.json"
    try:
        manifest = json.loads(mpath.read_text())
    except FileNotFoundError:
        raise InputError(mpath, None, "no such file: not a dataset folder") from None
    except json.JSONDecodeError as exc:
        raise InputError(mpath, None, f"not valid JSON ({exc})") from None
    if manifest.get("format") != FORMAT:
        raise InputError(mpath, "format", f"expected {FORMAT!r}, got {manifest.get('format')!r}")
    if manifest.get("version") != VERSION:
        raise InputError(mpath, "version", f"unsupported version {manifest.get('version')!r}")
    records = manifest.get("records")
    if not isinstance(records, list) or not records:
        raise InputError(mpath, "records", "expected a non-empty list")
    episodes, seen = [], set()
    for i, rec in enumerate(records):
        where = f"records[{i}]"
        for key in ("id", "role", "object", "start", "audio"):
            if key not in rec:
                raise InputError(mpath, f"{where}.{key}", "missing")
        if rec["id"] in seen:
            raise InputError(mpath, f"{where}.id", f"duplicate id {rec['id']!r}")
        seen.add(rec["id"])
        if rec["role"] not in ("demo", "test"):
            raise InputError(
                mpath, f"{where}.role", f"expected 'demo' or 'test', got {rec['role']!r}"
            )
        apath = folder / rec["audio"]
        try:
            audio, sr = sf.read(apath, dtype="int16", always_2d=True)
            audio = (audio.astype(np.float32) / 32767).astype(np.float32)
        except Exception as exc:
            raise InputError(apath, None, f"cannot read audio ({exc})") from None
        ep = Episode(
            id=str(rec["id"]),
            role=rec["role"],
            task=str(rec.get("task", "")),
            object=_xy(rec["object"], mpath, f"{where}.object"),
            start=_xy(rec["start"], mpath, f"{where}.start"),
            audio=audio.mean(axis=1),
            sample_rate=int(sr),
            object_contact=bool(rec.get("object_contact", False)),
        )
        if rec.get("path"):
            ppath = folder / rec["path"]
            try:
                with np.load(ppath) as z:
                    ep.path_t, ep.path_xy = np.asarray(z["t"], float), np.asarray(z["xy"], float)
                    ep.perceived = {
                        k: np.asarray(z[f"perceived_{k}"])
                        for k in _PERCEIVED
                        if f"perceived_{k}" in z
                    }
            except KeyError as exc:
                raise InputError(ppath, str(exc).strip("'"), "missing array") from None
            except Exception as exc:
                raise InputError(ppath, None, f"cannot read ({exc})") from None
            if (
                ep.path_xy.ndim != 2
                or ep.path_xy.shape[1:] != (2,)
                or len(ep.path_xy) != len(ep.path_t)
            ):
                raise InputError(
                    ppath, "xy", f"shape {ep.path_xy.shape}: expected (N, 2) matching t"
                )
            validate_path(ep.path_t, ep.path_xy, ppath)
        elif ep.role == "demo":
            raise InputError(mpath, f"{where}.path", "a demonstration needs a hand path")
        if rec.get("gesture"):
            gpath = folder / rec["gesture"]
            try:
                ep.gesture = np.asarray(np.load(gpath), float)
            except Exception as exc:
                raise InputError(gpath, None, f"cannot read ({exc})") from None
            if ep.gesture.ndim != 2 or ep.gesture.shape[1] != 2 or len(ep.gesture) < 2:
                raise InputError(
                    gpath, None, f"gesture shape {ep.gesture.shape}: expected (N>=2, 2)"
                )
        episodes.append(ep)
    return episodes
