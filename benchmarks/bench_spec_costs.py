"""Memory and time per second of movement and per video frame: the spec's resource caps.

Prints JSON lines: the teacher's path (peak traced memory per second of path, for
2, 20 and 100 laps of the default circle), the body's kinesthetic replay (wall time
and peak memory per second of path) and rendering (time and peak memory per frame at
240x240 and 480x480). ``gavagai/teacher/resources.py`` and ``docs/spec.md``
("Resource bounds") take their caps from these numbers.

Run: ``python benchmarks/bench_spec_costs.py``.
"""

from __future__ import annotations

import json
import time
import tracemalloc

# isort: off
import gavagai  # noqa: F401  (must come first: selects the GL backend before mujoco loads)
import numpy as np

from gavagai.body.env import make_environment
from gavagai.body.run import replay
from gavagai.teacher.responses import response_path
from gavagai.teacher.spec import Circle


def _measure(fn):
    tracemalloc.start()
    t = time.perf_counter()
    out = fn()
    wall = time.perf_counter() - t
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return out, wall, peak


def main() -> None:
    rng = np.random.default_rng(0)
    start, obj = np.array([0.0, -1.4]), np.array([0.0, 1.0])
    for laps in (2, 20, 100):
        fig = Circle(laps=laps)
        (t, _xy), wall, peak = _measure(lambda fig=fig: response_path(fig, start, obj, rng))
        row = {"stage": "path", "laps": laps, "path_s": round(t[-1], 2), "wall_s": round(wall, 3)}
        print(json.dumps({**row, "kB_per_path_s": round(peak / t[-1] / 1e3, 1)}))
    env = make_environment(20.0)
    t, xy = response_path(Circle(laps=4), start, obj, rng)
    _, wall, peak = _measure(lambda: replay(t, xy, obj, env=env, object_contact=False))
    row = {"stage": "replay", "path_s": round(t[-1], 2), "wall_per_path_s": round(wall / t[-1], 3)}
    print(json.dumps({**row, "kB_per_path_s": round(peak / t[-1] / 1e3)}))
    from gavagai.body.render import VideoSettings, render_frames

    short = replay(t[:300], xy[:300], obj, env=env, object_contact=False)
    for w in (240, 480):
        frames, wall, peak = _measure(lambda w=w: render_frames(short, VideoSettings(w, w, 20)))
        n = len(frames)
        row = {"stage": "render", "size": w, "ms_per_frame": round(wall / n * 1e3, 1)}
        print(json.dumps({**row, "bytes_per_frame_over_whc": round(peak / n / (w * w * 3), 2)}))


if __name__ == "__main__":
    main()
