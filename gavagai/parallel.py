"""Independent pieces of a run (figures, videos) spread over the machine's cores.

A run's figures and videos are each a pure function of arrays the run already
holds, written to their own file; drawing them in worker processes changes no
byte of them (each worker draws one whole file from the same inputs, with the
same fixed style), so the output is the same whatever the number of workers.

:class:`Pool` hands functions marked :func:`deferrable` to worker processes while
it is :meth:`Pool.deferring`; outside that block (and with one worker) they run
at once in the calling process, as before. Workers come from a ``forkserver``
(never a plain ``fork`` of a process that holds threads and GL contexts) that
imports the drawing modules once. ``GAVAGAI_WORKERS`` sets the number of workers
(``1``: everything in the calling process); the default is the number of cores
this process may use.
"""

from __future__ import annotations

import contextlib
import functools
import importlib
import inspect
import multiprocessing
import os
import signal
from collections.abc import Callable, Iterator
from contextvars import ContextVar
from pathlib import Path
from typing import Any

__all__ = ["Pool", "deferrable", "warm_up", "worker_count"]

#: Modules that every worker imports before its first job (the forkserver's preload).
PRELOAD = ("gavagai", "gavagai.evaluation.figures", "gavagai.body.render")

_ACTIVE: ContextVar[Pool | None] = ContextVar("gavagai_parallel_pool", default=None)


def worker_count() -> int:
    """``GAVAGAI_WORKERS`` if set, else the cores this process may run on."""
    raw = os.environ.get("GAVAGAI_WORKERS", "").strip()
    if raw:
        try:
            n = int(raw)
        except ValueError:
            n = 0
        if n < 1:
            from gavagai.errors import InputError

            raise InputError(None, "GAVAGAI_WORKERS", f"must be a whole number >= 1, got {raw!r}")
        return n
    return len(os.sched_getaffinity(0))


def _init_worker() -> None:
    # Ctrl-C reaches the whole process group: the parent handles it (and
    # terminates the pool); a worker printing its own traceback would only add noise.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _call(module: str, name: str, args: tuple, kwargs: dict) -> Any:
    """Run a :func:`deferrable` function's body in a worker (found by name: picklable)."""
    fn = getattr(importlib.import_module(module), name)
    return fn.__wrapped__(*args, **kwargs)


def deferrable(fn: Callable) -> Callable:
    """Mark ``fn`` (a module-level function that writes one file, named by its
    ``path`` argument, and returns that path) as one a :class:`Pool` may run in a worker.

    While a pool is :meth:`Pool.deferring`, a call returns the path at once and the
    work is queued; errors are raised when the pool's block ends.
    """
    signature = inspect.signature(fn)

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        pool = _ACTIVE.get()
        if pool is None:
            return fn(*args, **kwargs)
        path = signature.bind(*args, **kwargs).arguments["path"]
        pool.submit(_call, fn.__module__, fn.__name__, args, kwargs)
        return Path(path)

    return wrapper


def _forkserver():
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(list(PRELOAD))
    return ctx


def _may_fork(workers: int) -> bool:
    # A daemonic process (a multiprocessing worker itself) may not have children.
    return workers > 1 and not multiprocessing.current_process().daemon


def warm_up() -> None:
    """Start the forkserver now, without waiting: it imports the drawing modules
    (about a second of CPU) while this process goes on, e.g. on the core that a
    serial stage leaves idle, so that a later :class:`Pool` starts at once."""
    if _may_fork(worker_count()):
        from multiprocessing import forkserver

        _forkserver()
        forkserver.ensure_running()


class Pool:
    """Worker processes for deferrable work, as a context manager.

    On leaving the block it waits for every job and raises the first error (in
    submission order); on an exception or an interrupt inside the block it
    terminates the workers at once.
    """

    def __init__(self, workers: int | None = None) -> None:
        self.workers = worker_count() if workers is None else int(workers)
        self._pool = None
        self._jobs: list = []

    def __enter__(self) -> Pool:
        if _may_fork(self.workers):
            self._pool = _forkserver().Pool(self.workers, initializer=_init_worker)
        return self

    def submit(self, fn: Callable, *args, **kwargs) -> None:
        """Queue ``fn(*args, **kwargs)``; with one worker, run it now."""
        if self._pool is None:
            self._jobs.append(fn(*args, **kwargs))
        else:
            self._jobs.append(self._pool.apply_async(fn, args, kwargs))

    @contextlib.contextmanager
    def deferring(self) -> Iterator[Pool]:
        """Inside this block, :func:`deferrable` calls are queued on this pool."""
        token = _ACTIVE.set(self)
        try:
            yield self
        finally:
            _ACTIVE.reset(token)

    def results(self) -> list:
        """Every job's result, in submission order (waits; raises a job's error)."""
        if self._pool is None:
            return list(self._jobs)
        return [job.get() for job in self._jobs]

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._pool is None:
            return
        try:
            if exc_type is None:
                self.results()
                self._pool.close()
        finally:
            self._pool.terminate()
            self._pool.join()
