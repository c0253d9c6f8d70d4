"""The teacher's hand: human-like paths for each response of an experiment spec.

The paper's teacher drew with a mouse, so no two demonstrations of a task are the
same: speed, size, timing and where the figure is entered all vary, while the
policy stays the same in the task's framing. The learner's grouping has to see
through that variation, so the synthetic teacher must have it, and it must be
smooth, because the arm tracks these paths and the learner reads velocities off
them.

Every path is built the same way:

1. a geometric path: the hand start, an approach (slightly bowed) to the point
   where the figure is entered, then the figure (``laps`` times) or the stroke;
2. human variation of the geometry: size (+-8 %), rotation (about 2 degrees),
   shape (a wobbly circle, a slow 2-D drift so that laps do not retrace each
   other), the entry point (starting phase);
3. Gaussian smoothing along arc length, which rounds corners like a hand does and
   keeps the two end points exactly where they are (odd reflection at the ends);
4. a speed profile along the path: the two-thirds power law of human drawing
   (speed falls with curvature, v ~ (kappa + 1)^(-1/3)), a bell on the approach,
   a slow random modulation, the mean drawn +-20 % around the response's nominal
   ``speed``, softly capped at :data:`SPEED_CAP`; then braking before tight turns
   (centripetal acceleration softly below 6 units/s^2, speeding up and slowing
   down at most 4 units/s^2), which keeps accelerations in a hand's range;
5. a start and a stop: the path's pseudo-time is warped by an envelope that rises
   from rest and falls back to rest with quintic (minimum-jerk) ramps, so the
   hand leaves ``start`` at t = 0 with zero velocity and acceleration and ends at
   rest; cubic splines throughout make the path C2 in time.

LASA responses replace the synthetic geometry and the power law by one of the
seven human strokes of the dataset, with their own speed profile, slightly
time-warped. Push and reach responses are open paths with a bell-shaped speed
profile.

Steps 1 and 2 belong to each kind (its ``plan``, in ``gavagai/teacher/kinds/``);
this module holds the shared helpers and steps 3-5, which time any :class:`Plan`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.ndimage import gaussian_filter1d

if TYPE_CHECKING:
    from gavagai.teacher.kinds import Response

__all__ = [
    "ROT_SD",
    "SIZE_JITTER",
    "SPEED_CAP",
    "STEP",
    "Plan",
    "arclength",
    "dedupe",
    "draw_speed",
    "nominal_shape",
    "resample",
    "response_path",
    "rot",
    "segment",
]

#: The hand never moves faster than this (paper units per second).
SPEED_CAP = 1.9

STEP = 0.005  # arc-length step of the working polyline (units)
SIZE_JITTER = 0.08  # relative size variation between demonstrations
_SPEED_JITTER = 0.20  # relative variation of the mean speed
ROT_SD = np.deg2rad(2.0)  # rotation of the figure about its anchor
_KAPPA0 = 1.0  # curvature (1/units) where the power law starts to slow the hand
_LATERAL_ACCEL = 6.0  # soft limit of the centripetal acceleration (units/s^2)
_TANGENTIAL_ACCEL = 4.0  # limit of speeding up and braking along the path (units/s^2)


# ------------------------------------------------------------------ small helpers


def rot(angle: float) -> np.ndarray:
    """The 2-D rotation matrix of ``angle`` (radians, counter-clockwise)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def _smoothstep(x: np.ndarray) -> np.ndarray:
    """Quintic ramp 0 -> 1 with zero first and second derivatives at both ends."""
    x = np.clip(x, 0.0, 1.0)
    return x**3 * (10.0 - 15.0 * x + 6.0 * x**2)


def _smoothstep_integral(x: np.ndarray) -> np.ndarray:
    """Integral of :func:`_smoothstep` from 0 to ``x`` (``x`` in [0, 1]); 1/2 at 1."""
    return x**4 * (2.5 - 3.0 * x + x**2)


def arclength(p: np.ndarray) -> np.ndarray:
    """Cumulative arc length along a polyline (0 at its first point)."""
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])


