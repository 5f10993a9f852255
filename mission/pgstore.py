"""The PostgreSQL event store, for a command post: the same contract as the SQLite one (:mod:`mission.storage`).

``PgStore("postgresql://USER@HOST:PORT/DB")``. Plain SQL through psycopg 3. The store API is synchronous, as the
SQLite store's is (the service calls it from worker threads), so the synchronous psycopg connection is used.

- Durable before acknowledged: every write is one transaction, committed with the server's default
  ``synchronous_commit=on`` (the commit returns once the WAL is flushed); a batch is all or none.
- Gap-free per-mission seqs: one writer per mission (below) numbers its events; the primary key (mission_id, seq)
  refuses any overlap all the same.
- One writer per mission, several servers per database (:mod:`mission.pgleases`): the server that creates a
  mission owns its lease, and every write checks the lease in its own transaction (a server that lost the lease
  cannot write: :class:`~mission.errors.NotOwnerError`). Each writer holds a session-level advisory lock on its
  ``server_id``: a second process with the same id is refused with :class:`~mission.errors.StoreBusyError`. The
  server drops the lock when the writer's session ends (a ``mars serve`` killed with SIGKILL: when its TCP
  connection closes); its leases run out ``lease_s`` after their last renewal, and another server may take over.
- Every write sends a NOTIFY hint (``mars_events``) at commit; :meth:`PgStore.listen` follows them.
- The server going away makes writes fail with :class:`~mission.errors.StoreUnavailableError` (nothing of the
  write acknowledged) and :meth:`PgStore.health` report why; the store reconnects (and takes the lock again) on
  the next call once the server is back.
- The schema is created and migrated by MARS itself: ``mars_schema`` holds the version.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import threading
from collections.abc import Callable, Iterable, Iterator
from types import TracebackType
from typing import Any, Self, TypeVar

import psycopg

from mission import pgleases
from mission.errors import EventError, NotOwnerError, StoreBusyError, StoreError, StoreUnavailableError
from mission.events import Event, MissionCreated, event_to_dict
from mission.storage import Snapshot, appendable, decode_events, intact_snapshots, redact

T = TypeVar("T")
SCHEMA_VERSION = 2
#: The transaction lock that serialises migrations of servers starting at once: "MARS" in ASCII.
MIGRATION_LOCK_KEY = 0x4D415253
_MIGRATIONS: dict[int, str] = {
    1: """
    CREATE TABLE missions (
        mission_id TEXT PRIMARY KEY,
        created_t_s DOUBLE PRECISION NOT NULL
    );
    CREATE TABLE events (
        mission_id TEXT NOT NULL REFERENCES missions(mission_id),
        seq BIGINT NOT NULL,
        t_s DOUBLE PRECISION NOT NULL,
        type TEXT NOT NULL,
        payload TEXT NOT NULL,
        PRIMARY KEY (mission_id, seq)
    );
    CREATE TABLE snapshots (
        mission_id TEXT NOT NULL REFERENCES missions(mission_id),
        seq BIGINT NOT NULL,
        format TEXT NOT NULL,
        sha256 TEXT NOT NULL,
        payload BYTEA NOT NULL,
        PRIMARY KEY (mission_id, seq)
    );
    """,
    2: pgleases.MIGRATION,
}


class PgStore:
    """Append-only event logs in one PostgreSQL database. ``writer=False``: read only, no lock.

    A writer is the server ``server_id`` (default: host, pid and a random part); it writes the missions whose
    lease it holds, each lease lasting ``lease_s`` unless renewed (:meth:`renew`, or any write)."""

    def __init__(self, url: str, *, writer: bool = True, connect_timeout_s: float = 10.0,
                 server_id: str | None = None, lease_s: float = pgleases.DEFAULT_LEASE_S) -> None:
        self.url = url
        self.path = redact(url)
        self.writer = writer
        self.server_id = pgleases.check_server_id(server_id) if server_id is not None else \
            pgleases.default_server_id()
        self.lease_s = pgleases.check_lease_s(lease_s)
        self.connect_timeout_s = connect_timeout_s
        self._lock = threading.Lock()
        self._last: dict[str, int] = {}
        self._closed = False
        self._unavailable: str | None = None
        self._conn: psycopg.Connection[Any] | None = None
        try:
            self._connect()
        except psycopg.Error as exc:
            raise StoreError(f"cannot open event store {self.path}: {_first_line(exc)}") from None

    # -- connection ----------------------------------------------------------------------------------------------
    def _connect(self) -> psycopg.Connection[Any]:
        conn = psycopg.connect(self.url, connect_timeout=max(1, int(self.connect_timeout_s)), autocommit=True)
        try:
            if self.writer:
                pgleases.hold_identity(conn, self.server_id, self.path)
                self._migrate(conn)
                pgleases.claim_free(conn, self.server_id, self.lease_s)
            else:
                self._check_version(conn)
        except BaseException:
            conn.close()
            raise
        self._conn = conn
        return conn

    def _migrate(self, conn: psycopg.Connection[Any]) -> None:
        with conn.transaction():
            conn.execute("SELECT pg_advisory_xact_lock(%s)", (MIGRATION_LOCK_KEY,))
            conn.execute("CREATE TABLE IF NOT EXISTS mars_schema (version INTEGER NOT NULL)")
            row = conn.execute("SELECT version FROM mars_schema").fetchone()
            version = 0 if row is None else int(row[0])
            if version > SCHEMA_VERSION:
                raise StoreError(f"{self.path}: schema version {version} is newer than this MARS knows "
                                 f"({SCHEMA_VERSION}); upgrade MARS")
            for step in range(version + 1, SCHEMA_VERSION + 1):
                conn.execute(_MIGRATIONS[step])
            if row is None:
                conn.execute("INSERT INTO mars_schema VALUES (%s)", (SCHEMA_VERSION,))
            elif version != SCHEMA_VERSION:
                conn.execute("UPDATE mars_schema SET version = %s", (SCHEMA_VERSION,))

    def _check_version(self, conn: psycopg.Connection[Any]) -> None:
        try:
            row = conn.execute("SELECT version FROM mars_schema").fetchone()
        except psycopg.errors.UndefinedTable:
            raise StoreError(f"{self.path} holds no MARS event store") from None
        if row is None or not 1 <= int(row[0]) <= SCHEMA_VERSION:  # reading needs no leases: version 1 reads too
            raise StoreError(f"{self.path}: expected schema version 1 to {SCHEMA_VERSION}, got {row and row[0]}")

    def _live(self) -> psycopg.Connection[Any]:
        """The connection, reconnecting after the server went away (the caller holds the lock)."""
        if self._closed:
            raise StoreError("expected an open event store, got a closed one")
        if self._conn is None or self._conn.closed or self._conn.broken:
            self._conn = None
            self._last.clear()
            try:
                return self._connect()
            except StoreBusyError as exc:
                raise StoreUnavailableError(f"{self.path}: lost the writer's lock while reconnecting: {exc}") \
                    from None
            except psycopg.OperationalError as exc:
                raise StoreUnavailableError(f"database server unreachable: {self.path}: {_first_line(exc)}") \
                    from None
        return self._conn

    # -- lifecycle -------------------------------------------------------------------------------------------
    def close(self) -> None:
        with self._lock:
            if not self._closed:
                self._closed = True
                if self._conn is not None:
                    with contextlib.suppress(psycopg.Error):
                        if self.writer:  # at once: the session's end drops it too, but only a moment later
                            pgleases.drop_identity(self._conn, self.server_id)
                    with contextlib.suppress(psycopg.Error):
                        self._conn.close()
                    self._conn = None

    def __enter__(self) -> Self:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    # -- durability --------------------------------------------------------------------------------------------
    def _transaction(self, body: Callable[[psycopg.Connection[Any]], T]) -> T:
        """Run ``body`` in one committed transaction (the caller holds the lock); an unreachable server or a
        failed commit raises :class:`StoreUnavailableError`. ``UniqueViolation`` passes through."""
        if not self.writer:
            raise StoreError(f"{self.path} is open for reading only")
        try:
            conn = self._live()
            with conn.transaction():
                result = body(conn)
        except (psycopg.errors.UniqueViolation, NotOwnerError):
            raise
        except (psycopg.OperationalError, psycopg.errors.DiskFull, psycopg.errors.InsufficientResources) as exc:
            self._unavailable = f"cannot store in {self.path}: {_first_line(exc)}"
            self._last.clear()
            raise StoreUnavailableError(self._unavailable) from None
        except StoreUnavailableError as exc:
            self._unavailable = exc.reason if hasattr(exc, "reason") else str(exc)
            raise
        self._unavailable = None
        return result

    def _read(self, body: Callable[[psycopg.Connection[Any]], T]) -> T:
        try:
            return body(self._live())
        except psycopg.OperationalError as exc:
            raise StoreError(f"cannot read {self.path}: {_first_line(exc)}") from None

    def health(self) -> str | None:
        """``None`` when writes work, else the reason; while unavailable, each call probes the server."""
        with self._lock:
            if self._closed:
                return "the event store is closed"
            if self._unavailable is None or not self.writer:
                return None
            with contextlib.suppress(StoreUnavailableError):
                self._transaction(lambda conn: conn.execute("SELECT 1"))
            return self._unavailable

    # -- writing ---------------------------------------------------------------------------------------------
    def create_mission(self, event: MissionCreated) -> int:
        mission_id = event.config.mission_id

        def body(conn: psycopg.Connection[Any]) -> None:
            conn.execute("INSERT INTO missions VALUES (%s, %s)", (mission_id, float(event.t_s)))
            _insert(conn, mission_id, 1, event)
            pgleases.create(conn, mission_id, self.server_id, self.lease_s)
            pgleases.notify(conn, mission_id, 1)

        with self._lock:
            try:
                self._transaction(body)
            except psycopg.errors.UniqueViolation:
                raise StoreError(f"mission {mission_id!r} already exists") from None
            self._last[mission_id] = 1
            return 1

    def append(self, mission_id: str, event: Event) -> int:
        return self.append_many(mission_id, [event])[-1]

    def append_many(self, mission_id: str, events: Iterable[Event]) -> list[int]:
        batch = appendable(events)
        if not batch:
            return []
        rows = [_row(e) for e in batch]  # an event that cannot be stored fails before anything is written
        with self._lock:
            last = self._last_seq_locked(mission_id)
            seqs = list(range(last + 1, last + 1 + len(batch)))

            def body(conn: psycopg.Connection[Any]) -> None:
                pgleases.hold(conn, mission_id, self.server_id, self.lease_s)
                with conn.cursor() as cur:
                    cur.executemany("INSERT INTO events VALUES (%s, %s, %s, %s, %s)",
                                    [(mission_id, seq, *row) for seq, row in zip(seqs, rows)])
                pgleases.notify(conn, mission_id, seqs[-1])

            try:
                self._transaction(body)
            except BaseException:
                self._last.pop(mission_id, None)
                raise
            self._last[mission_id] = seqs[-1]
            return seqs

    def save_snapshot(self, snapshot: Snapshot, *, keep: int = 2) -> None:
        digest = hashlib.sha256(snapshot.payload).hexdigest()

        def body(conn: psycopg.Connection[Any]) -> None:
            pgleases.hold(conn, snapshot.mission_id, self.server_id, self.lease_s)
            conn.execute("INSERT INTO snapshots VALUES (%s, %s, %s, %s, %s) ON CONFLICT (mission_id, seq) DO UPDATE "
                         "SET format = EXCLUDED.format, sha256 = EXCLUDED.sha256, payload = EXCLUDED.payload",
                         (snapshot.mission_id, snapshot.seq, snapshot.format, digest, snapshot.payload))
            conn.execute("DELETE FROM snapshots WHERE mission_id = %s AND seq NOT IN (SELECT seq FROM snapshots "
                         "WHERE mission_id = %s ORDER BY seq DESC LIMIT %s)",
                         (snapshot.mission_id, snapshot.mission_id, max(1, keep)))

        with self._lock:
            self._transaction(body)

    def _last_seq_locked(self, mission_id: str) -> int:
        if mission_id in self._last:
            return self._last[mission_id]
        row = self._read(lambda conn: conn.execute("SELECT MAX(seq) FROM events WHERE mission_id = %s",
                                                   (mission_id,)).fetchone())
        if row is None or row[0] is None:
            raise StoreError(f"unknown mission {mission_id!r}")
        self._last[mission_id] = int(row[0])
        return int(row[0])

    # -- leases (several servers on one database) ----------------------------------------------------------
    def lease(self, mission_id: str) -> pgleases.Lease | None:
        """Who owns ``mission_id`` now (``None``: no such mission, or a store from before leases)."""
        with self._lock:
            return self._read(lambda conn: pgleases.read_lease(conn, mission_id))

    def owns(self, mission_id: str) -> bool:
        lease = self.lease(mission_id)
        return lease is not None and lease.owner == self.server_id

    def renew(self) -> set[str]:
        """Renew every lease this server holds; returns their missions (one taken over elsewhere is missing)."""
        with self._lock:
            return self._transaction(lambda conn: pgleases.renew(conn, self.server_id, self.lease_s))

    def take_over(self, mission_id: str, *, force: bool = False) -> pgleases.Lease:
        """Own ``mission_id`` once its lease expired (``force``: even before; the old owner's next write is
        refused); raises :class:`NotOwnerError` while another server's lease runs. Returns the previous lease."""
        with self._lock:
            self._last.pop(mission_id, None)
            return self._transaction(lambda conn: pgleases.take_over(conn, mission_id, self.server_id, self.lease_s,
                                                                     force=force))

    def release(self, mission_ids: Iterable[str]) -> None:
        """Give up this server's leases of ``mission_ids``: the next server to open the store claims them."""
        ids = list(mission_ids)
        with self._lock:
            self._transaction(lambda conn: pgleases.release(conn, self.server_id, ids))

    def listen(self, on_hint: Callable[[str, int], None], on_connect: Callable[[], None],
               stop: threading.Event) -> None:
        """Block until ``stop``, calling ``on_hint(mission_id, last_seq)`` for every write committed by any server
        (on a connection of its own); ``on_connect()`` after each (re)connection."""
        pgleases.listen(self.url, on_hint, on_connect, stop, name=f"{pgleases.LISTENER_NAME} {self.server_id}")

    # -- reading ---------------------------------------------------------------------------------------------
    def missions(self) -> list[str]:
        with self._lock:
            rows = self._read(lambda conn: conn.execute(
                "SELECT mission_id FROM missions ORDER BY created_t_s, mission_id").fetchall())
        return [str(r[0]) for r in rows]

    def last_seq(self, mission_id: str) -> int:
        with self._lock:
            self._last.pop(mission_id, None)  # another process may have appended
            return self._last_seq_locked(mission_id)

    def events(self, mission_id: str, *, since: int = 0, limit: int | None = None) -> list[tuple[int, Event]]:
        return list(self.iter_events(mission_id, since=since, limit=limit))

    def iter_events(self, mission_id: str, *, since: int = 0, limit: int | None = None) -> Iterator[tuple[int, Event]]:
        with self._lock:
            rows = self._read(lambda conn: conn.execute(
                "SELECT seq, payload FROM events WHERE mission_id = %s AND seq > %s ORDER BY seq LIMIT %s",
                (mission_id, int(since), limit)).fetchall())
        yield from decode_events(mission_id, rows)

    def snapshots(self, mission_id: str) -> Iterator[Snapshot]:
        with self._lock:
            rows = self._read(lambda conn: conn.execute(
                "SELECT seq, format, sha256, payload FROM snapshots WHERE mission_id = %s ORDER BY seq DESC",
                (mission_id,)).fetchall())
        yield from intact_snapshots(mission_id, rows)

    def load(self, mission_id: str) -> list[Event]:
        events = [e for _, e in self.iter_events(mission_id)]
        if not events:
            raise StoreError(f"unknown mission {mission_id!r}")
        return events


def _row(event: Event) -> tuple[float, str, str]:
    try:
        payload = json.dumps(event_to_dict(event), separators=(",", ":"), allow_nan=False)
    except ValueError as exc:
        raise EventError(f"{type(event).__name__}: cannot be stored: {exc}") from None
    return float(event.t_s), type(event).__name__, payload


def _insert(conn: psycopg.Connection[Any], mission_id: str, seq: int, event: Event) -> None:
    conn.execute("INSERT INTO events VALUES (%s, %s, %s, %s, %s)", (mission_id, seq, *_row(event)))


def _first_line(exc: BaseException) -> str:
    return (str(exc).strip().splitlines() or [type(exc).__name__])[0]
