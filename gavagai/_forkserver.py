"""Imported by the workers' forkserver only (first of :data:`gavagai.parallel.PRELOAD`):
no process of it outlives the run's process, even one killed by SIGKILL.

The forkserver ends once its parent (the run's process) is gone; every process
it forks dies with it (:func:`gavagai.parallel.die_with_parent`). A process
forked just as the run was killed would otherwise wait for ever for its job,
keeping the forkserver alive and the run's stderr open. The forkserver watches
its parent by polling rather than by ``PR_SET_PDEATHSIG``, which fires when the
*thread* that started it ends (a pool may be started from any thread).
"""

import os
import threading
import time

from gavagai.parallel import die_with_parent

_RUN = os.getppid()


def _watch() -> None:
    while os.getppid() == _RUN:
        time.sleep(0.2)
    os._exit(0)


threading.Thread(target=_watch, daemon=True).start()
os.register_at_fork(after_in_child=die_with_parent)
