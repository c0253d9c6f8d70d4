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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.ndimage import gaussian_filter1d

from gavagai.teacher.spec import Circle, Lasa, Push, Reach, Response, Square, Triangle

__all__ = ["SPEED_CAP", "nominal_shape", "response_path"]

#: The hand never moves faster than this (paper units per second).
SPEED_CAP = 1.9

_H = 0.005  # arc-length step of the working polyline (units)
_SIZE_JITTER = 0.08  # relative size variation between demonstrations
_SPEED_JITTER = 0.20  # relative variation of the mean speed
_ROT_SD = np.deg2rad(2.0)  # rotation of the figure about its anchor
_KAPPA0 = 1.0  # curvature (1/units) where the power law starts to slow the hand
_LATERAL_ACCEL = 6.0  # soft limit of the centripetal acceleration (units/s^2)
_TANGENTIAL_ACCEL = 4.0  # limit of speeding up and braking along the path (units/s^2)
_SQRT3 = np.sqrt(3.0)


# ------------------------------------------------------------------ small helpers


def _rot(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def _smoothstep(x: np.ndarray) -> np.ndarray:
    """Quintic ramp 0 -> 1 with zero first and second derivatives at both ends."""
    x = np.clip(x, 0.0, 1.0)
    return x**3 * (10.0 - 15.0 * x + 6.0 * x**2)


def _smoothstep_integral(x: np.ndarray) -> np.ndarray:
    """Integral of :func:`_smoothstep` from 0 to ``x`` (``x`` in [0, 1]); 1/2 at 1."""
    return x**4 * (2.5 - 3.0 * x + x**2)


def _arclength(p: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])


def _dedupe(p: np.ndarray, *extra: np.ndarray, tol: float = 1e-9):
    """Drop points that repeat the previous one, so that arc length is strictly increasing."""
    keep = np.concatenate([[True], np.linalg.norm(np.diff(p, axis=0), axis=1) > tol])
    return (p[keep], *(e[keep] for e in extra))


def _resample(p: np.ndarray, step: float, *extra: np.ndarray):
    """Resample a polyline (and values carried along it) at uniform arc length."""
    p, *extra = _dedupe(p, *extra)
    s = _arclength(p)
    n = max(int(np.ceil(s[-1] / step)), 8) + 1
    grid = np.linspace(0.0, s[-1], n)
    q = np.column_stack([np.interp(grid, s, p[:, 0]), np.interp(grid, s, p[:, 1])])
    return (q, *(np.interp(grid, s, e) for e in extra))


def _segment(a: np.ndarray, b: np.ndarray, step: float, bow: float = 0.0) -> np.ndarray:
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


# ------------------------------------------------------------------ figure outlines


def _anchor(response, start: np.ndarray, object_pos: np.ndarray) -> np.ndarray:
    point = response.center if isinstance(response, Circle) else response.at
    return point.resolve(start, object_pos)


def _outline(
    response: Circle | Square | Triangle,
    start: np.ndarray,
    object_pos: np.ndarray,
    *,
    scale: float = 1.0,
    rotation: float = 0.0,
    wobble: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0),
    step: float = 0.01,
) -> np.ndarray:
    """One lap of a closed figure, dense, in drawing order (last point != first).

    Size and rotation act about the figure's anchor point, so the corner that a
    task puts at the object stays at the object.
    """
    anchor = _anchor(response, start, object_pos)
    if isinstance(response, Circle):
        r = response.radius * scale
        n = max(int(np.ceil(2 * np.pi * r / step)), 64)
        phi = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
        e2, p2, e3, p3 = wobble
        rad = r * (1.0 + e2 * np.cos(2 * phi + p2) + e3 * np.cos(3 * phi + p3))
        pts = np.column_stack([np.cos(phi), np.sin(phi)]) * rad[:, None]
        if response.direction == "cw":
            pts = pts[::-1]
        return anchor + pts @ _rot(rotation).T
    a = response.side * scale
    if isinstance(response, Square):
        corners = np.array([[0, 0], [a, 0], [a, a], [0, a]], dtype=float)  # ccw from bottom-left
        offsets = {
            "center": (a / 2, a / 2),
            "bottom-left": (0, 0),
            "bottom-right": (a, 0),
            "top-right": (a, a),
            "top-left": (0, a),
        }
    else:
        corners = np.array([[0, 0], [a, 0], [a / 2, a * _SQRT3 / 2]])  # ccw, apex away from robot
        offsets = {
            "center": (a / 2, a * _SQRT3 / 6),
            "bottom-left": (0, 0),
            "bottom-right": (a, 0),
            "top": (a / 2, a * _SQRT3 / 2),
        }
    corners = corners - np.array(offsets[response.corner], dtype=float)
    if response.direction == "cw":
        corners = corners[::-1]
    edges = [
        _segment(corners[i], corners[(i + 1) % len(corners)], step)[:-1]
        for i in range(len(corners))
    ]
    return anchor + np.concatenate(edges) @ _rot(rotation).T


