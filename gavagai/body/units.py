"""Paper units <-> metres, and the workspace the experiments may ask for.

The paper's experiments are written in screen units (objects at x in [-1, 2],
y in [-1.25, 2], hand starts near (0, -1.4)). The body works in metres. One
scale maps one to the other; nothing else in the package converts units.
"""

from __future__ import annotations

import numpy as np

#: Metres per paper unit: a 0.5-unit circle is 2.5 cm, 1 unit/s is 5 cm/s,
#: which keeps the arm near the size of the prototype measured in the notes.
SCALE = 0.05

#: Every point the paper's experiments ask for (objects, circles around them,
#: hand starts, far starts of experiment 2's task 7), as (xmin, xmax, ymin, ymax).
PAPER_WORKSPACE = (-2.5, 3.0, -2.0, 3.0)

#: Reachability is guaranteed (and tested) on the workspace grown by this margin.
REACH_MARGIN = 0.75

#: Hand height above the table in metres (constant: the arm is planar).
HAND_Z = 0.01


def to_metres(p: np.ndarray) -> np.ndarray:
    """Paper units -> metres (any shape)."""
    return np.asarray(p, dtype=float) * SCALE


def to_paper(p: np.ndarray) -> np.ndarray:
    """Metres -> paper units (any shape)."""
    return np.asarray(p, dtype=float) / SCALE


def reachable_box(margin: float = REACH_MARGIN) -> tuple[float, float, float, float]:
    """The paper workspace grown by ``margin`` units on every side."""
    x0, x1, y0, y1 = PAPER_WORKSPACE
    return (x0 - margin, x1 + margin, y0 - margin, y1 + margin)
