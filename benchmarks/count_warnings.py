"""Count MuJoCo warnings, body failures and tracebacks over a finished ``gavagai sweep``.

Issue 8 asks for zero MuJoCo warnings and zero tracebacks over seeds 0-49 of
experiments 1, 2 and 2-beyond. A sweep records each in a different place, so this
reads them all:

- ``sweep.jsonl``: runs that ``failed`` (their traceback) or are ``missing``;
- each run's ``report.json``: ``replay_mujoco_warnings`` (kinesthetic replays) and,
  per learner, ``body.mujoco_warnings`` and ``body.failures`` (reproductions the
  body stopped);
- any log given with ``--log`` (the driver's output, Ray's ``worker-*.err``):
  lines holding ``Traceback`` or ``Warning`` (Python warnings, printed tracebacks of
  runs that still finished).

Prints one JSON line per spec and one ``total`` line; exit status 1 when any count
is not zero (so it can gate a check).

Run: ``python benchmarks/count_warnings.py renders/results50 [--log FILE ...]``.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from collections import Counter
from pathlib import Path

#: The counts that must be zero.
BAD = (
    "failed",
    "missing",
    "replay_mujoco_warnings",
    "reproduction_mujoco_warnings",
    "body_failures",
    "log_tracebacks",
    "log_warnings",
)


def sweep_counts(folder: Path) -> dict[str, Counter]:
    """spec -> counts over its runs, from ``sweep.jsonl`` and the reports it lists."""
    by_spec: dict[str, Counter] = {}
    for line in (folder / "sweep.jsonl").read_text().splitlines():
        row = json.loads(line)
        spec = row["key"].split("/")[0]  # the spec's name (the final index gives its path)
        c = by_spec.setdefault(spec, Counter())
        c["runs"] += 1
        status = row["status"]
        if status != "ok":
            c[status] += 1
            continue
        c["ok"] += 1
        report = json.loads((folder / row["key"] / "report.json").read_text())
        c["replays"] += report["n_demonstrations"]
        c["replay_mujoco_warnings"] += report["replay_mujoco_warnings"]
        for sec in report["learners"].values():
            c["reproductions"] += sec["reproduction"]["n"]
            c["reproduction_mujoco_warnings"] += sec["body"]["mujoco_warnings"]
            c["body_failures"] += len(sec["body"]["failures"])
    return by_spec


def log_counts(paths: list[Path]) -> tuple[Counter, list[str]]:
    """Lines of the logs that hold a traceback or a (Python or MuJoCo) warning, and
    the first few distinct such lines (to judge them, not only count them)."""
    c: Counter = Counter()
    seen: list[str] = []
    for path in paths:
        for line in path.read_text(errors="replace").splitlines():
            tb = "Traceback" in line
            warn = bool(re.search(r"Warning\b|WARNING", line))
            c["log_tracebacks"] += tb
            c["log_warnings"] += warn
            if (tb or warn) and line.strip() not in seen and len(seen) < 10:
                seen.append(line.strip())
        c["logs"] += 1
    return c, seen


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path, help="the sweep's --out folder")
    ap.add_argument("--log", type=Path, nargs="*", default=[], help="logs to scan too")
    args = ap.parse_args()
    total: Counter = Counter()
    for spec, c in sorted(sweep_counts(args.folder).items()):
        print(
            json.dumps(
                {"spec": spec, **{k: c[k] for k in ("runs", "ok", "replays", "reproductions")}}
                | {k: c[k] for k in BAD if not k.startswith("log")}
            )
        )
        total.update(c)
    logs, lines = log_counts(args.log)
    total.update(logs)
    keys = ("runs", "ok", "replays", "reproductions", "logs", *BAD)
    print(json.dumps({"spec": "total", **{k: total[k] for k in keys}, "log_lines": lines}))
    return int(any(total[k] for k in BAD))


if __name__ == "__main__":
    sys.exit(main())
