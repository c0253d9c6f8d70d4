"""The controlled physics loop, compiled: controller, ``mj_step2`` and ``mj_step1`` in numba.

Why: stepped from Python, each physics step paid about 4 us of interpreter and
binding overhead (two binding calls, the controller's call with 14 arguments)
on top of MuJoCo's own 3.4 us, which held the controlled physics at 0.45-0.5 of
raw ``mj_step`` (benchmarks/bench_body.py). Here one Python call runs a whole
control period.

MuJoCo's C functions are called by address in the ``libmujoco`` that the
bindings load (``ctypes`` resolves it; the version is checked), on the bindings'
own ``mjModel`` and ``mjData`` (``_address``), so every number is the one the
bindings would give (tests/test_body_controller.py compares the two loops
bitwise). MuJoCo's warnings keep going to the bindings' log handler. One thing
differs: a *fatal* MuJoCo error (``mju_error``, e.g. an exhausted arena) inside
this loop ends the process with MuJoCo's message instead of raising
``mujoco.FatalError``; the arm's arena use is a small fraction of its size
(tests/test_body_controller.py), so none is expected. :func:`available` is
False where the library cannot be found, and the Python loop runs instead.
"""

from __future__ import annotations

import ctypes
import functools
from pathlib import Path

import mujoco
import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from gavagai.body.controller import _control


@functools.cache
def _functions() -> tuple[int, int] | None:
    """Addresses of ``mj_step1`` and ``mj_step2`` in the bindings' libmujoco, or None."""
    here = Path(mujoco.__file__).parent
    names = sorted(here.glob("libmujoco.so*")) + sorted(here.glob("libmujoco*.dylib"))
    for path in names:
        try:
            lib = ctypes.PyDLL(str(path))  # already loaded by the bindings: same handle
        except OSError:
            continue
        lib.mj_versionString.restype = ctypes.c_char_p
        if lib.mj_versionString().decode() != mujoco.mj_versionString():
            continue
        return tuple(
            ctypes.cast(getattr(lib, f), ctypes.c_void_p).value for f in ("mj_step1", "mj_step2")
        )
    return None


def available() -> bool:
    """Whether the compiled loop can run (MuJoCo's library was found)."""
    return _functions() is not None


@intrinsic
def _call_md(typingctx, fn, m, d):
    """Call ``void fn(const mjModel*, mjData*)`` given the three addresses (integers)."""

    def codegen(context, builder, signature, args):
        vp = ir.IntType(8).as_pointer()
        f = builder.inttoptr(args[0], ir.FunctionType(ir.VoidType(), [vp, vp]).as_pointer())
        builder.call(f, [builder.inttoptr(args[1], vp), builder.inttoptr(args[2], vp)])
        return context.get_dummy_value()

    return types.void(fn, m, d), codegen


@numba.njit(cache=True)
def _steps(  # noqa: PLR0913 (numba kernel)
    fns, m, d, nstep, time, dt, ref, rest, gains, views, ctrl, out, warnings, log, qlog
):
    """Run up to ``nstep`` controlled steps; return how many ran, the time, and
    whether MuJoCo warned.

    ``time`` advances as MuJoCo advances ``d->time`` (``+= timestep`` per
    step). A step that raises a MuJoCo warning ends the loop after it: MuJoCo
    may have reset the state (and ``d->time``), and the caller goes on in Python.
    """
    Msp, midx, xanchor, xsite, qpos, qvel, bias, passive = views
    w0 = warnings.sum()
    k = 0
    while k < nstep:
        _control(
            ref, time, rest, gains, Msp, midx, xanchor, xsite, qpos, qvel, bias, passive, ctrl, out
        )
        if log.shape[0]:
            log[k, 0], log[k, 1], log[k, 2] = time, xsite[0], xsite[1]
            log[k, 3:] = out
        if qlog.shape[0]:
            qlog[k] = qpos
        _call_md(fns[1], m, d)
        _call_md(fns[0], m, d)
        time += dt
        k += 1
        if warnings.sum() != w0:
            return k, time, True
    return k, time, False


def run(physics, nstep: int, log: bool, qlog: bool) -> tuple[int, np.ndarray, np.ndarray]:
    """Up to ``nstep`` compiled steps of ``physics`` (a :class:`~gavagai.body.physics.Physics`).

    Returns the number of steps run (fewer after a MuJoCo warning: the caller
    steps the rest in Python) and the tracking and qpos logs of those steps
    (empty when not asked for).
    """
    m, d, ctrl = physics.model.ptr, physics.data.ptr, physics.controller
    views = ctrl.bound_views(d)
    log_buf = np.empty((nstep if log else 0, 9))
    qlog_buf = np.empty((nstep if qlog else 0, m.nq))
    fns = np.array(_functions(), dtype=np.int64)
    done, time, warned = _steps(
        fns, m._address, d._address, nstep, d.time, m.opt.timestep, ctrl._ref, ctrl.rest,
        ctrl._gains, views, d.ctrl, ctrl._out, d.warning.number, log_buf, qlog_buf,
    )  # fmt: skip
    if not warned and time != d.time:
        raise RuntimeError(f"compiled loop time {time!r} differs from MuJoCo's {d.time!r}")
    return done, log_buf[: done if log else 0], qlog_buf[: done if qlog else 0]
