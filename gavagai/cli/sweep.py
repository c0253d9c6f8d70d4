"""``gavagai sweep SPEC... --seeds 0-99 [--set KEY=V1,V2] [--workers N] [--address A]``.

Every (spec, setting, seed) is one whole run, on Ray (a local cluster by default,
or one joined with ``--address``) or in this process with ``--workers 1``.
Each finished run's ``report.json`` is written at once into
``<out>/<spec>/<setting>/seed_<n>/``; the same command again resumes (``--resume``
says so explicitly), ``--force`` starts over. See docs/sweeps.md.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from gavagai.cli import command
from gavagai.errors import InputError

#: The most runs one sweep may name (a typo like 0-1000000 is refused, not started).
MAX_RUNS = 100_000


def register(sub) -> None:
    w = command(
        sub,
        "sweep",
        cmd_sweep,
        help="run specs over many seeds and settings (Ray), with statistics and plots",
        description=__doc__.split("\n\n")[1],
    )
    w.add_argument("spec", type=Path, nargs="+")
    w.add_argument("--seeds", default="0-9", help="e.g. 0-99, 0,3,5 or 0-4,10 (default 0-9)")
    w.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=V1,V2",
        help="learner.PARAM, learner.NAME.PARAM or spec.KEY and its values (repeatable; "
        "the grid is their product)",
    )
    w.add_argument("--workers", type=int, help="runs at once (default: every core; 1: no Ray)")
    w.add_argument("--address", help="join this Ray cluster (host:port, or 'auto')")
    w.add_argument("--out", type=Path, help="output folder (default renders/<first spec>_sweep/)")
    w.add_argument("--resume", action="store_true", help="resume (also the default)")
    w.add_argument("--force", action="store_true", help="start over (a sweep gavagai wrote)")
    w.add_argument("--quiet", action="store_true", help="no progress bar")


def parse_seeds(text: str) -> list[int]:
    """``0-9``, ``0,3,5`` or ``0-4,10``: distinct non-negative seeds in the order given."""
    out: list[int] = []
    for part in text.split(","):
        a, sep, b = part.strip().partition("-")
        if not (a.isdigit() and (not sep or b.isdigit())):
            raise InputError(None, "--seeds", f"expected e.g. 0-9 or 0,3,5, got {text!r}")
        lo, hi = int(a), int(b) if sep else int(a)
        if hi < lo:
            raise InputError(None, "--seeds", f"range {part.strip()!r} runs backwards")
        if hi - lo + 1 + len(out) > MAX_RUNS:
            raise InputError(None, "--seeds", f"more than {MAX_RUNS} seeds")
        out.extend(range(lo, hi + 1))
    if len(set(out)) != len(out):
        raise InputError(None, "--seeds", f"names a seed twice: {text!r}")
    return out


def _executor(todo, workers: int | None, address: str | None):
    """Serial with ``--workers 1`` (no Ray); else Ray, local or the cluster at ``address``."""
    from gavagai import sweep

    if workers == 1 and address is None:
        return 1, sweep.run_serial(todo)
    if not todo:
        return workers or 1, iter(())
    sweep.connect_ray(address, None if address else (workers or os.cpu_count() or 1))
    if workers is None:
        import ray

        workers = int(ray.cluster_resources().get("CPU", 1))
    return workers, sweep.run_ray(todo, workers)


def cmd_sweep(args: argparse.Namespace) -> int:
    from gavagai import sweep
    from gavagai.cli.run import RENDERS
    from gavagai.sweep_store import SweepFolder

    seeds = parse_seeds(args.seeds)
    if args.workers is not None and args.workers < 1:
        raise InputError(None, "--workers", f"expected an integer >= 1, got {args.workers}")
    if args.address is not None:
        sweep.check_address(args.address)
    jobs = sweep.expand(args.spec, seeds, args.set)
    if len(jobs) > MAX_RUNS:
        raise InputError(None, "--set", f"{len(jobs)} runs: more than {MAX_RUNS}")
    out = args.out or RENDERS / f"{jobs[0].spec_name}_sweep"
    folder = SweepFolder.open(out, jobs, uses=args.spec, force=args.force)
    todo = [j for j in jobs if not folder.done(j)]
    try:
        workers, outcomes = _executor(todo, args.workers, args.address)
        folder.collect(
            outcomes,
            total=len(jobs),
            n_done=len(jobs) - len(todo),
            workers=workers,
            quiet=args.quiet,
        )
    finally:
        sweep.disconnect_ray()
    failures = folder.finish(jobs)
    print(f"wrote {out}/sweep.md ({len(jobs) - len(failures)} of {len(jobs)} runs)")
    for f in failures:
        print(f"failed: {f['key']}: {f['error'].strip().splitlines()[-1]}", file=sys.stderr)
    sys.stdout.flush()
    return 1 if failures else 0
