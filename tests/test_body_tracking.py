"""Tracking of human strokes: every LASA shape and circles anywhere in the workspace.

The goal (issue 9) is <= 1 mm RMS position error after the settle time for
kinesthetic replay at the teacher's speeds. Paths come from the teacher's own
planner (``response_path``), so speed profiles, sharp turns and timing are the
ones demonstrations have. Nominal speeds 0.5 (the spec default for LASA) and 1.5
(the spec's highest, ``teacher.spec.MAX_SPEED``; the planner jitters it by
+-20 % and soft-caps the hand at 1.9 units/s).
"""

from __future__ import annotations

import numpy as np
import pytest

from gavagai.body import units
from gavagai.body.env import make_environment
from gavagai.body.run import replay
from gavagai.evaluation.tracking import tracking_errors
from gavagai.teacher.lasa import lasa_shapes
from gavagai.teacher.responses import response_path
from gavagai.teacher.spec import MAX_SPEED, Lasa

GOAL_MM = 1.0


@pytest.fixture(scope="module")
def env():
    return make_environment(20.0)


def placed(p: np.ndarray, where: str) -> np.ndarray:
    """The stroke moved into a corner of the workspace (the planner is
    translation-equivariant in the hand start, so this is the stroke from another start)."""
    _x0, x1, y0, _y1 = units.reachable_box()
    lo, hi = p.min(0), p.max(0)
    if where == "near base":  # bottom edge, centred on the base (the most folded arm)
        return p + np.array([0.25 - (lo[0] + hi[0]) / 2, y0 - lo[1]])
    if where == "lower right":  # measured worst placement (0.075 mm, Worm)
        return p + np.array([x1 - hi[0], y0 - lo[1]])
    raise ValueError(where)


@pytest.mark.slow
@pytest.mark.parametrize("shape", lasa_shapes())
def test_every_lasa_shape_tracks_within_1mm(env, shape):
    for where, speed in (("near base", 0.5), ("lower right", MAX_SPEED)):
        response = Lasa(shape=shape, size=1.5, speed=speed)
        t, p = response_path(response, np.zeros(2), np.zeros(2), 0, rate_hz=100.0)
        run = replay(t, placed(p, where), [2.75, 2.75], env=env, object_contact=False)
        err = tracking_errors(run)["position_rms_mm"]
        assert run.failure is None
        assert err <= GOAL_MM, (shape, where, speed, err)


def circle_path(center, radius, speed, duration, rate=200.0):
    t = np.arange(0, duration + 1e-9, 1 / rate)
    w = speed / radius
    return t, np.c_[center[0] + radius * np.cos(w * t), center[1] + radius * np.sin(w * t)]


def test_circles_anywhere_in_workspace_track_within_1mm(env):
    x0, x1, y0, y1 = units.reachable_box()
    r, speed = 0.5, 1.9  # the teacher's speed cap (teacher.responses.SPEED_CAP)
    worst = 0.0
    for cx in np.linspace(x0 + r, x1 - r, 4):
        for cy in np.linspace(y0 + r, y1 - r, 4):
            t, p = circle_path([cx, cy], r, speed, 3.0)
            run = replay(t, p, [2.75, 2.75], env=env, object_contact=False)
            worst = max(worst, tracking_errors(run)["position_rms_mm"])
    assert worst <= GOAL_MM
