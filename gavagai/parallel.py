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

import atexit
import collections
import contextlib
import functools
import importlib
import inspect
import itertools
import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from contextvars import ContextVar
from pathlib import Path
from typing import Any

__all__ = ["Pool", "deferrable", "map_chunks", "warm_up", "worker_count"]

#: Modules that every worker imports before its first job (the forkserver's preload):
#: ``gavagai._forkserver`` first (no worker outlives the run), the drawing, the body
#: (``gavagai.body._warm`` also loads its compiled loop) and the policies that
#: reproductions receive (0.8 s of imports, scikit-learn's, that each worker would
#: otherwise pay on its first job).
PRELOAD = (
    "gavagai._forkserver",
    "gavagai",
    "gavagai.evaluation.figures",
    "gavagai.body.render",
    "gavagai.body._warm",
    "gavagai.learning.policy",
)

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


def die_with_parent() -> None:
    """Linux: this process is killed when its parent ends (``PR_SET_PDEATHSIG``):
    every process the workers' forkserver forks (see ``gavagai._forkserver``)."""
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    parent, pr_set_pdeathsig = os.getppid(), 1
    ctypes.CDLL(None).prctl(pr_set_pdeathsig, signal.SIGKILL)
    if os.getppid() != parent:  # the parent ended before the call above
        os._exit(1)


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


def _call_chunk(module: str, name: str, args: tuple, chunk: list) -> list:
    return getattr(importlib.import_module(module), name)(*args, chunk)


def map_chunks(
    fn: Callable[..., list], args: tuple, items: list, workers: int | None = None
) -> list:
    """``fn(*args, items)`` computed a contiguous chunk at a time by several processes.

    ``fn`` (a module-level function, found by name in the workers) maps a list
    to a list of as many results, each a function of its own item only; the
    chunks' results are put back in order, so the list is the one a serial call
    gives. ``workers`` processes compute: this one, taking chunks from the end,
    and ``workers - 1`` pool workers taking them from the front. The pool is
    started in the background on first use and kept (:func:`_lazy_pool`): this
    process never waits for it to come up, it works meanwhile. With one worker
    (``GAVAGAI_WORKERS=1``), one item, or in a worker process itself, it is the
    serial call. Four chunks a process even out items of unequal cost.
    """
    workers = worker_count() if workers is None else int(workers)
    workers = min(workers, len(items))
    if not _may_fork(workers):
        return fn(*args, items)
    n = min(len(items), 4 * workers)
    bounds = [round(i * len(items) / n) for i in range(n + 1)]
    chunks = [items[a:b] for a, b in itertools.pairwise(bounds)]
    shared = _Shared(len(chunks))
    pool = _lazy_pool(workers - 1)
    feeder = threading.Thread(target=shared.feed, args=(pool, fn, args, chunks), daemon=True)
    feeder.start()
    try:
        while (i := shared.take(front=False)) is not None:
            shared.done[i] = fn(*args, chunks[i])
            CHUNKS["here"] += 1
    except BaseException:  # an error or an interrupt here: the feeding stops too
        shared.stop = True
        raise
    finally:
        feeder.join()  # at once if the pool took no chunk, else when its chunks are in
    if shared.error is not None:
        raise shared.error
    return [y for part in shared.done for y in part]


class _LazyPool:
    """``n`` worker processes (a ``ProcessPoolExecutor``: a worker that dies breaks
    the pool with an error instead of a hang) started by a background thread;
    :attr:`ready` is set once they are up (or failed: :attr:`error`)."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.executor = None
        self.error: BaseException | None = None
        self.ready = threading.Event()
        # Not a daemon: an interrupted run exits only once the workers being
        # started are up (killing this thread mid-start would leave a worker
        # unpickling its queue's lock after the run freed it, printing a traceback).
        threading.Thread(target=self._start).start()

    def _start(self) -> None:
        from concurrent.futures import ProcessPoolExecutor

        try:
            ex = ProcessPoolExecutor(self.n, mp_context=_forkserver(), initializer=_init_worker)
            for f in [ex.submit(int) for _ in range(self.n)]:  # every worker started
                f.result()
            self.executor = ex
        except BaseException as exc:
            self.error = exc
        finally:
            self.ready.set()

    def terminate(self) -> None:
        """Stop the workers now (an interrupted :func:`map_chunks`); the next call
        starts a new pool."""
        self.error = RuntimeError("the pool was terminated")
        for process in list(self.executor._processes.values()):
            process.terminate()
        self.executor.shutdown(wait=False, cancel_futures=True)


_LAZY: dict[int, _LazyPool] = {}
#: How many chunks of :func:`map_chunks` this process and the workers computed
#: (for tests and benchmarks).
CHUNKS: collections.Counter = collections.Counter()
_LAZY_LOCK = threading.Lock()


def _lazy_pool(n: int) -> _LazyPool:
    """The process's pool of ``n`` workers for :func:`map_chunks`, kept for the
    process's life (workers keep what they loaded: the body's environments) and
    shut down at exit; a broken one is replaced on the next call."""
    with _LAZY_LOCK:
        if not _LAZY:
            atexit.register(_shut_down)
        lazy = _LAZY.get(n)
        if lazy is None or lazy.error is not None or _broken(lazy):
            lazy = _LAZY[n] = _LazyPool(n)
        return lazy


def _shut_down() -> None:
    """At exit, while modules still exist (a pool collected later, in the
    interpreter's teardown, prints an ignored exception)."""
    with _LAZY_LOCK:
        for lazy in _LAZY.values():
            if lazy.executor is not None:
                lazy.executor.shutdown(wait=True, cancel_futures=True)
        _LAZY.clear()


def _broken(lazy: _LazyPool) -> bool:
    return lazy.executor is not None and getattr(lazy.executor, "_broken", False)


class _Shared:
    """Chunk indices handed out from both ends: the pool's feeder takes the first,
    the calling process the last; ``done`` holds each chunk's results."""

    def __init__(self, n: int) -> None:
        self.todo = collections.deque(range(n))
        self.done: list = [None] * n
        self.lock = threading.Lock()
        self.stop = False
        self.error: BaseException | None = None

    def take(self, front: bool) -> int | None:
        with self.lock:
            if self.stop or not self.todo:
                return None
            return self.todo.popleft() if front else self.todo.pop()

    def feed(self, lazy: _LazyPool, fn: Callable, args: tuple, chunks: list) -> None:
        """Keep the pool's workers busy until no chunk is left (runs in a thread)."""
        try:
            while not lazy.ready.wait(0.05):
                if self.stop or not self.todo:
                    return  # done (or stopped) before the pool came up
            if lazy.error is not None:
                raise lazy.error
            inflight: collections.deque = collections.deque()
            while True:
                while len(inflight) < lazy.n and (i := self.take(front=True)) is not None:
                    job = (fn.__module__, fn.__name__, args, chunks[i])
                    inflight.append((i, lazy.executor.submit(_call_chunk, *job)))
                if not inflight:
                    return
                i, future = inflight[0]
                try:
                    self.done[i] = future.result(timeout=0.05)  # a worker's error is raised
                    inflight.popleft()
                    CHUNKS["workers"] += 1
                except TimeoutError:
                    if self.stop:  # an error or an interrupt in the calling thread
                        lazy.terminate()
                        return
        except BaseException as exc:  # handed to the calling thread
            self.error, self.stop = exc, True
