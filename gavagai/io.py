"""Writing outputs safely: atomic files, owned output folders, work folders that never linger.

The rules every command follows (``docs/report.md``, "Output folders"):

- Files are written atomically (a temporary file beside the target, then
  ``os.replace``) with the permissions the user's umask gives, never 0600.
- A folder is *ours* only if it holds :data:`MARKER`, which lists every file and
  folder we wrote there, at any depth. ``--force`` replaces only such a folder,
  and only when it holds nothing but what its markers list (a subfolder may be
  vouched for by a marker of its own): a user's file in it, however deep, is
  never deleted.
- An output folder is built in a hidden *work folder* beside it and swapped in
  when complete. A work folder records the process that made it; one whose
  process is gone (a killed run) is removed by the next run that writes beside it.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import signal
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

from gavagai.errors import InputError

#: The file that marks a folder as written by gavagai (JSON: command, files, owns).
MARKER = ".gavagai-output.json"
#: Prefix of work folders beside an output folder (``.gavagai-work.<name>.<random>``).
WORK_PREFIX = ".gavagai-work."
#: Names that can become a file or folder name: no separator, no leading dot.
SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,127}")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_file(path: Path, suffix: str = ".part") -> Iterator[str]:
    """The one way gavagai writes a file: yield a temporary path beside ``path``;
    when the block ends, give it the umask's permissions (``mkstemp`` makes 0600)
    and move it over ``path``; if the block raises, remove it. A reader or a crash
    never sees half a file. ``suffix`` lets a writer pick its format by extension."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(fd)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically, with the umask's permissions."""
    with atomic_file(path) as tmp, open(tmp, "wb") as f:
        f.write(data)


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    write_bytes_atomic(path, text.encode("utf-8"))


def is_safe_name(name: str) -> bool:
    """Whether ``name`` can be used as one file or folder name (no path tricks)."""
    return bool(SAFE_NAME.fullmatch(name)) and ".." not in name


def name_part(text: str) -> str:
    """``text`` as part of one file name: every character but letters, digits and
    ``_ + -`` becomes ``_`` (a task named ``x/../../notes`` once wrote its video
    outside the output folder); "1-circle" stays as it is."""
    return re.sub(r"[^A-Za-z0-9_+-]", "_", text)


# --------------------------------------------------------------------------- output folders
def _inside(path: Path, folder: Path) -> bool:
    return path == folder or folder in path.parents


def check_output_folder(
    out: Path, *, force: bool, uses: list[Path] = (), field: str = "--out"
) -> None:
    """Refuse an output folder whose replacement could lose anything of the user's.

    ``uses`` are the inputs of the command (spec file, dataset folder): the output
    folder may not hold them. Raises :class:`InputError` naming ``field``.
    """
    if Path(out).is_symlink():  # a dangling link too
        raise InputError(
            out,
            field,
            "is a symbolic link; name a real folder (the output folder is replaced whole, "
            "which would replace the link)",
        )
    target = Path(out).resolve()
    cwd = Path.cwd().resolve()
    if _inside(cwd, target):
        raise InputError(out, field, "is the current folder or one above it; choose a new folder")
    for used in uses:
        if used is not None and _inside(Path(used).resolve(), target):
            raise InputError(out, field, f"holds {used}, which this command reads")
    if target.exists() and not target.is_dir():
        raise InputError(out, field, "exists and is not a folder")
    _check_writable(target.parent if not target.exists() else target, out, field)
    if target.exists() and any(target.iterdir()):
        if not force:
            raise InputError(out, field, "exists and is not empty; pass --force to replace it")
        _check_ours(target, out, field)


def _check_writable(folder: Path, out: Path, field: str) -> None:
    probe = folder
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise InputError(out, field, f"{probe} is a file, not a folder")
    try:
        fd, tmp = tempfile.mkstemp(dir=probe, prefix=".gavagai-probe.")
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise InputError(out, field, f"cannot write in {probe} ({exc.strerror})") from None


def _check_ours(target: Path, out: Path, field: str) -> None:
    """``--force`` replaces a folder only if gavagai wrote it and nothing else is in it."""
    marker = read_marker(target)
    if marker is None:
        raise InputError(
            out,
            field,
            f"was not written by gavagai (no {MARKER}); --force replaces only gavagai's own "
            "output folders: remove it yourself or choose another folder",
        )
    if "files" not in marker or _paths(marker, "files") is None:
        raise InputError(
            out,
            field,
            "was written by an older gavagai that did not list the files in its subfolders; "
            "remove it yourself or choose another folder",
        )
    foreign = _foreign(target)
    if foreign is not None:
        raise InputError(
            out, field, f"holds {foreign!r}, which gavagai did not write; move it out first"
        )


