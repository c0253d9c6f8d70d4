"""Errors that reach the user as one clear line and exit status 2.

Every check on user input (spec files, path files, datasets) raises
:class:`InputError` naming the file and the field, so the command line can print
it without a traceback and before any output is written.
"""

from __future__ import annotations

from os import PathLike


class InputError(ValueError):
    """Bad user input: names the file, the field and what is wrong with it."""

    def __init__(self, source: str | PathLike | None, field: str | None, problem: str) -> None:
        self.source = None if source is None else str(source)
        self.field = field
        self.problem = problem
        # A flag names itself: "--rate: ..."; a file field: "spec.toml: tasks[0].gesture: ...".
        where = ": ".join(p for p in (self.source, field) if p) or "<input>"
        super().__init__(f"{where}: {problem}")


class RenderingUnavailable(RuntimeError):
    """Off-screen OpenGL could not be started."""


class OutOfReach(ValueError):
    """A hand position the arm cannot reach with its joints clear of their limits."""


def bad_argument(field: str, problem: str) -> ValueError:
    """An internal argument check failed: a bug in the caller, not user input.

    Raised as a plain :class:`ValueError`, so the command line shows its traceback
    and exits 1 instead of printing it as a refusal of the user's input.
    """
    return ValueError(f"{field}: {problem}")
