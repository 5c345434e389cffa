"""Executors: how the tasks of a batch run, one file each behind one interface.

Every executor takes the validated :class:`~flatscan.batch.config.ExecutorConfig`
and runs ``tasks`` with :meth:`Executor.run`, calling ``done(record)`` once per
task as it finishes (in this process, in the order they finish):

* ``serial`` (:mod:`.serial`): in this process, one scan after the other;
* ``processes`` (:mod:`.processes`): a small pool of spawned worker processes
  that knows which scan each worker runs, so a dying worker fails only its scan;
* ``dask`` (:mod:`.dask`): a Dask cluster (``address:``) or a ``LocalCluster``.

A ``KeyboardInterrupt`` propagates out of :meth:`Executor.run` once the
workers are stopped and their temporary folders removed.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Callable

from flatscan.batch.config import ExecutorConfig
from flatscan.batch.task import Task

__all__ = ["Executor", "make_executor", "EXECUTOR_TYPES"]


class Executor(ABC):
    """Runs the tasks of a batch; ``config.workers`` is already capped at the number of tasks."""

    def __init__(self, config: ExecutorConfig):
        self.config = config

    @abstractmethod
    def run(self, tasks: list[Task], done: Callable[[dict], None]) -> None:
        """Run every task, calling ``done(record)`` for each as it finishes."""


def make_executor(config: ExecutorConfig) -> Executor:
    """The executor of ``config.type``."""
    if config.type == "serial":
        from flatscan.batch.executors.serial import SerialExecutor as cls
    elif config.type == "processes":
        from flatscan.batch.executors.processes import ProcessExecutor as cls
    elif config.type == "dask":
        from flatscan.batch.executors.dask import DaskExecutor as cls
    else:
        raise ValueError(f"executor.type: expected one of {', '.join(EXECUTOR_TYPES)}, got {config.type!r}")
    return cls(config)


EXECUTOR_TYPES = ("serial", "processes", "dask")