def listing(folder: Path) -> list[str]:
    """Every file and folder under ``folder`` but its marker: relative POSIX paths,
    folders ending in "/", links never followed (``rmtree`` removes the link only)."""
    folder = Path(folder)
    out = []
    for root, dirs, files in os.walk(folder, followlinks=False):
        rel = Path(root).relative_to(folder)
        for d in dirs:
            link = os.path.islink(os.path.join(root, d))
            out.append((rel / d).as_posix() + ("" if link else "/"))
        out += [(rel / f).as_posix() for f in files if (rel / f).as_posix() != MARKER]
    return sorted(out)


def _paths(marker: dict, key: str) -> list[str] | None:
    """A marker's list of relative paths, or None when it is not a list of strings."""
    value = marker.get(key, [])
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        return None
    return value


def _foreign(target: Path) -> str | None:
    """The first path under ``target`` that no marker in it lists, or None.

    Walking from the top: a subfolder's own marker vouches for what is under it
    only where a marker above lists or ``owns`` that subfolder (a sweep owns its
    runs' folders, whose markers are written as each run ends, before the sweep's
    is rewritten); ``owns`` also names summary files that are ours before they
    first exist. A marker that is not gavagai's, or whose lists are not lists of
    paths, vouches for nothing.
    """
    allowed: set[str] = set()
    for root, _, files in os.walk(target, followlinks=False):  # parents first
        if MARKER not in files:
            continue
        rel = Path(root).relative_to(target)
        prefix = "" if rel == Path(".") else rel.as_posix() + "/"
        marker = read_marker(Path(root))
        listed = None if marker is None else _paths(marker, "files")
        owns = None if marker is None else _paths(marker, "owns")
        if listed is None or owns is None or (prefix and prefix not in allowed):
            continue
        allowed |= {prefix + MARKER} | {prefix + f for f in [*listed, *owns]}
    parents: set[str] = set()
    for q in allowed:  # every folder above an allowed path
        parts = q.rstrip("/").split("/")[:-1]
        parents |= {"/".join(parts[: i + 1]) + "/" for i in range(len(parts))}
    for path in listing(target):
        if path not in allowed and path not in parents and _debris_of(path) not in allowed:
            return path.rstrip("/")
    return None


#: :func:`atomic_file`'s temporary name, ``.<name>.<8 random characters><suffix>``.
_TEMPORARY = re.compile(r"\.(?P<name>.+)\.[a-z0-9_]{8}(\.[A-Za-z0-9]+)?")


def _debris_of(path: str) -> str | None:
    """The file whose atomic write a killed process left ``path`` of, or None: the
    temporary of a file a marker lists is ours too (a sweep killed mid-write)."""
    head, _, name = path.rpartition("/")
    m = _TEMPORARY.fullmatch(name)
    return None if m is None else (f"{head}/" if head else "") + m.group("name")


