"""The SQLite event store: append-only, one log per mission, durable before acknowledgement.

The database runs in WAL mode with ``synchronous=FULL``: when :meth:`EventStore.append` returns, the event
survives a crash of the process (or of the machine). Each mission's events are numbered from 1 (``seq``).
One store may be shared by threads; calls are serialized by a lock.
"""

from __future__ import annotations

import json
import sqlite3
import threading
from collections.abc import Iterable, Iterator
from pathlib import Path
from types import TracebackType

from mission.errors import EventError, StoreError
from mission.events import Event, MissionCreated, event_from_dict, event_to_dict

SCHEMA_VERSION = 1
_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS missions (
    mission_id TEXT PRIMARY KEY,
    created_t_s REAL NOT NULL
);
CREATE TABLE IF NOT EXISTS events (
    mission_id TEXT NOT NULL REFERENCES missions(mission_id),
    seq INTEGER NOT NULL,
    t_s REAL NOT NULL,
    type TEXT NOT NULL,
    payload TEXT NOT NULL,
    PRIMARY KEY (mission_id, seq)
) WITHOUT ROWID;
"""


class EventStore:
    """Append-only event logs in one SQLite file (``":memory:"`` for a throw-away store)."""

    def __init__(self, path: str | Path) -> None:
        self.path = str(path)
        try:
            self._db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None, timeout=30.0)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=FULL")
            self._db.execute("PRAGMA foreign_keys=ON")
            self._db.executescript(_SCHEMA)
            row = self._db.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone()
            if row is None:
                self._db.execute("INSERT INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
            elif int(row[0]) != SCHEMA_VERSION:
                raise StoreError(f"{self.path}: expected schema version {SCHEMA_VERSION}, got {row[0]}")
        except sqlite3.DatabaseError as exc:
            raise StoreError(f"cannot open event store {self.path}: {exc}") from exc
        self._lock = threading.Lock()
        self._last: dict[str, int] = {}
        self._closed = False

    # -- lifecycle -------------------------------------------------------------------------------------------
    def close(self) -> None:
        with self._lock:
            if not self._closed:
                self._db.close()
                self._closed = True

    def __enter__(self) -> EventStore:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def _check_open(self) -> None:
        if self._closed:
            raise StoreError("expected an open event store, got a closed one")

    # -- writing ---------------------------------------------------------------------------------------------
    def create_mission(self, event: MissionCreated) -> int:
        """Start a mission's log with its :class:`MissionCreated` event (seq 1)."""
        mission_id = event.config.mission_id
        with self._lock:
            self._check_open()
            try:
                self._db.execute("BEGIN IMMEDIATE")
                self._db.execute("INSERT INTO missions VALUES (?, ?)", (mission_id, float(event.t_s)))
                self._insert(mission_id, 1, event)
                self._db.execute("COMMIT")
            except sqlite3.IntegrityError:
                self._db.execute("ROLLBACK")
                raise StoreError(f"mission {mission_id!r} already exists") from None
            self._last[mission_id] = 1
            return 1

    def append(self, mission_id: str, event: Event) -> int:
        """Durably append one event; returns its seq."""
        return self.append_many(mission_id, [event])[-1]

    def append_many(self, mission_id: str, events: Iterable[Event]) -> list[int]:
        """Durably append events in one transaction (all or none); returns their seqs."""
        batch = list(events)
        if not batch:
            return []
        if any(isinstance(e, MissionCreated) for e in batch):
            raise EventError("MissionCreated starts a log: use create_mission")
        with self._lock:
            self._check_open()
            last = self._last_seq_locked(mission_id)
            seqs = list(range(last + 1, last + 1 + len(batch)))
            self._db.execute("BEGIN IMMEDIATE")
            try:
                for seq, event in zip(seqs, batch):
                    self._insert(mission_id, seq, event)
                self._db.execute("COMMIT")
            except BaseException:
                self._db.execute("ROLLBACK")
                self._last.pop(mission_id, None)
                raise
            self._last[mission_id] = seqs[-1]
            return seqs

    def _insert(self, mission_id: str, seq: int, event: Event) -> None:
        payload = json.dumps(event_to_dict(event), separators=(",", ":"), allow_nan=False)
        self._db.execute("INSERT INTO events VALUES (?, ?, ?, ?, ?)",
                         (mission_id, seq, float(event.t_s), type(event).__name__, payload))

    def _last_seq_locked(self, mission_id: str) -> int:
        if mission_id in self._last:
            return self._last[mission_id]
        row = self._db.execute("SELECT MAX(seq) FROM events WHERE mission_id=?", (mission_id,)).fetchone()
        if row is None or row[0] is None:
            raise StoreError(f"unknown mission {mission_id!r}")
        self._last[mission_id] = int(row[0])
        return int(row[0])

    # -- reading ---------------------------------------------------------------------------------------------
    def missions(self) -> list[str]:
        """Mission ids, oldest first."""
        with self._lock:
            self._check_open()
            rows = self._db.execute("SELECT mission_id FROM missions ORDER BY created_t_s, mission_id").fetchall()
        return [r[0] for r in rows]

    def last_seq(self, mission_id: str) -> int:
        with self._lock:
            self._check_open()
            self._last.pop(mission_id, None)  # another process may have appended
            return self._last_seq_locked(mission_id)

    def events(self, mission_id: str, *, since: int = 0, limit: int | None = None) -> list[tuple[int, Event]]:
        """``(seq, event)`` pairs with ``seq > since``, in order, at most ``limit``."""
        return list(self.iter_events(mission_id, since=since, limit=limit))

    def iter_events(self, mission_id: str, *, since: int = 0, limit: int | None = None) -> Iterator[tuple[int, Event]]:
        with self._lock:
            self._check_open()
            rows = self._db.execute(
                "SELECT seq, payload FROM events WHERE mission_id=? AND seq>? ORDER BY seq LIMIT ?",
                (mission_id, int(since), -1 if limit is None else int(limit)),
            ).fetchall()
        for seq, payload in rows:
            try:
                yield int(seq), event_from_dict(json.loads(payload))
            except (ValueError, EventError) as exc:
                raise StoreError(f"mission {mission_id!r} event {seq} is unreadable: {exc}") from exc

    def load(self, mission_id: str) -> list[Event]:
        """A mission's whole log."""
        events = [e for _, e in self.iter_events(mission_id)]
        if not events:
            raise StoreError(f"unknown mission {mission_id!r}")
        return events
