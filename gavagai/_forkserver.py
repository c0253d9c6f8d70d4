"""Imported by the workers' forkserver only (first of :data:`gavagai.parallel.PRELOAD`):
the forkserver, and every process it forks, die with their parent
(:func:`gavagai.parallel.die_with_parent`)."""

import os

from gavagai.parallel import die_with_parent

die_with_parent()
os.register_at_fork(after_in_child=die_with_parent)