def dedupe(p: np.ndarray, *extra: np.ndarray, tol: float = 1e-9):
    """Drop points that repeat the previous one, so that arc length is strictly increasing."""
    keep = np.concatenate([[True], np.linalg.norm(np.diff(p, axis=0), axis=1) > tol])
    return (p[keep], *(e[keep] for e in extra))


def resample(p: np.ndarray, step: float, *extra: np.ndarray):
    """Resample a polyline (and values carried along it) at uniform arc length."""
    p, *extra = dedupe(p, *extra)
    s = arclength(p)
    n = max(int(np.ceil(s[-1] / step)), 8) + 1
    grid = np.linspace(0.0, s[-1], n)
    q = np.column_stack([np.interp(grid, s, p[:, 0]), np.interp(grid, s, p[:, 1])])
    return (q, *(np.interp(grid, s, e) for e in extra))


def segment(a: np.ndarray, b: np.ndarray, step: float, bow: float = 0.0) -> np.ndarray:
    """Points from ``a`` to ``b``, bulging sideways by ``bow`` (units) in the middle."""
    length = float(np.linalg.norm(b - a))
    n = max(int(np.ceil(length / step)), 2) + 1
    u = np.linspace(0.0, 1.0, n)[:, None]
    pts = a + u * (b - a)
    if length > 0 and bow:
        d = (b - a) / length
        pts = pts + bow * np.sin(np.pi * u) * np.array([-d[1], d[0]])
    return pts


def _smooth_noise(s: np.ndarray, rng: np.random.Generator, amplitude: float, waves=(1.0, 4.0)):
    """A slow random function of arc length: sum of 3 sines, RMS about ``amplitude``."""
    out = np.zeros_like(s)
    for _ in range(3):
        lam = rng.uniform(*waves)
        out += np.sin(2 * np.pi * s / lam + rng.uniform(0, 2 * np.pi))
    return out * amplitude * np.sqrt(2.0 / 3.0)


# ------------------------------------------------------------------ plans


@dataclass
class Plan:
    """A geometric path and how to time it."""

    points: np.ndarray  # (M, 2) raw polyline, points[0] == start
    base: np.ndarray  # (M,) relative speed factors along it
    v_mean: float  # mean speed over the path, ramps excluded
    power_law: bool = True  # slow down with curvature
    sigma: float = 0.03  # smoothing of the geometry (units of arc length)
    noise: float = 0.0  # RMS of the slow 2-D drift (units)
    fade: float = 0.0  # arc length over which the drift fades in from the start
    modulation: float = 0.08  # RMS of the log-speed modulation
    full_bell: bool = False  # one bell over the whole path (reach) vs short ramps


def draw_speed(rng: np.random.Generator, nominal: float) -> float:
    """One demonstration's mean speed: ``nominal`` +-20 %."""
    return nominal * rng.uniform(1.0 - _SPEED_JITTER, 1.0 + _SPEED_JITTER)


# ------------------------------------------------------------------ timing


def _limit_tangential(v: np.ndarray, ds: np.ndarray, accel: float) -> np.ndarray:
    """Lower a speed profile so that it never changes faster than ``accel`` (units/s^2).

    A forward pass bounds speeding up and a backward pass slowing down
    (v_next^2 <= v^2 + 2 a ds), so the hand brakes before a corner instead of at it.
    """
    out = v.tolist()
    step = (2.0 * accel * ds).tolist()
    for i in range(1, len(out)):
        out[i] = min(out[i], math.sqrt(out[i - 1] ** 2 + step[i - 1]))
    for i in range(len(out) - 2, -1, -1):
        out[i] = min(out[i], math.sqrt(out[i + 1] ** 2 + step[i]))
    return np.array(out)


