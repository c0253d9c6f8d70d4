"""The body's workspace: where the hand may be placed and commanded to go.

The workspace is the paper workspace grown by its margin,
``units.reachable_box()`` (x in [-3.25, 3.75], y in [-2.75, 3.75] paper units):
an axis-aligned box, so membership and projection are closed forms over arrays,
and convex, so the straight reference between two of its points never leaves
it. The controller projects the end of each control period onto it, so the
whole reference stays inside.

Why this set and not everything the arm can reach: inverse kinematics reaches
the whole disc of radius 10 units about the base for bearings from -15 to 195
degrees (scanned), but the controller keeps one elbow branch along a path, and
below the box, near the base, strokes need the other one: a LASA Z stroke
reaching (2.54, -3.35) drove the wrist onto its limit (3.2 mm RMS), while inside
the box every LASA shape (placed in its lower corners and near the base, at
nominal speeds 0.5 and 1.5) tracks within 0.08 mm RMS and circles anywhere
within 0.04 mm (tests/test_body_tracking.py). Inside the box every point has a
posture at least 15 degrees clear of every joint limit (tests/test_body.py), and
the farthest corner is 0.87 of the full reach, clear of the straight-arm
singularity.

One class serves metres (the controller) and paper units (the accessors).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Workspace:
    """Axis-aligned box ``lo <= p <= hi`` (any length unit, per axis)."""

    lo: np.ndarray
    hi: np.ndarray

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Boolean mask (...,) of the points (..., 2) inside the workspace (NaN is outside)."""
        p = np.asarray(points, float)
        return ((p >= self.lo) & (p <= self.hi)).all(axis=-1)

    def project(self, points: np.ndarray) -> np.ndarray:
        """The nearest workspace points (..., 2): Euclidean projection, identity inside."""
        return np.clip(np.asarray(points, float), self.lo, self.hi)

    def scaled(self, factor: float) -> Workspace:
        """The same box in other units (``factor`` new units per old unit)."""
        return Workspace(self.lo * factor, self.hi * factor)