def _entry_index(outline: np.ndarray, start: np.ndarray, jitter: float = 0.0) -> int:
    """Where a hand coming from ``start`` would join the figure.

    Close, and moving the way the figure is drawn there: the cost is the approach
    length, increased by up to a factor 2 for having to turn. Points where the hand
    would have to turn back by more than about 105 degrees (on the spot or within
    the next 0.1 units) are never chosen: smoothing cannot round a hairpin, it
    leaves a cusp. ``jitter`` (a fraction of the perimeter) moves the choice along
    the figure, among the admissible points, to vary the starting phase.
    """
    k = len(outline)
    tangent = np.roll(outline, -1, axis=0) - np.roll(outline, 1, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    perimeter = float(np.sum(np.linalg.norm(np.diff(outline, axis=0, append=outline[:1]), axis=1)))
    ahead = np.roll(outline, -max(round(0.1 / perimeter * k), 1), axis=0) - outline
    ahead /= np.maximum(np.linalg.norm(ahead, axis=1, keepdims=True), 1e-12)
    vec = outline - start
    dist = np.linalg.norm(vec, axis=1)
    unit = vec / np.maximum(dist, 1e-9)[:, None]
    cos = np.einsum("ij,ij->i", unit, tangent)
    cos_ahead = np.einsum("ij,ij->i", unit, ahead)
    ok = (np.minimum(cos, cos_ahead) > -0.25) | (dist < 1e-6)
    if not ok.any():
        ok[:] = True
    cost = np.where(ok, dist * (1.0 + 0.5 * (1.0 - cos)), np.inf)
    best = int(np.argmin(cost))
    if jitter:
        wanted = (best + round(jitter * k)) % k
        order = np.argsort(np.abs((np.arange(k) - wanted + k // 2) % k - k // 2), kind="stable")
        best = int(order[np.argmax(ok[order])])
    return best


def _laps(outline: np.ndarray, entry: int, laps: float) -> np.ndarray:
    """``laps`` laps of the closed outline from index ``entry``, ending on the last point."""
    k = len(outline)
    n = round(laps * k)
    idx = (entry + np.arange(n + 1)) % k
    return outline[idx]


# ------------------------------------------------------------------ plans


@dataclass
class _Plan:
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


def _draw_speed(rng: np.random.Generator, nominal: float) -> float:
    return nominal * rng.uniform(1.0 - _SPEED_JITTER, 1.0 + _SPEED_JITTER)


def _figure_plan(response, start, object_pos, rng) -> _Plan:
    size = response.radius if isinstance(response, Circle) else response.side
    scale = rng.uniform(1.0 - _SIZE_JITTER, 1.0 + _SIZE_JITTER)
    rotation = rng.normal(0.0, _ROT_SD)
    wobble = (
        rng.normal(0, 0.015),
        rng.uniform(0, 2 * np.pi),
        rng.normal(0, 0.01),
        rng.uniform(0, 2 * np.pi),
    )
    outline = _outline(response, start, object_pos, scale=scale, rotation=rotation, wobble=wobble)
    entry = _entry_index(outline, start, jitter=rng.normal(0.0, 0.03))
    figure = _laps(outline, entry, response.laps)
    gap = float(np.linalg.norm(figure[0] - start))
    approach = _segment(start, figure[0], _H, bow=rng.normal(0.0, 0.06) * gap)
    u = np.linspace(0.0, 1.0, len(approach))
    points = np.concatenate([approach[:-1], figure])
    base = np.concatenate([1.0 + 0.35 * np.sin(np.pi * u[:-1]), np.ones(len(figure))])
    return _Plan(
        points=points,
        base=base,
        v_mean=_draw_speed(rng, response.speed),
        sigma=float(np.clip(0.08 * size, 0.025, 0.06)),
        noise=0.008 + 0.012 * size,
        fade=max(gap, 0.2),
    )


def _lasa_stroke(response: Lasa, demo: np.ndarray, start: np.ndarray) -> np.ndarray:
    """A LASA stroke moved to start at ``start``, rotated, with max extent ``size``."""
    pos = (demo - demo[0]) @ _rot(np.deg2rad(response.rotation)).T
    extent = float(np.max(np.ptp(pos, axis=0)))
    return start + pos * (response.size / extent)


def _lasa_plan(response: Lasa, start, rng) -> _Plan:
    from gavagai.teacher.lasa import load_lasa

    demos = load_lasa(response.shape)
    t, pos = demos[int(rng.integers(len(demos)))]
    speed = np.linalg.norm(np.gradient(pos, t, axis=0), axis=1)
    speed = gaussian_filter1d(speed, 5.0, mode="nearest")
    speed = np.maximum(speed / speed.mean(), 0.15)
    return _Plan(
        points=_lasa_stroke(response, pos, start),
        base=speed,
        v_mean=_draw_speed(rng, response.speed),
        power_law=False,
        sigma=float(np.clip(0.02 * response.size, 0.02, 0.04)),
        modulation=0.1,
    )


def _push_geometry(
    response: Push, start, object_pos, contact_offset: float, heading_noise=0.0, scale=1.0
):
    if response.heading == "away":
        u = np.array([0.0, 1.0])
    else:
        d = object_pos - start
        n = np.linalg.norm(d)
        u = d / n if n > 1e-9 else np.array([0.0, 1.0])
    u = _rot(heading_noise) @ u
    contact = object_pos - contact_offset * u
    # The hand lines up behind the object before touching it, over up to 0.25 units
    # (less when it starts closer, rather than backing up in a hairpin).
    runway = contact - float(np.clip(0.5 * (contact - start) @ u, 0.0, 0.25)) * u
    end = contact + response.distance * scale * u
    return u, runway, contact, end


def _push_plan(response: Push, start, object_pos, rng, contact_offset) -> _Plan:
    _u, runway, contact, end = _push_geometry(
        response,
        start,
        object_pos,
        contact_offset,
        heading_noise=rng.normal(0.0, _ROT_SD),
        scale=rng.uniform(1.0 - _SIZE_JITTER, 1.0 + _SIZE_JITTER),
    )
    gap = float(np.linalg.norm(runway - start))
    a = _segment(start, runway, _H, bow=rng.normal(0.0, 0.05) * gap)
    b = _segment(runway, contact, _H)
    c = _segment(contact, end, _H)
    points = np.concatenate([a[:-1], b[:-1], c])
    s = _arclength(points)
    s_contact = s[len(a) + len(b) - 2]
    base = np.where(s < s_contact, 1.0, 0.7)  # pushing is slower than reaching
    base = base * (1.0 - 0.5 * np.exp(-(((s - s_contact) / 0.15) ** 2)))  # slow at contact
    return _Plan(
        points=points,
        base=base,
        v_mean=_draw_speed(rng, response.speed),
        sigma=0.04,
        noise=0.005,
        fade=max(gap, 0.2),
    )


def _reach_plan(response: Reach, start, object_pos, rng) -> _Plan:
    target = response.target.resolve(start, object_pos)
    gap = float(np.linalg.norm(target - start))
    points = _segment(start, target, _H, bow=rng.normal(0.0, 0.05) * gap)
    return _Plan(
        points=points,
        base=np.ones(len(points)),
        v_mean=_draw_speed(rng, response.speed),
        power_law=False,
        sigma=0.03,
        noise=0.004,
        fade=gap,
        modulation=0.03,
        full_bell=True,
    )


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


def _time_plan(plan: _Plan, rng: np.random.Generator, rate_hz: float):
    start = plan.points[0].copy()
    pts, base = _resample(plan.points, _H, plan.base)
    s = np.linspace(0.0, _arclength(pts)[-1], len(pts))
    if plan.noise > 0:
        fade = _smoothstep(s / plan.fade) if plan.fade > 0 else np.ones_like(s)
        fade = fade * _smoothstep((s[-1] - s) / 0.3)  # open paths end where they should
        drift = np.column_stack(
            [_smooth_noise(s, rng, plan.noise), _smooth_noise(s, rng, plan.noise)]
        )
        pts = pts + fade[:, None] * drift
    pad = int(4 * plan.sigma / _H) + 2
    padded = np.pad(pts, ((pad, pad), (0, 0)), mode="reflect", reflect_type="odd")
    pts = gaussian_filter1d(padded, plan.sigma / _H, axis=0, mode="nearest")[pad:-pad]
    pts, base = _dedupe(pts, base)
    s = _arclength(pts)
    length = s[-1]
    path = CubicSpline(s, pts, axis=0)

    d1, d2 = path(s, 1), path(s, 2)
    kappa = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.maximum(
        np.linalg.norm(d1, axis=1) ** 3, 1e-12
    )
    kappa = gaussian_filter1d(kappa, 0.015 / _H, mode="nearest")
    v = base * np.exp(_smooth_noise(s, rng, plan.modulation, waves=(0.8, 3.0)))
    if plan.power_law:
        v = v * (kappa + _KAPPA0) ** (-1.0 / 3.0)
    v = gaussian_filter1d(v, 0.02 / _H, mode="nearest")
    v = np.maximum(v, 0.1 * np.median(v))

    def pseudo_time(v: np.ndarray) -> np.ndarray:
        inv = 1.0 / v
        return np.concatenate([[0.0], np.cumsum(0.5 * (inv[1:] + inv[:-1]) * np.diff(s))])

    v_mean = plan.v_mean
    if plan.full_bell:
        # A bell of mean speed v over a length L peaks near 5.8 v^2 / L in
        # acceleration: short reaches are slower (as in Fitts' law). The bell doubles
        # the pseudo-time, so the speed is doubled to keep the mean.
        v_mean = 2.0 * min(v_mean, math.sqrt(_TANGENTIAL_ACCEL * length / 5.8))
    v = v * v_mean * pseudo_time(v)[-1] / length
    v = v / (1.0 + (v / SPEED_CAP) ** 6) ** (1.0 / 6.0)  # soft cap, smooth in v
    # Hands slow down in tight turns: a soft limit on the centripetal acceleration.
    v_turn = np.sqrt(_LATERAL_ACCEL / np.maximum(kappa, 1e-9))
    v = (v**-4 + v_turn**-4) ** -0.25
    v = _limit_tangential(v, np.diff(s), _TANGENTIAL_ACCEL)
    v = gaussian_filter1d(v, 0.03 / _H, mode="nearest")
    theta = pseudo_time(v)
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
    arc = CubicSpline(theta, s)(np.clip(th, 0.0, total))
    positions = path(np.clip(arc, 0.0, length))
    positions[0] = start
    return times, positions


# ------------------------------------------------------------------ public API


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
    response : Circle, Square, Triangle, Lasa, Push or Reach
        A parsed response from the spec.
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
    if isinstance(response, Circle | Square | Triangle):
        plan = _figure_plan(response, start, object_pos, rng)
    elif isinstance(response, Lasa):
        plan = _lasa_plan(response, start, rng)
    elif isinstance(response, Push):
        plan = _push_plan(response, start, object_pos, rng, contact_offset)
    elif isinstance(response, Reach):
        plan = _reach_plan(response, start, object_pos, rng)
    else:
        raise TypeError(f"not a response: {response!r}")
    # A movement under 0.02 units (1 mm) is no movement a hand makes (e.g. a reach
    # to where the hand already is): stay at rest.
    if _arclength(plan.points)[-1] < 0.02:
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
    if isinstance(response, Circle | Square | Triangle):
        outline = _outline(response, start, object_pos, step=step)
        return _laps(outline, _entry_index(outline, start), 1.0)
    if isinstance(response, Lasa):
        from gavagai.teacher.lasa import load_lasa

        u = np.linspace(0.0, 1.0, 1000)
        strokes = []
        for _, pos in load_lasa(response.shape):
            pos = _dedupe(pos)[0]
            s = _arclength(pos)
            strokes.append(np.column_stack([np.interp(u * s[-1], s, pos[:, i]) for i in range(2)]))
        mean = np.mean(strokes, axis=0)
        return _resample(_lasa_stroke(response, mean, start), step)[0]
    if isinstance(response, Push):
        _, runway, contact, end = _push_geometry(response, start, object_pos, contact_offset)
        return _resample(np.array([start, runway, contact, end]), step)[0]
    if isinstance(response, Reach):
        target = response.target.resolve(start, object_pos)
        return _segment(start, target, step)
    raise TypeError(f"not a response: {response!r}")
