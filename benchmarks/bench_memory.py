"""Peak memory of the default learner's grouping at large N, as JSON lines.

Run ``python benchmarks/bench_memory.py [--sizes 1000,2000,5000] [--against CHECKOUT]``
(about 2 minutes here; ``--against`` adds the same measurement of another
checkout, e.g. one made with ``git worktree add /tmp/old <commit>``, in the same
run). The grouping holds the run's largest arrays: the distance tensor of every
framing (F, N, N) and the merging state. Each size runs in a fresh process:

* a synthetic tensor of F = 5 framings with 10 tasks, stored in the dtype the
  checkout's default learner stores (``Similarity.dtype``; float64 before it had one);
* ``DefaultGrouping.fit`` with tracks (F x (N, 50, d)) and contact flags, as the
  learner calls it, stopped after ``--merges`` merges (30). A merge changes the
  state in place and makes no (N, N) array, so the peak comes before the first
  merge; the whole merging at N = 5000 would take tens of minutes here.

Lines: ``bench="grouping_memory"`` per checkout and N: the tensor's MiB, the
tracemalloc peak of the fit (numpy's allocations) plus the tensor, the process's
peak resident memory (interpreter, libraries and the synthetic data included),
and seconds to the first merge; then ``bench="memory_ratio"`` (now / against).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
FRAMINGS = ("robot", "object", "start", "start-origin", "start-object")


class _Stop(Exception):
    """Raised from the K+1-th merge: the measurement ends there."""


def _tensor(n: int, dtype) -> np.ndarray:
    """F x N x N distances: 10 tasks, pairs within a task closer in every framing."""
    rng = np.random.default_rng(0)
    labels = rng.integers(0, 10, n)
    same = labels[:, None] == labels[None, :]
    delta = np.empty((len(FRAMINGS), n, n), dtype)
    for f in range(len(FRAMINGS)):
        d = rng.random((n, n), dtype=np.float32) + np.float32(0.5)
        d[same] *= np.float32(0.05 * (f + 1))
        d += d.T
        d *= np.float32(0.5)
        np.fill_diagonal(d, 0.0)
        delta[f] = d
    return delta


def child(n: int, merges: int) -> dict:
    """One measurement in this process (the checkout on ``sys.path`` is the one measured)."""
    import gavagai.learning.grouping as g
    from gavagai.learning.presets import make_learner

    learner = make_learner("default", FRAMINGS, 0)
    dtype = getattr(learner.similarity, "dtype", "float64")
    delta = _tensor(n, dtype)
    rng = np.random.default_rng(1)
    tracks = [rng.normal(size=(n, 50, 4 if "-" in f else 2)) for f in FRAMINGS]
    moved = np.zeros(n, bool)
    done, first = [0], []
    merge = g._AgglomerationState.merge

    def counted(self, a, b):
        if not first:
            first.append(time.perf_counter())
        done[0] += 1
        if done[0] > merges:
            raise _Stop
        return merge(self, a, b)

    g._AgglomerationState.merge = counted
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        learner._grouping().fit(delta, tracks=tracks, moved=moved)
    except _Stop:
        pass
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return {
        "N": n,
        "F": len(FRAMINGS),
        "dtype": str(np.dtype(dtype)),
        "merges": min(done[0], merges),
        "tensor_mib": round(delta.nbytes / 2**20, 1),
        "fit_peak_plus_tensor_mib": round((peak + delta.nbytes) / 2**20, 1),
        "peak_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**10, 1),
        "seconds_to_first_merge": round(first[0] - t0, 1) if first else None,
    }


def measure(checkout: Path, n: int, merges: int) -> dict:
    """:func:`child` in a fresh process importing ``checkout``'s gavagai."""
    env = {**os.environ, "PYTHONPATH": str(checkout), "GAVAGAI_WORKERS": "1"}
    cmd = [sys.executable, __file__, "--child", str(n), "--merges", str(merges)]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1000,2000,5000")
    ap.add_argument("--merges", type=int, default=30)
    ap.add_argument("--against", type=Path, help="another checkout, measured the same way")
    ap.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(args.child, args.merges)), flush=True)
        return
    for n in [int(s) for s in args.sizes.split(",")]:
        rows = {"now": measure(ROOT, n, args.merges)}
        if args.against:
            rows["against"] = measure(args.against.resolve(), n, args.merges)
        for code, row in rows.items():
            print(json.dumps({"bench": "grouping_memory", "code": code, **row}), flush=True)
        if args.against:
            ratio = {
                k: round(rows["now"][k] / rows["against"][k], 3)
                for k in ("fit_peak_plus_tensor_mib", "peak_rss_mib")
            }
            print(json.dumps({"bench": "memory_ratio", "N": n, **ratio}), flush=True)


if __name__ == "__main__":
    main()