def _time_plan(plan: Plan, rng: np.random.Generator, rate_hz: float):
    """Times and positions of the teacher's hand along ``plan`` at ``rate_hz``.

    The draws from ``rng`` happen in a fixed order (path noise, speed modulation,
    rise and fall times), so a seed gives the same demonstration."""
    start = plan.points[0].copy()
    pts, base = _noisy_smooth_points(plan, rng)
    s = arclength(pts)
    path = CubicSpline(s, pts, axis=0)
    v = _speed_profile(plan, rng, path, s, base)
    theta = _pseudo_time(v, s)
    times, arc = _bell_timing(plan, rng, theta, s, rate_hz)
    positions = path(np.clip(arc, 0.0, s[-1]))
    positions[0] = start
    return times, positions


def _noisy_smooth_points(plan: Plan, rng: np.random.Generator):
    """The plan resampled, with the hand's slow drift, smoothed, duplicates removed."""
    pts, base = resample(plan.points, STEP, plan.base)
    s = np.linspace(0.0, arclength(pts)[-1], len(pts))
    if plan.noise > 0:
        fade = _smoothstep(s / plan.fade) if plan.fade > 0 else np.ones_like(s)
        fade = fade * _smoothstep((s[-1] - s) / 0.3)  # open paths end where they should
        drift = np.column_stack(
            [_smooth_noise(s, rng, plan.noise), _smooth_noise(s, rng, plan.noise)]
        )
        pts = pts + fade[:, None] * drift
    pad = int(4 * plan.sigma / STEP) + 2
    padded = np.pad(pts, ((pad, pad), (0, 0)), mode="reflect", reflect_type="odd")
    pts = gaussian_filter1d(padded, plan.sigma / STEP, axis=0, mode="nearest")[pad:-pad]
    return dedupe(pts, base)


