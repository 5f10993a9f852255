"""The SQLite event store: append-only, one log per mission, durable before acknowledgement.

The database runs in WAL mode with ``synchronous=FULL``: when :meth:`EventStore.append` returns, the event
survives a crash of the process (or of the machine). Each mission's events are numbered from 1 (``seq``).
One store may be shared by threads; calls are serialized by a lock. It implements :class:`mission.storage.Store`.

One writer per file: a writer holds an exclusive ``flock`` on ``FILE.lock`` (the pid inside) for its lifetime, so a
second ``mars serve`` on the same file is refused at start; the kernel drops the lock when the process dies.
Every write checks afterwards that the file is still the one it opened (not deleted, not replaced): a write into
a deleted file is not durable and is refused like one that hit a full disk.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import sqlite3
import threading
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from types import TracebackType
from typing import Self, TypeVar

from mission.errors import StoreBusyError, StoreError, StoreUnavailableError
from mission.events import Event, MissionCreated, event_to_dict
from mission.storage import Snapshot, appendable, decode_events, intact_snapshots

T = TypeVar("T")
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
CREATE TABLE IF NOT EXISTS snapshots (
    mission_id TEXT NOT NULL REFERENCES missions(mission_id),
    seq INTEGER NOT NULL,
    format TEXT NOT NULL,
    sha256 TEXT NOT NULL,
    payload BLOB NOT NULL,
    PRIMARY KEY (mission_id, seq)
);
"""


def _lock_writer(path: str) -> tuple[int, bool]:
    """``(fd, created)``: an fd holding an exclusive flock on ``path + ".lock"``, and whether this call made the
    file; raises :class:`StoreBusyError` if another process holds the lock."""
    lock_path = f"{path}.lock"
    created = False
    try:
        try:
            fd = os.open(lock_path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o644)
            created = True
        except FileExistsError:
            fd = os.open(lock_path, os.O_RDWR)
    except OSError as exc:
        raise StoreError(f"cannot open event store {path}: cannot create {lock_path}: {exc.strerror}") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
        os.close(fd)
        raise StoreBusyError(f"{path} is already open for writing by another process (pid {holder}): one writer "
                             "per store; stop the other mars serve or pass another --db") from None
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
    return fd, created


def _reason(exc: sqlite3.Error, path: str) -> str:
    name = getattr(exc, "sqlite_errorname", "")
    if name == "SQLITE_FULL":
        return f"disk full: {path}: {exc}; free some space, writes resume by themselves"
    if name.startswith("SQLITE_IOERR"):
        return f"I/O error on {path}: {exc}"
    if name == "SQLITE_READONLY" or name.startswith("SQLITE_READONLY"):
        return f"{path} is read-only: {exc}"
    return f"{path}: {exc}"


