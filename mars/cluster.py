"""Episodes on many processes or machines: ``mars eval --workers N`` and ``--scheduler tcp://HOST:8786``.

An existing engine does the scheduling: Dask distributed (a ``LocalCluster`` of worker processes for
``--workers``, or the cluster behind a scheduler address). Each episode is one task, seeded by (seed, episode)
only (:func:`planner.evaluate.play`), so the results are the same for any number of workers or machines, in any
order of completion. A worker that dies has its tasks re-run by Dask on another worker.
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator, Sequence
from typing import Any

from planner.evaluate import Episode, EpisodeTask, Runner, play

log = logging.getLogger(__name__)


class ClusterError(Exception):
    """The cluster could not be reached or started (the message says which)."""


def default_workers() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


@contextlib.contextmanager
def dask_runner(*, workers: int | None = None, scheduler: str | None = None,
                allowed_failures: int = 3) -> Iterator[Runner]:
    """A :data:`~planner.evaluate.Runner` on Dask: a new ``LocalCluster`` of ``workers`` processes (one thread
    each), or the running cluster at ``scheduler``. Closed (the local cluster stopped) when the block ends."""
    import dask
    import distributed  # untyped: used through Any

    dist: Any = distributed
    if logging.getLogger().getEffectiveLevel() > logging.INFO:  # its INFO lines only with mars -v
        logging.getLogger("distributed").setLevel(logging.WARNING)

    dask.config.set({"distributed.scheduler.allowed-failures": allowed_failures,
                     "distributed.worker.daemon": False, "distributed.admin.system-monitor.gil.enabled": False})
    cluster: Any = None
    client: Any
    try:
        if scheduler is not None:
            client = dist.Client(scheduler, timeout="10s")
        else:
            cluster = dist.LocalCluster(n_workers=workers or default_workers(), threads_per_worker=1, processes=True,
                                   dashboard_address="127.0.0.1:0", worker_dashboard_address="127.0.0.1:0", host="127.0.0.1", scheduler_port=0, silence_logs=logging.ERROR)
            client = dist.Client(cluster)
    except (OSError, TimeoutError) as exc:
        if cluster is not None:
            cluster.close()
        raise ClusterError(f"cannot reach the Dask scheduler at {scheduler}: {exc}" if scheduler
                           else f"cannot start a local Dask cluster: {exc}") from None

    def run(tasks: Sequence[EpisodeTask]) -> Iterator[tuple[int, Episode]]:
        futures = {client.submit(play, task, key=f"mars-episode-{k}-{id(tasks)}", pure=False): k
                   for k, task in enumerate(tasks)}
        for future in dist.as_completed(futures):
            yield futures[future], future.result()

    try:
        yield run
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def scheduler_info(runner_scheduler: str | None, workers: int | None) -> str:
    """How the episodes run, for the progress line."""
    if runner_scheduler:
        return f"on the Dask cluster at {runner_scheduler}"
    return f"on {workers or default_workers()} local worker processes (Dask LocalCluster)"
