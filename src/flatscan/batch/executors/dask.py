"""The ``dask`` executor: the same per-scan task on a Dask cluster.

An existing cluster (``executor.address``) or a ``LocalCluster`` on 127.0.0.1
whose HTTP routes take a free port (``pip install 'flatscan[dask]'``). Workers must see the
output root at the same path -- unless the scans and ``out:`` are URLs
(:mod:`flatscan.batch.remote`): then each worker reads its scan from the bucket
into its own temporary folder and uploads its outputs, sharing no disk. A task whose worker dies (``KilledWorker``) or
whose connection is lost is one failed scan; the others go on.
"""

from __future__ import annotations

import uuid
from typing import Callable

from flatscan.batch.config import BatchError
from flatscan.batch.executors import Executor
from flatscan.batch.task import Task, record, remove_tmp, run_task

__all__ = ["DaskExecutor"]


class DaskExecutor(Executor):
    """Submits every task to a Dask cluster and collects them as they complete."""

    def _client(self):
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise BatchError("executor: dask needs the optional extra: pip install 'flatscan[dask]'") from None
        ex = self.config
        if ex.address:
            try:
                return Client(ex.address, timeout="20s"), None
            except (OSError, TimeoutError) as exc:
                raise BatchError(f"executor.address: cannot reach the Dask scheduler at {ex.address} "
                                 f"({exc})") from None
        # ":0": the scheduler's HTTP routes on a free port (None still listens on 8787, and a second
        # batch or any other Dask on the machine made it warn about the port taken)
        cluster = LocalCluster(n_workers=ex.n_workers, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=":0")
        return Client(cluster), cluster

    def run(self, tasks: list[Task], done: Callable[[dict], None]) -> None:
        from distributed import as_completed

        client, cluster = self._client()
        run = uuid.uuid4().hex[:8]
        futures = {}
        try:
            for t in tasks:
                futures[client.submit(run_task, t, key=f"flatscan-{t.name}-{run}", pure=False)] = t
            for fut in as_completed(list(futures)):
                t = futures[fut]
                try:
                    rec = fut.result()
                except Exception as exc:  # noqa: BLE001 -- KilledWorker, lost connection ...
                    remove_tmp(t.out, t.name)
                    rec = record(t.name, "failed", stage="worker", key=t.key,
                                 error=f"the Dask task failed ({type(exc).__name__}: {exc}); no output was kept")
                done(rec)
        except BaseException:
            client.cancel(list(futures))
            raise
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
                for t in tasks:  # workers stopped mid-scan leave temporary folders
                    remove_tmp(t.out, t.name)
