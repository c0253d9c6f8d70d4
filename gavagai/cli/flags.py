"""Checks of command-line flags shared by the commands: each refusal names the flag."""

from __future__ import annotations

import math
from pathlib import Path

from gavagai.errors import InputError
from gavagai.teacher.resources import MAX_VIDEO_FPS, MAX_VIDEO_SIDE

#: Video frame sizes and rates accepted on the command line: the spec's caps
#: (docs/spec.md, "Resource caps"); H.264 yuv420p needs even sizes.
VIDEO_SIZE = (16, MAX_VIDEO_SIDE)
VIDEO_FPS = (1, MAX_VIDEO_FPS)


def finite(value: float, flag: str, *, lo: float, hi: float) -> float:
    if not (math.isfinite(value) and lo <= value <= hi):
        raise InputError(None, flag, f"expected a number in [{lo:g}, {hi:g}], got {value!r}")
    return value


#: Policy rates accepted (Hz): the spec's documented range.
CONTROL_RATE = (1.0, 1000.0)


def control_rate(rate: float, flag: str = "--rate") -> float:
    """A policy rate in the documented range (the body fits whole physics steps in it)."""
    return finite(rate, flag, lo=CONTROL_RATE[0], hi=CONTROL_RATE[1])


def video_settings(width: int, height: int, fps: int) -> None:
    lo, hi = VIDEO_SIZE
    for flag, v in (("--width", width), ("--height", height)):
        if not (lo <= v <= hi) or v % 2:
            raise InputError(
                None, flag, f"expected an even number of pixels in [{lo}, {hi}], got {v}"
            )
    if not (VIDEO_FPS[0] <= fps <= VIDEO_FPS[1]):
        raise InputError(None, "--fps", f"expected an integer in {list(VIDEO_FPS)}, got {fps}")


def output_file(path: Path | None, flag: str, suffix: str, force: bool) -> None:
    """An output file: the right suffix, not a folder, not overwritten unless forced."""
    if path is None:
        return
    if path.suffix.lower() != suffix:
        raise InputError(path, flag, f"expected a {suffix} file name")
    if path.is_symlink():  # the atomic write would replace the link, dangling or not
        raise InputError(path, flag, "is a symbolic link; name a real file")
    if path.is_dir():
        raise InputError(path, flag, "is a folder; expected a file name")
    if path.parent.exists() and not path.parent.is_dir():
        raise InputError(path, flag, f"{path.parent} is not a folder")
    if path.exists() and not force:
        raise InputError(path, flag, "exists; pass --force to overwrite it")
