"""``gavagai run SPEC``: an experiment end to end (filled in by the experiment stage)."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_run_parser(sub) -> None:
    r = sub.add_parser("run", help="run an experiment spec end to end")
    r.add_argument("spec", type=Path)
    r.add_argument("--seed", type=int)
    r.add_argument("--out", type=Path)
    r.add_argument("--no-video", action="store_true")
    r.add_argument("--force", action="store_true")
    r.set_defaults(handler=cmd_run)


def cmd_run(args: argparse.Namespace) -> int:
    from gavagai.errors import InputError

    raise InputError(args.spec, None, "experiments are not available yet")