class EventStore:
    """Append-only event logs in one SQLite file (``":memory:"`` for a throw-away store).

    ``writer=False`` opens for reading only (``mars replay`` beside a running ``mars serve``): no lock, no writes.
    """

    def __init__(self, path: str | Path, *, writer: bool = True) -> None:
        self.path = str(path)
        self.writer = writer
        self._lock_fd: int | None = None
        self._identity: tuple[int, int] | None = None
        file_backed = self.path != ":memory:" and not self.path.startswith("file:")
        made_lock_file = False
        if writer and file_backed:
            self._lock_fd, made_lock_file = _lock_writer(self.path)
        try:
            self._db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None, timeout=30.0)
            if writer:
                self._db.execute("PRAGMA journal_mode=WAL")
                self._db.execute("PRAGMA synchronous=FULL")
                self._db.execute("PRAGMA foreign_keys=ON")
                self._db.executescript(_SCHEMA)
            row = self._db.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone()
            if row is None and writer:
                self._db.execute("INSERT INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
            elif row is not None and int(row[0]) != SCHEMA_VERSION:
                raise StoreError(f"{self.path}: expected schema version {SCHEMA_VERSION}, got {row[0]}")
        except (sqlite3.DatabaseError, StoreError) as exc:
            if made_lock_file:  # a refused open leaves no file behind (we still hold the lock: no one else uses it)
                os.unlink(f"{self.path}.lock")
            self._release()
            if isinstance(exc, StoreError):
                raise
            raise StoreError(f"cannot open event store {self.path}: {exc}") from exc
        if file_backed:
            st = os.stat(self.path)
            self._identity = (st.st_dev, st.st_ino)
        self._lock = threading.Lock()
        self._last: dict[str, int] = {}
        self._closed = False
        self._unavailable: str | None = None

    # -- lifecycle -------------------------------------------------------------------------------------------
    def close(self) -> None:
        with self._lock:
            if not self._closed:
                self._db.close()
                self._closed = True
                self._release()

    def _release(self) -> None:
        if self._lock_fd is not None:
            os.close(self._lock_fd)  # closing the fd drops the flock
            self._lock_fd = None

    def __enter__(self) -> Self:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def _check_open(self) -> None:
        if self._closed:
            raise StoreError("expected an open event store, got a closed one")

    # -- durability --------------------------------------------------------------------------------------------
    def _file_problem(self) -> str | None:
        """Why the file this store opened is no longer the one at its path (``None`` when it still is)."""
        if self._identity is None:
            return None
        try:
            st = os.stat(self.path)
        except FileNotFoundError:
            return (f"the database file {self.path} was deleted while in use: nothing more can be stored; "
                    "restore it or restart mars serve")
        except OSError as exc:
            return f"the database file {self.path} cannot be checked: {exc.strerror}"
        if (st.st_dev, st.st_ino) != self._identity:
            return f"the database file {self.path} was replaced by another file while in use; restart mars serve"
        return None

    def _transaction(self, body: Callable[[], T]) -> T:
        """Run ``body`` in one durable write transaction (the caller holds the lock).

        Raises :class:`StoreUnavailableError` when the write cannot be made durable: the disk or database is full,
        an I/O error, or the file was deleted or replaced (checked again after the commit, before anything is
        acknowledged). ``sqlite3.IntegrityError`` passes through (a caller's conflict, not the store's state).
        """
        self._check_open()
        if not self.writer:
            raise StoreError(f"{self.path} is open for reading only")
        problem = self._file_problem()
        if problem is None:
            try:
                self._db.execute("BEGIN IMMEDIATE")
                try:
                    result = body()
                    self._db.execute("COMMIT")
                except BaseException:
                    if self._db.in_transaction:
                        with contextlib.suppress(sqlite3.Error):
                            self._db.execute("ROLLBACK")
                    raise
            except sqlite3.IntegrityError:
                raise
            except sqlite3.Error as exc:
                problem = _reason(exc, self.path)
            else:
                problem = self._file_problem()
                if problem is None:
                    self._unavailable = None
                    return result
        self._unavailable = problem
        self._last.clear()
        raise StoreUnavailableError(problem)

    def health(self) -> str | None:
        """``None`` when writes work, else the reason; while unavailable, each call probes with a tiny write."""
        with self._lock:
            if self._closed:
                return "the event store is closed"
            problem = self._file_problem()
            if problem is not None or self._unavailable is None or not self.writer:
                return problem
            with contextlib.suppress(StoreUnavailableError):
                self._transaction(lambda: self._db.execute(
                    "INSERT OR REPLACE INTO meta VALUES ('probe', ?)", (str(os.getpid()),)))
            return self._unavailable

    # -- writing ---------------------------------------------------------------------------------------------
    def create_mission(self, event: MissionCreated) -> int:
        """Start a mission's log with its :class:`MissionCreated` event (seq 1)."""
        mission_id = event.config.mission_id

        def body() -> None:
            self._db.execute("INSERT INTO missions VALUES (?, ?)", (mission_id, float(event.t_s)))
            self._insert(mission_id, 1, event)

        with self._lock:
            try:
                self._transaction(body)
            except sqlite3.IntegrityError:
                raise StoreError(f"mission {mission_id!r} already exists") from None
            self._last[mission_id] = 1
            return 1

    def append(self, mission_id: str, event: Event) -> int:
        """Durably append one event; returns its seq."""
        return self.append_many(mission_id, [event])[-1]

    def append_many(self, mission_id: str, events: Iterable[Event]) -> list[int]:
        """Durably append events in one transaction (all or none); returns their seqs."""
        batch = appendable(events)
        if not batch:
            return []
        with self._lock:
            self._check_open()
            last = self._last_seq_locked(mission_id)
            seqs = list(range(last + 1, last + 1 + len(batch)))

            def body() -> None:
                for seq, event in zip(seqs, batch):
                    self._insert(mission_id, seq, event)

            try:
                self._transaction(body)
            except BaseException:
                self._last.pop(mission_id, None)
                raise
            self._last[mission_id] = seqs[-1]
            return seqs

    def save_snapshot(self, snapshot: Snapshot, *, keep: int = 2) -> None:
        """Store ``snapshot`` (checksummed) and drop all but the newest ``keep`` of its mission."""
        digest = hashlib.sha256(snapshot.payload).hexdigest()

        def body() -> None:
            self._db.execute("INSERT OR REPLACE INTO snapshots VALUES (?, ?, ?, ?, ?)",
                             (snapshot.mission_id, snapshot.seq, snapshot.format, digest, snapshot.payload))
            self._db.execute("DELETE FROM snapshots WHERE mission_id=? AND seq NOT IN "
                             "(SELECT seq FROM snapshots WHERE mission_id=? ORDER BY seq DESC LIMIT ?)",
                             (snapshot.mission_id, snapshot.mission_id, max(1, keep)))

        with self._lock:
            self._transaction(body)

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
        yield from decode_events(mission_id, rows)

    def snapshots(self, mission_id: str) -> Iterator[Snapshot]:
        """The mission's intact snapshots, newest first (one whose checksum fails is skipped)."""
        with self._lock:
            self._check_open()
            try:
                rows = self._db.execute("SELECT seq, format, sha256, payload FROM snapshots WHERE mission_id=? "
                                        "ORDER BY seq DESC", (mission_id,)).fetchall()
            except sqlite3.OperationalError:  # a reader on a store written before snapshots existed
                rows = []
        yield from intact_snapshots(mission_id, rows)

    def load(self, mission_id: str) -> list[Event]:
        """A mission's whole log."""
        events = [e for _, e in self.iter_events(mission_id)]
        if not events:
            raise StoreError(f"unknown mission {mission_id!r}")
        return events
