"""Hand-path files: a demonstration as data (times and 2-D hand positions).

Formats
-------
CSV (``.csv`` or any text): a header naming the columns ``t``, ``x``, ``y`` (any
order; other columns are ignored), one sample per line, ``#`` starts a comment.
Times in seconds, positions in paper units in the robot frame (x to the right,
y away from the robot).

NumPy (``.npz``): arrays ``t`` (N,) and ``xy`` (N, 2).

Every problem is reported as :class:`~gavagai.errors.InputError` naming the file
and the row or field.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from gavagai.errors import InputError
from gavagai.teacher.resources import MAX_DEMO_SECONDS

FORMAT_HELP = """\
PATH is a hand path: CSV with a header naming columns t,x,y (seconds; paper
units, robot frame: x right, y away from the robot; '#' starts a comment), or
.npz with arrays t (N,) and xy (N,2). At least 2 samples, strictly increasing
times, no NaN, every point within the arm's reach."""


def load_path(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read and validate a hand path: returns ``times`` (N,) and ``positions`` (N, 2)."""
    path = Path(path)
    if path.is_dir():
        raise InputError(path, None, "is a folder: name a .csv or .npz path file")
    if not path.is_file():
        raise InputError(path, None, "no such file")
    if path.suffix == ".npz":
        t, xy = _load_npz(path)
    else:
        t, xy = _load_csv(path)
    validate_path(t, xy, path)
    return t, xy


def _not_number(value) -> bool:
    """Whether nested lists hold anything but JSON numbers (iterative: any depth)."""
    stack = [value]
    while stack:
        v = stack.pop()
        if isinstance(v, list):
            stack.extend(v)
        elif isinstance(v, bool) or not isinstance(v, int | float):
            return True
    return False


def json_numbers(value) -> np.ndarray:
    """JSON numbers (in lists) as a float array; raises ValueError for anything else:
    ``true`` is no coordinate (numpy reads it as 1), nor ``"0.5"``, and an integer
    past a float's range (``1e400`` written out) is no distance on a table."""
    if _not_number(value):
        raise ValueError("expected numbers")
    try:
        return np.asarray(value, float)
    except (TypeError, OverflowError) as exc:
        raise ValueError(str(exc)) from None


def check_npz(path: Path) -> None:
    """Refuse a file that is not a zip archive: numpy calls any other file pickled data."""
    import zipfile

    if not zipfile.is_zipfile(path):
        raise InputError(path, None, "not an .npz file (not a zip archive of arrays)")


def real_array(a, path: Path, key: str) -> np.ndarray:
    """``a`` as floats; complex values are refused (numpy would drop their imaginary
    parts with a warning)."""
    a = np.asarray(a)
    if np.iscomplexobj(a):
        raise InputError(path, key, "holds complex numbers: expected real numbers")
    return np.asarray(a, float)


def _load_npz(path: Path) -> tuple[np.ndarray, np.ndarray]:
    check_npz(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in ("t", "xy") if k not in z]
            if missing:
                raise InputError(path, missing[0], f"missing array {missing[0]!r} (have {list(z)})")
            t = real_array(z["t"], path, "t").reshape(-1)
            xy = real_array(z["xy"], path, "xy")
    except InputError:
        raise
    except Exception as exc:
        raise InputError(path, None, f"not a readable .npz file ({exc})") from exc
    if xy.ndim != 2 or xy.shape[1] != 2 or len(xy) != len(t):
        raise InputError(
            path, "xy", f"shape {xy.shape} does not match t of length {len(t)}: expected (N, 2)"
        )
    return t, xy


def _load_csv(path: Path) -> tuple[np.ndarray, np.ndarray]:
    try:
        text = path.read_text(encoding="utf-8-sig")  # the byte-order mark spreadsheets write
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(path, None, f"cannot read ({exc})") from exc
    rows = [
        (i + 1, line)
        for i, line in enumerate(text.splitlines())
        if line.strip() and not line.lstrip().startswith("#")
    ]
    if not rows:
        raise InputError(path, "header", "empty file: expected a header 't,x,y'")
    header = [h.strip().lower() for h in next(csv.reader([rows[0][1]]))]
    cols = {}
    for name in ("t", "x", "y"):
        if name not in header:
            raise InputError(path, "header", f"missing column {name!r} (header is {header})")
        cols[name] = header.index(name)
    data = np.empty((len(rows) - 1, 3))
    for j, (lineno, line) in enumerate(rows[1:]):
        fields = next(csv.reader([line]))
        # A stray value is refused; the empty columns a spreadsheet's export adds are not.
        if len(fields) > len(header) and any(f.strip() for f in fields[len(header) :]):
            raise InputError(
                path, f"line {lineno}", f"{len(fields)} fields; the header names {len(header)}"
            )
        for k, name in enumerate(("t", "x", "y")):
            try:
                data[j, k] = float(fields[cols[name]])
            except (IndexError, ValueError):
                value = fields[cols[name]] if cols[name] < len(fields) else "<missing>"
                raise InputError(
                    path, f"line {lineno} ({name})", f"not a number: {value!r}"
                ) from None
    return data[:, 0], data[:, 1:]


def validate_path(t: np.ndarray, xy: np.ndarray, source: str | Path | None = None) -> None:
    """Checks shared by every format (and by demonstrations built in memory)."""
    if len(t) < 2:
        raise InputError(source, "samples", f"{len(t)} sample(s): a path needs at least 2")
    bad = ~np.isfinite(np.c_[t, xy])
    if bad.any():
        i, k = np.argwhere(bad)[0]
        raise InputError(source, f"sample {i + 1} ({'txy'[k]})", "value is NaN or infinite")
    if t[-1] - t[0] > MAX_DEMO_SECONDS:  # a replay simulates every 2 ms of it
        raise InputError(
            source,
            "t",
            f"the path lasts {t[-1] - t[0]:.3g} s; at most {MAX_DEMO_SECONDS:g} s, "
            "as a spec's demonstrations",
        )
    dt = np.diff(t)
    if (dt <= 0).any():
        i = int(np.argmax(dt <= 0)) + 1
        raise InputError(
            source, f"sample {i + 1} (t)", f"times must increase: t={t[i]:g} follows t={t[i - 1]:g}"
        )
