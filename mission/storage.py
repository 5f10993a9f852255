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

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from mission.events import Event, MissionCreated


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