def _pseudo_time(v: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Time to reach each arc length ``s`` at speeds ``v`` (trapezoid rule)."""
    inv = 1.0 / v
    return np.concatenate([[0.0], np.cumsum(0.5 * (inv[1:] + inv[:-1]) * np.diff(s))])


def _speed_profile(plan: Plan, rng: np.random.Generator, path, s, base) -> np.ndarray:
    """Speed along the path: modulated, slower in turns, within the hand's limits."""
    length = s[-1]
    d1, d2 = path(s, 1), path(s, 2)
    kappa = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.maximum(
        np.linalg.norm(d1, axis=1) ** 3, 1e-12
    )
    kappa = gaussian_filter1d(kappa, 0.015 / STEP, mode="nearest")
    v = base * np.exp(_smooth_noise(s, rng, plan.modulation, waves=(0.8, 3.0)))
    if plan.power_law:
        v = v * (kappa + _KAPPA0) ** (-1.0 / 3.0)
    v = gaussian_filter1d(v, 0.02 / STEP, mode="nearest")
    v = np.maximum(v, 0.1 * np.median(v))
    v_mean = plan.v_mean
    if plan.full_bell:
        # A bell of mean speed v over a length L peaks near 5.8 v^2 / L in
        # acceleration: short reaches are slower (as in Fitts' law). The bell doubles
        # the pseudo-time, so the speed is doubled to keep the mean.
        v_mean = 2.0 * min(v_mean, math.sqrt(_TANGENTIAL_ACCEL * length / 5.8))
    v = v * v_mean * _pseudo_time(v, s)[-1] / length
    v = v / (1.0 + (v / SPEED_CAP) ** 6) ** (1.0 / 6.0)  # soft cap, smooth in v
    # Hands slow down in tight turns: a soft limit on the centripetal acceleration.
    v_turn = np.sqrt(_LATERAL_ACCEL / np.maximum(kappa, 1e-9))
    v = (v**-4 + v_turn**-4) ** -0.25
    v = _limit_tangential(v, np.diff(s), _TANGENTIAL_ACCEL)
    return gaussian_filter1d(v, 0.03 / STEP, mode="nearest")


def _bell_timing(plan: Plan, rng: np.random.Generator, theta, s, rate_hz: float):
    """Sample times and the arc length reached at each: a smooth start and stop."""
    total = theta[-1]
    if plan.full_bell:
        t_up = t_down = total
    else:
        t_up, t_down = rng.uniform(0.45, 0.75, size=2)
        if (t_up + t_down) / 2 > total:
            f = 2 * total / (t_up + t_down)
            t_up, t_down = t_up * f, t_down * f
    duration = total + (t_up + t_down) / 2
    n = int(np.ceil(duration * rate_hz))
    times = np.arange(n + 1) / rate_hz
    th = np.where(
        times < t_up,
        t_up * _smoothstep_integral(np.clip(times / t_up, 0, 1)),
        t_up / 2 + (times - t_up),
    )
    tail = times > duration - t_down
    th[tail] = total - t_down * _smoothstep_integral(
        np.clip((duration - times[tail]) / t_down, 0, 1)
    )
    return times, CubicSpline(theta, s)(np.clip(th, 0.0, total))


# ------------------------------------------------------------------ public API


def _check_response(response) -> None:
    # Imported here: the kind modules import this one's helpers.
    from gavagai.teacher.kinds import Response

    if not isinstance(response, Response):
        raise TypeError(f"not a response: {response!r}")


def response_path(
    response: Response,
    start: np.ndarray,
    object_pos: np.ndarray,
    rng,
    *,
    rate_hz: float = 100.0,
    contact_offset: float = 0.2,
) -> tuple[np.ndarray, np.ndarray]:
    """One human-like demonstration of ``response``: where the teacher's hand goes.

    Parameters
    ----------
    response : Response
        A parsed response from the spec, of any registered kind
        (:data:`gavagai.teacher.kinds.KINDS`): its ``plan`` gives the geometry.
    start : array of shape (2,)
        The hand's start (robot frame, paper units). The path begins exactly here,
        at rest.
    object_pos : array of shape (2,)
        The object's position.
    rng : numpy.random.Generator or seed
        All human variation is drawn from it: the same seed gives the same path.
    rate_hz : float
        Sampling rate of the returned path.
    contact_offset : float
        For a push: the distance between the hand's and the object's centres at
        contact (puck radius + hand radius).

    Returns
    -------
    times : array of shape (T,)
        ``k / rate_hz`` from 0; the last sample is at or just after the end of the
        movement, where the hand is at rest.
    positions : array of shape (T, 2)
        Hand positions in the robot frame.
    """
    rng = np.random.default_rng(rng)
    start = np.asarray(start, dtype=float).reshape(2)
    object_pos = np.asarray(object_pos, dtype=float).reshape(2)
    if not rate_hz > 0:
        raise ValueError(f"rate_hz must be positive, got {rate_hz}")
    if not contact_offset >= 0:
        raise ValueError(f"contact_offset must be >= 0, got {contact_offset}")
    _check_response(response)
    plan = response.plan(start, object_pos, rng, contact_offset=contact_offset)
    # A movement under 0.02 units (1 mm) is no movement a hand makes (e.g. a reach
    # to where the hand already is): stay at rest.
    if arclength(plan.points)[-1] < 0.02:
        times = np.arange(int(np.ceil(0.5 * rate_hz)) + 1) / rate_hz
        return times, np.tile(start, (len(times), 1))
    return _time_plan(plan, rng, rate_hz)


def nominal_shape(
    response: Response,
    start: np.ndarray,
    object_pos: np.ndarray,
    *,
    contact_offset: float = 0.2,
    step: float = 0.01,
) -> np.ndarray:
    """The ideal figure, without human variation, for measuring reproductions.

    Closed figures (circle, square, triangle) give one lap with sharp corners,
    starting where a hand from ``start`` would enter it and closed (the last point
    repeats the first); the approach is not part of it. Open responses give the
    whole ideal path from ``start``: a push is the straight line to behind the
    object and the push itself; a reach is the straight line to the target; a LASA
    response is the mean of the shape's 7 strokes (each resampled by arc length),
    placed and sized as :func:`response_path` places them.

    Returns
    -------
    array of shape (N, 2)
        Points about ``step`` apart along the figure (robot frame).
    """
    start = np.asarray(start, dtype=float).reshape(2)
    object_pos = np.asarray(object_pos, dtype=float).reshape(2)
    _check_response(response)
    return response.nominal(start, object_pos, contact_offset=contact_offset, step=step)