def read_marker(folder: Path) -> dict | None:
    """The marker of a folder gavagai wrote, or None."""
    try:
        data = json.loads((Path(folder) / MARKER).read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and data.get("tool") == "gavagai" else None


def write_marker(folder: Path, command: str, owns: tuple[str, ...] = (), **extra: str) -> None:
    """Mark ``folder`` as gavagai's, listing what is in it now, at any depth (and
    ``extra`` facts); ``owns``: top-level files the command writes later, ours
    before they first exist."""
    data = {
        "tool": "gavagai",
        "command": command,
        "files": listing(folder),
        **({"owns": list(owns)} if owns else {}),
        **extra,
    }
    text = json.dumps(data, indent=1)
    write_text_atomic(Path(folder) / MARKER, text + "\n")


# --------------------------------------------------------------------------- work folders
_WORK_INFO = ".gavagai-work.json"


def process_alive(pid: int) -> bool:
    """Whether process ``pid`` exists (on this machine)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_work(parent: Path) -> list[Path]:
    """Remove work folders in ``parent`` whose process is gone (debris of a killed run)."""
    removed = []
    if not Path(parent).is_dir():
        return removed
    for p in Path(parent).iterdir():
        if not (p.name.startswith(WORK_PREFIX) and p.is_dir()):
            continue
        try:
            info = json.loads((p / _WORK_INFO).read_text())
            pid = int(info["pid"])
        except (OSError, ValueError, KeyError, TypeError):
            continue  # not a work folder we can vouch for: leave it
        if not process_alive(pid):
            shutil.rmtree(p, ignore_errors=True)
            removed.append(p)
    return removed


def make_work_folder(out: Path) -> Path:
    """A hidden folder beside ``out`` to build it in (see :func:`commit_work_folder`)."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_work(out.parent)
    work = Path(tempfile.mkdtemp(dir=out.parent, prefix=f"{WORK_PREFIX}{out.name}."))
    os.chmod(work, 0o777 & ~_umask())
    (work / _WORK_INFO).write_text(json.dumps({"pid": os.getpid()}))
    return work


def commit_work_folder(work: Path, out: Path, command: str, **extra: str) -> None:
    """Mark ``work`` as gavagai's and swap it in for ``out`` (checked beforehand)."""
    work, out = Path(work), Path(out)
    if out.exists() and any(out.iterdir()):  # checked before the run; a file may have come since
        _check_ours(out, out, "--out")
    (work / _WORK_INFO).unlink()
    write_marker(work, command, **extra)
    if out.exists():
        old = Path(tempfile.mkdtemp(dir=out.parent, prefix=f"{WORK_PREFIX}{out.name}.old."))
        (old / _WORK_INFO).write_text(json.dumps({"pid": os.getpid()}))
        os.replace(out, old / "replaced")
        os.replace(work, out)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(work, out)


@contextlib.contextmanager
def work_folder(out: Path, command: str) -> Iterator[Path]:
    """Build ``out`` in a work folder; swap it in on success, remove it on any failure."""
    work = make_work_folder(out)
    try:
        yield work
        commit_work_folder(work, out, command)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise


# --------------------------------------------------------------------------- interrupts
class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM: unwinds like Ctrl-C so that every ``finally`` cleans up."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


#: Signals received, and how deep we are in C code that calls back into Python.
_pending: list[int] = []
_deferring = [0]
#: The last signal our handler caught: a library that catches our Interrupted and
#: raises its own KeyboardInterrupt (Ray's ``get``) loses the signal's number.
_last = [0]


def received_signal() -> int | None:
    """The last SIGINT or SIGTERM caught since the handlers were installed."""
    return _last[0] or None


def _raise_interrupted(signum, frame) -> None:
    # Ignore further signals while unwinding, so cleanup is not interrupted.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    _last[0] = signum
    if _deferring[0]:
        _pending.append(signum)
    else:
        raise Interrupted(signum)


def raise_if_interrupted() -> None:
    """Raise :class:`Interrupted` for a signal received while interrupts were deferred
    (once: the signal is consumed)."""
    if _pending:
        signum = _pending[0]
        _pending.clear()
        raise Interrupted(signum)


@contextlib.contextmanager
def deferred_interrupts() -> Iterator[None]:
    """Hold SIGINT and SIGTERM while C code calls back into Python, then raise.

    An exception raised inside a ctypes callback (eSpeak NG's) is printed with a
    traceback and dropped by Python; the signal is recorded instead and raised as
    :class:`Interrupted` as soon as the C call has returned.
    """
    _deferring[0] += 1
    try:
        yield
    finally:
        _deferring[0] -= 1
    raise_if_interrupted()


def _redeliver(unraisable) -> None:
    """``sys.unraisablehook``: our :class:`Interrupted`, raised inside a C callback
    that no :func:`deferred_interrupts` covers (numba compiling through llvmlite's
    ctypes callbacks), was dropped by Python; send the signal again. Its handler
    runs at the next Python code outside the callback, and the run stops there
    (it used to go on and exit 0: ``tests/test_output_safety.py``)."""
    exc = unraisable.exc_value
    if not isinstance(exc, Interrupted):
        _previous_hook[0](unraisable)
        return
    import threading

    _handle_signals()
    # From another thread, a moment later: sent from here (signal.raise_signal), the
    # handler would run at once, inside this hook, and be dropped again. Should it
    # land in a callback once more, this hook sends it again.
    threading.Timer(0.005, os.kill, (os.getpid(), exc.signum)).start()


_previous_hook = [sys.unraisablehook]


def _handle_signals() -> None:
    signal.signal(signal.SIGINT, _raise_interrupted)
    signal.signal(signal.SIGTERM, _raise_interrupted)


def install_interrupt_handlers() -> None:
    """SIGINT and SIGTERM raise :class:`Interrupted` in the main thread, also when
    they arrive inside a C callback (:func:`_redeliver`)."""
    _pending.clear()
    _last[0] = 0
    _handle_signals()
    if sys.unraisablehook is not _redeliver:
        _previous_hook[0] = sys.unraisablehook
        sys.unraisablehook = _redeliver
