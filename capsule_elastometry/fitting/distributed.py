"""Batches on a dask.distributed cluster (the optional extra ``capsule-elastometry[dask]``).

`dask_executor` gives `run_batch` a `concurrent.futures` executor on a dask
scheduler: a ``LocalCluster`` on this machine (``address='local'``, loopback
only) or the scheduler at ``address``. The workers only fit; results come back
to the client, which alone writes the HDF5 store, so the file never needs to
be reachable from the workers. A task whose worker dies is run again
(``RETRIES`` times) on another worker.
"""

from __future__ import annotations

import contextlib

#: times dask runs a task again after its worker died
RETRIES = 2


class DaskUnavailable(RuntimeError):
    """dask.distributed is not installed."""


@contextlib.contextmanager
def dask_executor(address: str, workers: int | None = None):
    """A concurrent.futures executor on a dask cluster, closed on exit.

    Parameters
    ----------
    address : str
        'local' for a LocalCluster of worker processes on loopback, else the
        scheduler's address (for example 'tcp://head-node:8786').
    workers : int, optional
        Worker processes of a local cluster (default: one per core).

    Raises
    ------
    DaskUnavailable
        Without the optional extra.
    """
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise DaskUnavailable("dask.distributed is not installed: pip install 'capsule-elastometry[dask]'") from None
    from .batch import worker_initializer

    cluster = None
    if address == "local":
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None)
    client = Client(cluster if cluster is not None else address)
    try:
        client.run(worker_initializer)
        yield client.get_executor(retries=RETRIES, pure=False)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
