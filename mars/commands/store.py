"""``mars store copy SRC DST``: move missions between event stores (a SQLite file, a PostgreSQL database).

Every event keeps its seq (the copy appends them in order to a new log), snapshots are copied beside them, and the
copy is verified before the command says so: each mission's log is read back from DST and must equal SRC's event
for event, and replaying both must give the same PMF bit for bit.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time

import numpy as np

from mars.cli import CliError
from mission import MissionCreated, Store, StoreError, open_store, replay
from mission.storage import is_url, redact

BATCH = 1000


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = subparsers.add_parser("store", help="event store tools: copy missions between SQLite and PostgreSQL",
                              description="Event store tools. 'copy' moves missions from one store to another "
                                          "(SQLite file or postgresql:// URL), verified by replaying both.")
    sub = p.add_subparsers(dest="store_command", metavar="ACTION", required=True)
    c = sub.add_parser("copy", help="copy missions from SRC to DST and verify the copy",
                       description="Copy every mission (or --mission ID ...) of SRC into DST with the same "
                                   "event seqs and snapshots, then verify: DST's log equals SRC's and both replay "
                                   "to the same PMF. DST must not hold those missions already.")
    c.add_argument("src", help="source store: a SQLite file or postgresql://USER@HOST[:PORT]/DB")
    c.add_argument("dst", help="destination store (created if it is a new SQLite file)")
    c.add_argument("--mission", action="append", default=[], metavar="ID", help="only this mission (repeatable)")
    c.set_defaults(func=run_copy)


def _open(location: str, *, writer: bool) -> Store:
    try:
        return open_store(location, writer=writer)
    except StoreError as exc:
        raise CliError(str(exc)) from None


def copy_missions(src: Store, dst: Store, mission_ids: list[str]) -> dict[str, int]:
    """Copy ``mission_ids`` from ``src`` into ``dst``; returns events copied per mission. Raises
    :class:`StoreError` when one exists in ``dst`` already or the copy does not read back equal."""
    have = set(dst.missions())
    clash = [m for m in mission_ids if m in have]
    if clash:
        raise StoreError(f"{dst.path} already holds mission(s) {', '.join(clash)}: nothing copied")
    copied: dict[str, int] = {}
    for mission_id in mission_ids:
        events = src.load(mission_id)
        first = events[0]
        if not isinstance(first, MissionCreated):
            raise StoreError(f"mission {mission_id!r} in {src.path} does not start with MissionCreated")
        dst.create_mission(first)
        for start in range(1, len(events), BATCH):
            dst.append_many(mission_id, events[start:start + BATCH])
        for snapshot in reversed(list(src.snapshots(mission_id))):  # oldest first: the newest is kept last
            dst.save_snapshot(snapshot, keep=2)
        back = dst.load(mission_id)
        if back != events:
            raise StoreError(f"mission {mission_id!r}: the copy in {dst.path} does not read back equal")
        if not np.array_equal(replay(back).pmf(), replay(events).pmf()):
            raise StoreError(f"mission {mission_id!r}: the copy replays to another PMF")
        release = getattr(dst, "release", None)  # a shared PostgreSQL store: the next server to open it owns them
        if release is not None:
            release([mission_id])
        copied[mission_id] = len(events)
    return copied


def run_copy(args: argparse.Namespace) -> int:
    if args.src == args.dst:
        raise CliError("SRC and DST are the same store")
    if not is_url(args.src):
        from pathlib import Path

        if not Path(args.src).exists():
            raise CliError(f"no such event store: {args.src}")
    t0 = time.perf_counter()
    src = _open(args.src, writer=False)
    with contextlib.closing(src):
        ids = args.mission or src.missions()
        unknown = [m for m in ids if m not in src.missions()]
        if unknown:
            raise CliError(f"no mission {unknown[0]!r} in {redact(args.src)} (has: {', '.join(src.missions()) or 'none'})")
        dst = _open(args.dst, writer=True)
        with contextlib.closing(dst):
            try:
                copied = copy_missions(src, dst, ids)
            except StoreError as exc:
                raise CliError(str(exc)) from None
    total = sum(copied.values())
    for mission_id, n in copied.items():
        print(f"{mission_id}: {n} events copied, log and replayed PMF equal")
    print(f"copied {len(copied)} mission(s), {total} events, {redact(args.src)} -> {redact(args.dst)} in "
          f"{time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0
