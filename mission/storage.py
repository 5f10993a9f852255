"""The contract of an event store, in one place: what the service needs from any backend.

:class:`mission.store.EventStore` (SQLite, embedded) implements it; a second backend (PostgreSQL for a command post)
implements the same :class:`Store` protocol and runs the same contract tests (``tests/mission/store_contract.py``).

Rules every backend keeps:

- ``create_mission``/``append``/``append_many`` return only once the events are durable; a batch is all or none.
  Each mission's events are numbered from 1 (``seq``), without gaps.
- A store that cannot make a write durable (disk full, file deleted, server gone) raises
  :class:`~mission.errors.StoreUnavailableError` with a reason a person can act on; nothing of that write is
  acknowledged. :meth:`Store.health` then returns the reason until a write (or a probe) succeeds again.
- One writer per store: opening a second writer on the same store raises :class:`~mission.errors.StoreBusyError`.
- Snapshots are an optimisation, never the truth: :meth:`Store.snapshots` yields the newest first, and a reader
  skips any it cannot use and falls back to the log.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from mission.errors import EventError, StoreError
from mission.events import Event, MissionCreated, event_from_dict


@dataclass(frozen=True, slots=True)
class Snapshot:
    """A saved state of one mission right after event ``seq``; ``payload`` is opaque to the store."""

    mission_id: str
    seq: int
    format: str
    payload: bytes


@runtime_checkable
class Store(Protocol):
    """An append-only event log per mission, with snapshots beside it."""

    path: str

    def close(self) -> None: ...

    # -- writing -----------------------------------------------------------------------------------------------
    def create_mission(self, event: MissionCreated) -> int: ...

    def append(self, mission_id: str, event: Event) -> int: ...

    def append_many(self, mission_id: str, events: Iterable[Event]) -> list[int]: ...

    def save_snapshot(self, snapshot: Snapshot, *, keep: int = 2) -> None:
        """Store ``snapshot`` durably and drop all but the newest ``keep`` of its mission."""

    # -- reading -----------------------------------------------------------------------------------------------
    def missions(self) -> list[str]: ...

    def last_seq(self, mission_id: str) -> int: ...

    def events(self, mission_id: str, *, since: int = 0, limit: int | None = None) -> list[tuple[int, Event]]: ...

    def iter_events(self, mission_id: str, *, since: int = 0,
                    limit: int | None = None) -> Iterator[tuple[int, Event]]: ...

    def load(self, mission_id: str) -> list[Event]: ...

    def snapshots(self, mission_id: str) -> Iterator[Snapshot]:
        """The mission's intact snapshots, newest first (a damaged one is skipped, never raised)."""

    # -- state -------------------------------------------------------------------------------------------------
    def health(self) -> str | None:
        """``None`` when writes work, else why they do not (e.g. "disk full: ...")."""


def appendable(events: Iterable[Event]) -> list[Event]:
    """``events`` as a batch any store may append after a log's first event (``MissionCreated`` starts a log)."""
    batch = list(events)
    if any(isinstance(e, MissionCreated) for e in batch):
        raise EventError("MissionCreated starts a log: use create_mission")
    return batch


def decode_events(mission_id: str, rows: Iterable[tuple[int, str]]) -> Iterator[tuple[int, Event]]:
    """``(seq, event)`` from stored ``(seq, JSON payload)`` rows (every backend stores the same payload)."""
    for seq, payload in rows:
        try:
            yield int(seq), event_from_dict(json.loads(payload))
        except (ValueError, EventError) as exc:
            raise StoreError(f"mission {mission_id!r} event {seq} is unreadable: {exc}") from exc


def intact_snapshots(mission_id: str, rows: Iterable[tuple[int, str, str, bytes]]) -> Iterator[Snapshot]:
    """The snapshots of stored ``(seq, format, sha256, payload)`` rows whose checksum holds, in row order."""
    for seq, fmt, digest, payload in rows:
        if hashlib.sha256(bytes(payload)).hexdigest() == digest:
            yield Snapshot(mission_id, int(seq), str(fmt), bytes(payload))


def open_store(location: str, *, writer: bool = True) -> Store:
    """The store at ``location``: a ``postgresql://USER@HOST[:PORT]/DB`` URL (:class:`mission.pgstore.PgStore`)
    or a SQLite file path (:class:`mission.store.EventStore`, the embedded default)."""
    if is_url(location):
        from mission.pgstore import PgStore  # psycopg is imported only by those who use PostgreSQL

        return PgStore(location, writer=writer)
    from mission.store import EventStore

    return EventStore(location, writer=writer)


def is_url(location: str) -> bool:
    """Whether ``location`` names a PostgreSQL database rather than a SQLite file."""
    return location.startswith(("postgresql://", "postgres://"))


def redact(url: str) -> str:
    """``url`` without its password (for messages and logs)."""
    head, sep, tail = url.partition("://")
    if "@" not in tail:
        return url
    cred, _, host = tail.rpartition("@")
    user = cred.split(":", 1)[0]
    return f"{head}{sep}{user}@{host}"
