"""``gavagai generate --seed N [--tasks 3-10] > spec.toml``: a random experiment spec."""

from __future__ import annotations

import argparse
import sys

from gavagai.cli import command
from gavagai.errors import InputError


def register(sub) -> None:
    g = command(
        sub,
        "generate",
        cmd_generate,
        help="print a random experiment spec (TOML) drawn from a seed",
        description="Draw a random experiment over the whole spec language (docs/spec.md, "
        '"Random experiments") and print it as TOML. Seeds 0-99 are for development, '
        "1000-1099 for reported results.",
    )
    g.add_argument("--seed", type=int, required=True, help="the same seed gives the same spec")
    g.add_argument("--tasks", default="3-10", help="number of tasks, N or MIN-MAX (default 3-10)")


def _task_range(text: str) -> tuple[int, int]:
    lo, sep, hi = text.partition("-")
    if not (lo.isdigit() and (not sep or hi.isdigit())):
        raise InputError(None, "--tasks", f"expected N or MIN-MAX, got {text!r}")
    a, b = int(lo), int(hi) if sep else int(lo)
    if not 1 <= a <= b <= 10:
        raise InputError(None, "--tasks", f"expected 1 <= MIN <= MAX <= 10, got {text!r}")
    return a, b


def cmd_generate(args: argparse.Namespace) -> int:
    from gavagai.teacher.generate import random_spec_toml

    if args.seed < 0:
        raise InputError(None, "--seed", f"expected an integer >= 0, got {args.seed}")
    sys.stdout.write(random_spec_toml(args.seed, tasks=_task_range(args.tasks)))
    return 0
