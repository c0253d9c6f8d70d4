"""Sweep benchmark: serial (one process, no Ray) against Ray with 2 workers, same run.

Prints JSON lines: Ray's start-up time, each mode's wall time for the same jobs,
the speed-up, and whether the reports are identical (timing fields aside).
The issue's goal on 2 cores: speed-up >= 1.8 for 20 seeds of experiment 1.

Run: ``python benchmarks/bench_sweep.py [--seeds 0-19] [--spec experiments/exp1.toml]``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from gavagai import sweep
from gavagai.cli.sweep import parse_seeds


def _clean(outcomes) -> dict:
    out = {}
    for o in outcomes:
        assert o.report is not None, o.error
        r = dict(o.report)
        r.pop("timing_s")
        out[o.job.key] = r
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--spec", type=Path, default=Path("experiments/exp1.toml"))
    ap.add_argument("--seeds", default="0-19")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    jobs = sweep.expand([args.spec], parse_seeds(args.seeds), [])
    t0 = time.perf_counter()
    serial = _clean(sweep.run_serial(jobs))
    t_serial = time.perf_counter() - t0
    print(
        json.dumps({"mode": "serial", "runs": len(jobs), "wall_s": round(t_serial, 2)}), flush=True
    )
    t0 = time.perf_counter()
    sweep.connect_ray(None, args.workers)
    t_start = time.perf_counter() - t0
    print(json.dumps({"ray_startup_s": round(t_start, 2)}), flush=True)
    t0 = time.perf_counter()
    ray = _clean(sweep.run_ray(jobs, args.workers))
    t_ray = time.perf_counter() - t0
    sweep.disconnect_ray()
    print(
        json.dumps(
            {
                "mode": f"ray x{args.workers}",
                "runs": len(jobs),
                "wall_s": round(t_ray, 2),
                "speedup": round(t_serial / t_ray, 3),
                "speedup_with_startup": round(t_serial / (t_ray + t_start), 3),
                "identical_reports": ray == serial,
            }
        ),
        flush=True,
    )


if __name__ == "__main__":
    main()
