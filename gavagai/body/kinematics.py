"""Closed-form kinematics of the planar 3-link arm, used to reset it at rest.

The arm is redundant (3 joints, 2-D hand), so inverse kinematics picks, among
all postures reaching a point, the one closest to a curled rest posture and
clear of the joint limits. The same rest posture is the controller's null-space
target, so a reset posture is one the controller would itself drift towards.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ArmGeometry:
    """Base position (m), link lengths (m) and joint limits (rad) of the arm."""

    base: np.ndarray
    lengths: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    def forward(self, q: np.ndarray) -> np.ndarray:
        """Hand position (m) for joint angles ``q`` (..., 3)."""
        q = np.asarray(q, dtype=float)
        a = np.cumsum(q, axis=-1)
        x = self.base[0] + (self.lengths * np.cos(a)).sum(-1)
        y = self.base[1] + (self.lengths * np.sin(a)).sum(-1)
        return np.stack([x, y], axis=-1)

    def limit_margin(self, q: np.ndarray) -> np.ndarray:
        """Smallest distance (rad) of any joint to its limit; negative when outside."""
        q = np.asarray(q, dtype=float)
        return np.minimum(q - self.lower, self.upper - q).min(axis=-1)


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def inverse(
    geom: ArmGeometry,
    target: np.ndarray,
    rest: np.ndarray,
    *,
    min_margin: float = np.deg2rad(15.0),
    n_phi: int = 1440,
) -> np.ndarray | None:
    """Joint angles that put the hand at ``target`` (m), or None if unreachable.

    Sweeps the orientation of the last link, solves the remaining 2-link problem
    in closed form (both elbow signs), and keeps the solution nearest ``rest``
    among those at least ``min_margin`` from every joint limit. Exact for any
    swept orientation, so the grid only limits how close to ``rest`` we get.
    """
    l1, l2, l3 = geom.lengths
    phi = np.linspace(-np.pi, np.pi, n_phi, endpoint=False)
    w = (
        np.asarray(target, float)[None, :]
        - geom.base
        - l3 * np.stack([np.cos(phi), np.sin(phi)], 1)
    )
    r2 = (w**2).sum(1)
    c2 = (r2 - l1**2 - l2**2) / (2 * l1 * l2)
    ok = np.abs(c2) <= 1.0
    if not ok.any():
        return None
    phi, w, c2 = phi[ok], w[ok], c2[ok]
    sols = []
    for sign in (1.0, -1.0):
        q2 = sign * np.arccos(np.clip(c2, -1, 1))
        q1 = np.arctan2(w[:, 1], w[:, 0]) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
        q3 = phi - q1 - q2
        # q1 may live outside [-pi, pi] (the shoulder range spans 240 degrees):
        # try both representatives of the shoulder angle.
        for shift in (0.0, 2 * np.pi, -2 * np.pi):
            q = np.stack([_wrap(q1) + shift, _wrap(q2), _wrap(q3)], 1)
            sols.append(q)
    q = np.concatenate(sols)
    valid = geom.limit_margin(q) >= min_margin
    if not valid.any():
        return None
    q = q[valid]
    best = np.argmin(((q - rest) ** 2).sum(1))
    return q[best]
