"""``gavagai generate --seed N [--tasks 3-10] [--demos 4-12] > spec.toml``: a random spec."""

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
    g.add_argument(
        "--demos",
        default="4-12",
        help="demonstrations per task, N or MIN-MAX (default 4-12; more than 12, up to "
        "gavagai.teacher.generate.MAX_DEMOS, is for scale studies: bench_scale.py --run)",
    )


def _count_range(text: str, flag: str, lo_bound: int, hi_bound: int) -> tuple[int, int]:
    lo, sep, hi = text.partition("-")
    if not (lo.isdigit() and (not sep or hi.isdigit())):
        raise InputError(None, flag, f"expected N or MIN-MAX, got {text!r}")
    a, b = int(lo), int(hi) if sep else int(lo)
    if not lo_bound <= a <= b <= hi_bound:
        raise InputError(
            None, flag, f"expected {lo_bound} <= MIN <= MAX <= {hi_bound}, got {text!r}"
        )
    return a, b


def cmd_generate(args: argparse.Namespace) -> int:
    from gavagai.teacher.generate import MAX_DEMOS, MIN_TASKS, NoValidSpec, random_spec_toml

    if args.seed < 0:
        raise InputError(None, "--seed", f"expected an integer >= 0, got {args.seed}")
    tasks = _count_range(args.tasks, "--tasks", MIN_TASKS, 10)
    demos = _count_range(args.demos, "--demos", 2, MAX_DEMOS)
    try:
        text = random_spec_toml(args.seed, tasks=tasks, demos_per_task=demos)
    except NoValidSpec as exc:  # e.g. 10 tasks x 100 demonstrations that would run too long
        raise InputError(None, "--demos", f"{exc}; try fewer or another --seed") from None
    sys.stdout.write(text)
    return 0
