"""One lesson on disk: a dataset folder (``docs/dataset.md``) with one writer.

Every accepted demonstration (and every test context) is written the moment it is
accepted: its member files first (each atomically, under names no other record
uses), then the manifest, atomically. The manifest is the commit: a server killed
at any point leaves either the old manifest or the new one, and member files that
no manifest names are removed when the lesson is opened again. So the folder is
always a dataset ``gavagai run SPEC --dataset DIR`` can read (once it holds a test
context), and reopening it shows the lesson as it was.

One :class:`Lesson` per folder and process; its lock serialises every change, so
two browser tabs on one lesson see the same records in the same order. Ids are
made by the server (``d000``, ``t000``, ...), never taken from a request. One
process per folder: a second server on a folder another one serves is refused
(an exclusive ``flock`` on :data:`LOCK_FILE`, released when the process ends),
since it would remove the first one's files in flight as orphans and both would
number their records alike.
"""

from __future__ import annotations

import fcntl
import json
import os
import re
import threading
from pathlib import Path

import numpy as np

from gavagai.errors import InputError
from gavagai.io import write_bytes_atomic, write_text_atomic
from gavagai.teacher.dataset import (
    FORMAT,
    MEMBERS,
    episode_record,
    load_dataset,
    manifest_text,
)
from gavagai.teacher.dataset import wav_bytes as wav_bytes  # the page's audio (app.py)
from gavagai.teacher.demos import Episode
from gavagai.teacher.speech import SAMPLE_RATE

_ID = re.compile(r"([dt])(\d{3,6})")

#: The file in a lesson folder whose lock says a server has it open.
LOCK_FILE = ".lesson.lock"
_HELD: dict[Path, list[int]] = {}  # folder -> [locked descriptor, lessons open on it]


def _hold(folder: Path) -> None:
    """Lock ``folder`` for this process, or refuse: another process has it open."""
    key = folder.resolve()
    if key in _HELD:
        _HELD[key][1] += 1
        return
    try:
        fd = os.open(key / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError as exc:
        raise InputError(
            folder, "--data", f"cannot lock the lesson ({exc.strerror}): is the folder writable?"
        ) from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        raise InputError(
            folder, "--data", "is open in another gavagai studio: stop that one first"
        ) from None
    _HELD[key] = [fd, 1]


def _release(folder: Path) -> None:
    """One lesson fewer open on ``folder``; the last one unlocks it (closing the
    descriptor drops the lock)."""
    key = folder.resolve()
    held = _HELD.get(key)
    if held is None:
        return
    held[1] -= 1
    if held[1] == 0:
        del _HELD[key]
        os.close(held[0])


class Lesson:
    """The lesson folder ``folder`` (created if missing) and its records, in order."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self.lock = threading.RLock()
        #: Bumped on every change of the demonstrations: a learned model knows which
        #: lesson it learned (test contexts do not change it).
        self.version = 0
        #: Bumped on every write: a page polls it to see another tab's changes.
        self.revision = 0
        self.records: list[dict] = []
        self._closed = False
        self._open()

    def close(self) -> None:
        """Let another server open the folder once no lesson of this process has it
        open (the server's shutdown calls this; closing twice is closing once)."""
        with self.lock:
            if not self._closed:
                self._closed = True
                _release(self.folder)

    # ------------------------------------------------------------------ opening
    def _open(self) -> None:
        if self.folder.exists() and not self.folder.is_dir():
            raise InputError(self.folder, None, "not a folder: --data names a lesson folder")
        self.folder.mkdir(parents=True, exist_ok=True)
        mpath = self.folder / "manifest.json"
        if not mpath.exists() and any(
            p.name not in ("studio", LOCK_FILE) for p in self.folder.iterdir()
        ):  # a user's folder is left as it was (no lock file either)
            raise InputError(
                self.folder, None, "holds files but no manifest.json: not a lesson folder"
            )
        if mpath.exists():
            try:
                manifest = json.loads(mpath.read_text("utf-8"))
            except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
                raise InputError(mpath, None, f"not a lesson manifest ({exc})") from None
            if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
                raise InputError(mpath, "format", f"expected {FORMAT!r}: not a lesson folder")
            self.records = list(manifest.get("records") or [])
            if self.records:
                load_dataset(self.folder)  # refuse a damaged lesson before serving it
        _hold(self.folder)  # before anything is removed or written: one server a folder
        self._remove_orphans()

    def _remove_orphans(self) -> None:
        """Member files no manifest names: what a killed server was writing."""
        named = {
            rec.get(k)
            for rec in self.records
            for k in ("audio", "path", "gesture")
            if isinstance(rec.get(k), str)
        }
        for sub in MEMBERS:
            d = self.folder / sub
            if not d.is_dir():
                continue
            for p in d.iterdir():
                if p.is_file() and f"{sub}/{p.name}" not in named:
                    p.unlink()
        for p in self.folder.glob(".manifest.json.*.part"):
            p.unlink()

    # ------------------------------------------------------------------ writing
    def _next_id(self, role: str) -> str:
        prefix = role[0]
        used = [
            int(m.group(2))
            for rec in self.records
            if (m := _ID.fullmatch(str(rec.get("id", "")))) and m.group(1) == prefix
        ]
        return f"{prefix}{max(used, default=-1) + 1:03d}"

    def _write_manifest(self) -> None:
        text = manifest_text(self.records, SAMPLE_RATE)
        write_text_atomic(self.folder / "manifest.json", text)
        self.revision += 1

    def add(self, ep: Episode, studio: dict) -> dict:
        """Store ``ep`` (its id is set here) with the studio's notes; return its record.

        ``studio`` holds what the page shows about the episode (the word said, the
        gesture's source, the tracking error); the learner never reads it.
        """
        with self.lock:
            ep.id = self._next_id(ep.role)
            rec, files = episode_record(ep)
            rec["studio"] = studio
            for rel, data in files.items():
                write_bytes_atomic(self.folder / rel, data)
            self.records.append(rec)
            try:
                self._write_manifest()
            except BaseException:
                self.records.pop()
                raise
            self.version += ep.role == "demo"
            return rec

    def delete(self, episode_id: str) -> dict | None:
        """Remove one record (undo); its files go after the manifest no longer names them."""
        with self.lock:
            found = [r for r in self.records if r.get("id") == episode_id]
            if not found:
                return None
            rec = found[0]
            self.records = [r for r in self.records if r is not rec]
            self._write_manifest()
            self.version += rec.get("role") == "demo"
            for k in ("audio", "path", "gesture"):
                if rec.get(k):
                    (self.folder / rec[k]).unlink(missing_ok=True)
            return rec

    # ------------------------------------------------------------------ reading
    def snapshot(self) -> tuple[int, list[dict]]:
        """The lesson's version and a copy of its records, taken together."""
        with self.lock:
            return self.version, [dict(r) for r in self.records]

    def episodes(self) -> tuple[int, list[Episode]]:
        """The lesson as the learner reads it (through the dataset loader), and its version."""
        with self.lock:
            if not self.records:
                return self.version, []
            return self.version, load_dataset(self.folder)

    def hand_path(self, rec: dict) -> dict:
        """The drawn and the achieved hand path of a demonstration record (for the page)."""
        with np.load(self.folder / rec["path"], allow_pickle=False) as z:
            out = {"xy": np.round(z["xy"], 4).tolist()}
            if "perceived_hand" in z:
                out["achieved"] = np.round(z["perceived_hand"], 4).tolist()
        return out
