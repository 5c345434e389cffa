"""The ``serial`` executor: every scan in this process, one after the other."""

from __future__ import annotations

from typing import Callable

from flatscan.batch.executors import Executor
from flatscan.batch.task import Task, run_task

__all__ = ["SerialExecutor"]


class SerialExecutor(Executor):
    """Runs the tasks in this process, in order."""

    def run(self, tasks: list[Task], done: Callable[[dict], None]) -> None:
        for t in tasks:
            done(run_task(t))
