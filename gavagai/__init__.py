"""gavagai: unified imitation learning of linguistic and non-linguistic skills.

A runnable, measured reproduction of Cederborg & Oudeyer, "From Language to Motor
Gavagai" (IEEE TAMD 2013) on a MuJoCo planar arm. Data flows through the
sub-packages in this order: ``teacher`` -> ``body`` -> ``perception`` ->
``learning`` -> ``reproduction`` -> ``evaluation``.
"""

from __future__ import annotations

import os

# Off-screen rendering needs its GL backend chosen before mujoco is first
# imported; EGL works headless (Mesa llvmpipe). A user's own choice wins.
os.environ.setdefault("MUJOCO_GL", "egl")
if os.environ["MUJOCO_GL"] in ("egl", "osmesa"):
    os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])

__version__ = "0.1.0"

__all__ = ["ILOGMR", "__version__"]


def __getattr__(name: str):
    # Lazy so that `import gavagai` stays cheap and does not import mujoco.
    if name == "ILOGMR":
        from gavagai.learning.ilogmr import ILOGMR

        return ILOGMR
    raise AttributeError(name)
