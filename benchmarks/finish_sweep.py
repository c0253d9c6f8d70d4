"""Summarise a sweep folder over the runs it holds, without running the rest.

``gavagai sweep`` writes ``stats.json``, ``sweep.md`` and the plots only when every
run of its grid is done. A sweep stopped early (out of time on a shared machine)
still holds whole runs; this writes the same summary over those, listing the others
as ``missing`` in ``sweep.jsonl``, exactly as the sweep's own last step does
(``SweepFolder.finish``). Rerunning the sweep command later runs the missing ones
and rewrites the summary.

Run: ``python benchmarks/finish_sweep.py OUT --seeds 0-49 SPEC...``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from gavagai import sweep
from gavagai.cli.sweep import parse_seeds
from gavagai.sweep_store import SweepFolder


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("specs", type=Path, nargs="+")
    ap.add_argument("--seeds", required=True)
    args = ap.parse_args()
    jobs = sweep.expand(args.specs, parse_seeds(args.seeds), [])
    folder = SweepFolder(args.out)
    folder.finish(jobs)
    done = sum(folder.done(j) for j in jobs)
    print(json.dumps({"jobs": len(jobs), "done": done, "missing": len(jobs) - done}))


if __name__ == "__main__":
    main()
