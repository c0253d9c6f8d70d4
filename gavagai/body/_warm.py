"""Imported by the worker processes' forkserver only (:data:`gavagai.parallel.PRELOAD`):
:func:`gavagai.body.batch.warm` once there, so that no worker pays it."""

from gavagai.body.batch import warm

warm()
