"""The body's workspace: where the hand may be asked to go, in closed form.

The workspace is the half-disc in front of the base,

    W = { p : |p - base| <= radius,  p_y >= base_y },

with ``radius`` a fraction :data:`REACH_FRACTION` of the arm's full reach. It is
convex, so the straight reference between two of its points never leaves it:
the controller projects the end of each control period onto ``W`` and the whole
reference stays inside. ``W`` is kept inside the set that inverse kinematics
reaches with every joint 15 degrees clear of its limits (the joint limits allow
angles from about -15 to 195 degrees about the base at every radius, scanned in
tests/test_body_limits.py), and it holds the paper workspace plus its margin
(``units.reachable_box()``, at most 0.873 of the reach from the base).

One class serves metres (the controller) and paper units (the physics
accessors): it only knows a centre and a radius in the caller's units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Fraction of the full reach (sum of link lengths) the workspace extends to.
#: A straight arm is singular (the Jacobian loses rank at full reach); at 0.95
#: the elbow and wrist stay bent by about 25 degrees in total, and the farthest
#: corner of the paper workspace plus margin (0.873 of the reach) is inside.
REACH_FRACTION = 0.95


@dataclass(frozen=True)
class Workspace:
    """Half-disc of ``radius`` about ``base`` on the side y >= base_y (any length unit)."""

    base: np.ndarray
    radius: float

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Boolean mask (...,) of the points (..., 2) inside the workspace (NaN is outside)."""
        d = np.asarray(points, float) - self.base
        with np.errstate(invalid="ignore"):
            return ((d**2).sum(-1) <= self.radius**2) & (d[..., 1] >= 0.0)

    def project(self, points: np.ndarray) -> np.ndarray:
        """The nearest workspace points (..., 2) (Euclidean projection; identity inside).

        First onto the half-plane, then radially onto the disc: exact for a
        half-disc whose centre lies on the cutting line.
        """
        d = np.array(points, float) - self.base
        d[..., 1] = np.maximum(d[..., 1], 0.0)
        r = np.sqrt((d**2).sum(-1, keepdims=True))
        scale = np.minimum(1.0, self.radius / np.maximum(r, 1e-300))
        return self.base + d * scale
