"""The cluster options that ``mars eval`` and ``mars sweep`` share: ``--workers N`` and ``--scheduler URL``."""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Iterator
from typing import Any

from mars.cli import CliError
from mars.cluster import ClusterError, dask_runner, default_workers, scheduler_info
from planner.evaluate import Runner

#: Without --workers, runs of fewer episodes than this play in this process.
SMALL_RUN = 40


def add_cluster_options(p: Any) -> None:
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="play the episodes on N local worker processes (a Dask LocalCluster; default: the "
                        f"machine's cores, or 1 for runs under {SMALL_RUN} episodes; 1: in this process). "
                        "The results are the same for any N")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:8786",
                   help="play the episodes on a running Dask distributed cluster instead")


def check_cluster_options(args: argparse.Namespace) -> None:
    if args.workers is not None and args.workers < 1:
        raise CliError(f"--workers must be >= 1, got {args.workers}")
    if args.workers is not None and args.scheduler is not None:
        raise CliError("--workers and --scheduler exclude each other: the cluster has its own workers")


def chosen_workers(args: argparse.Namespace, n_episodes: int) -> int | None:
    """The local workers to start (``None`` with ``--scheduler``): by default, a few episodes are played here, as
    a local cluster's start-up (~2 s) would cost more than it saves."""
    if args.workers is not None:
        return int(args.workers)
    if args.scheduler:
        return None
    return 1 if n_episodes < SMALL_RUN else default_workers()


@contextlib.contextmanager
def episode_runner(args: argparse.Namespace, n_episodes: int, *, announce: bool = True) -> Iterator[Runner | None]:
    """The runner for ``n_episodes`` episodes: ``None`` (in this process) or a Dask cluster's, open in the block."""
    workers = chosen_workers(args, n_episodes)
    if n_episodes == 0 or (args.scheduler is None and workers == 1):
        yield None
        return
    if announce:
        print(f"playing {n_episodes} episodes {scheduler_info(args.scheduler, workers)}", file=sys.stderr)
    try:
        with dask_runner(workers=workers, scheduler=args.scheduler) as runner:
            yield runner
    except ClusterError as exc:
        raise CliError(str(exc)) from None
