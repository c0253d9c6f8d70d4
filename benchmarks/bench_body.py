"""Body benchmark: prints JSON lines.

- physics steps per second: raw ``mj_step`` (the baseline, same run) and with the
  operational-space controller in the loop (and their ratio; goal >= 0.5, issue 10);
- real-time factor of a closed-loop run without rendering (goal >= 150x, issue 10);
- render frames per second at 480x480 (goal >= 40 fps).

Run: ``python benchmarks/bench_body.py``.
"""

from __future__ import annotations

import json
import time

# isort: off
import gavagai  # noqa: F401  (must come first: selects the EGL backend before mujoco loads)
import mujoco
import numpy as np

# isort: on
from gavagai.body.env import make_environment
from gavagai.body.physics import model_xml
from gavagai.body.render import VideoSettings, render_frames
from gavagai.body.run import closed_loop


def best_of(f, n=3):
    """The highest of ``n`` rates: the run least disturbed by other processes."""
    return max(f() for _ in range(n))


def raw_steps_per_s(n=20000):
    m = mujoco.MjModel.from_xml_string(model_xml())
    d = mujoco.MjData(m)
    t = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d)
    return n / (time.perf_counter() - t)


def controlled_steps_per_s(env, n=10000):
    env.reset(start=[0.0, -1.4], object=[2.75, 2.75])
    env.physics.command_velocity(np.array([0.2, 0.3]))
    t = time.perf_counter()
    env.physics.step(n)
    return n / (time.perf_counter() - t)


def closed_loop_rtf(env, duration=10.0):
    c = np.array([0.5, 0.5])

    def policy(obs):  # circle around c: a cheap stand-in for a learned policy
        r = obs["hand_position"] - c
        return np.array([-r[1], r[0]]) * 2.0 + (0.5 - np.linalg.norm(r)) * r

    t = time.perf_counter()
    closed_loop(policy, [1.0, 0.5], [2.75, 2.75], duration, env=env)
    return duration / (time.perf_counter() - t)


def render_fps(env, n_frames=100):
    t = np.linspace(0, 4, 401)
    run = closed_loop(lambda o: np.array([0.3, 0.4]), [0.0, -1.4], [1.0, 1.0], 4.0, env=env)
    settings = VideoSettings(480, 480, 25)
    t0 = time.perf_counter()
    frames = render_frames(run, settings, ghosts=[run.hand])
    return len(frames) / (time.perf_counter() - t0), len(t)


def main() -> None:
    env = make_environment(20.0)
    controlled_steps_per_s(env, 200)  # compile the controller kernel before timing
    raw = best_of(raw_steps_per_s)
    ctl = best_of(lambda: controlled_steps_per_s(env))
    print(
        json.dumps(
            {
                "metric": "physics_steps_per_s",
                "raw_mj_step": round(raw),
                "with_controller": round(ctl),
                "ratio_controller_vs_raw": round(ctl / raw, 3),
                "goal": 0.5,
            }
        )
    )
    rtf = best_of(lambda: closed_loop_rtf(env))
    print(
        json.dumps({"metric": "closed_loop_real_time_factor", "value": round(rtf, 1), "goal": 150})
    )
    fps, _ = render_fps(env)
    print(json.dumps({"metric": "render_fps_480x480", "value": round(fps, 1), "goal": 40}))


if __name__ == "__main__":
    main()
