"""Per-mission ownership on a shared PostgreSQL store: leases, the server identity, and the change hints.

Several ``mars serve`` may share one database (a command post). Each mission has one row in ``leases``
(``mission_id, owner, expires_at``): the server that created it owns it, renews the lease from its heartbeat, and
is the only one that may write it. Every write checks (and renews) the lease in the same transaction as the
events it stores, under the lease row's lock, so a server that lost its lease cannot write, even by a race with a
takeover: the takeover waits for the write's commit, and the next write of the old owner is refused.

A server's identity (``server_id``) is held by a session-level advisory lock, so two live processes never share
one; a server killed with SIGKILL loses that lock with its session, and its leases run out at ``expires_at`` (the
database's clock decides, not the servers'). An empty ``owner`` is a free mission (released by
``mars store copy``, or made before leases existed): the next server to open the store for writing claims it.

Each write also sends ``NOTIFY mars_events, '<last seq> <mission id>'`` (delivered at commit). The payload is
only a hint: a follower reads the events from the table, after the seq it has.
"""

from __future__ import annotations

import contextlib
import os
import platform
import secrets
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import psycopg

from mission.errors import NotOwnerError, StoreError

CHANNEL = "mars_events"
#: The ``application_name`` of a listener's connection, before its server id (see ``pg_stat_activity``).
LISTENER_NAME = "mars-listen"
#: Seconds a lease lasts unless renewed (the heartbeat renews it every third of this).
DEFAULT_LEASE_S = 15.0
LEASE_RANGE_S = (0.2, 86400.0)
MIGRATION = """
CREATE TABLE leases (
    mission_id TEXT PRIMARY KEY REFERENCES missions(mission_id),
    owner TEXT NOT NULL,
    expires_at TIMESTAMPTZ NOT NULL
);
"""
_INTERVAL = "now() + %(lease)s * interval '1 second'"


def default_server_id() -> str:
    """Host, process id and a random part: unique without configuration (a restart is a new server)."""
    return f"{platform.node() or 'host'}-{os.getpid()}-{secrets.token_hex(3)}"


def check_server_id(server_id: str) -> str:
    if not isinstance(server_id, str) or not 1 <= len(server_id) <= 100 or not server_id.isprintable() \
            or server_id.strip() != server_id:
        raise StoreError(f"server id must be 1-100 printable characters without surrounding spaces, got {server_id!r}")
    return server_id


def check_lease_s(lease_s: float) -> float:
    low, high = LEASE_RANGE_S
    if not low <= float(lease_s) <= high:
        raise StoreError(f"lease must last {low:g} to {high:g} seconds, got {lease_s!r}")
    return float(lease_s)


@dataclass(frozen=True, slots=True)
class Lease:
    """Who owns a mission and for how long (``owner`` is ``""`` for a free mission)."""

    mission_id: str
    owner: str
    expires_in_s: float  # negative once expired

    @property
    def expired(self) -> bool:
        return self.expires_in_s <= 0

    def to_dict(self, server_id: str) -> dict[str, Any]:
        return {"mission_id": self.mission_id, "owner": self.owner or None, "here": self.owner == server_id,
                "expires_in_s": round(self.expires_in_s, 3), "expired": self.expired}


def identity_key(server_id: str) -> str:
    return f"mars-server:{server_id}"


def hold_identity(conn: psycopg.Connection[Any], server_id: str, where: str) -> None:
    """Take the session lock of ``server_id``; :class:`StoreBusyError` when a live process has it."""
    from mission.errors import StoreBusyError

    got = conn.execute("SELECT pg_try_advisory_lock(hashtextextended(%s, 0))", (identity_key(server_id),)).fetchone()
    if not got or not got[0]:
        raise StoreBusyError(f"{where} is already open for writing by another process as server id {server_id!r}: "
                             "one process per server id; stop the other mars serve or give this one another "
                             "--server-id")


def drop_identity(conn: psycopg.Connection[Any], server_id: str) -> None:
    """Give ``server_id``'s session lock back now. Closing the connection drops it too, but only once the server
    has noticed the session end, a moment later: a successor opening right after a clean close would be told the
    store is busy."""
    conn.execute("SELECT pg_advisory_unlock(hashtextextended(%s, 0))", (identity_key(server_id),))


def claim_free(conn: psycopg.Connection[Any], server_id: str, lease_s: float) -> None:
    """Own every mission without an owner (no lease row, or released)."""
    conn.execute(f"INSERT INTO leases SELECT mission_id, %(me)s, {_INTERVAL} FROM missions "
                 "ON CONFLICT (mission_id) DO UPDATE SET owner = EXCLUDED.owner, expires_at = EXCLUDED.expires_at "
                 "WHERE leases.owner = ''", {"me": server_id, "lease": lease_s})


def read_lease(conn: psycopg.Connection[Any], mission_id: str, *, for_update: bool = False) -> Lease | None:
    row = conn.execute("SELECT owner, EXTRACT(EPOCH FROM expires_at - now())::float8 FROM leases "
                       "WHERE mission_id = %s" + (" FOR UPDATE" if for_update else ""), (mission_id,)).fetchone()
    return None if row is None else Lease(mission_id, str(row[0]), float(row[1]))


def not_owner(lease: Lease | None, mission_id: str, server_id: str) -> StoreError:
    if lease is None:
        return StoreError(f"unknown mission {mission_id!r}")
    if not lease.owner:
        return NotOwnerError(mission_id, "", f"mission {mission_id!r} has no owner: take it over first (POST "
                                             f"/api/v1/missions/{mission_id}/takeover)")
    state = (f"its lease expired {-lease.expires_in_s:.1f} s ago: take it over with POST "
             f"/api/v1/missions/{mission_id}/takeover" if lease.expired
             else f"its lease runs {lease.expires_in_s:.1f} s more; send changes to that server")
    return NotOwnerError(mission_id, lease.owner, f"mission {mission_id!r} is owned by server {lease.owner!r}; this "
                                                  f"server ({server_id}) serves it read-only ({state})")


def hold(conn: psycopg.Connection[Any], mission_id: str, server_id: str, lease_s: float) -> None:
    """Inside a write's transaction: renew this server's lease of ``mission_id`` (locking its row), or raise
    :class:`NotOwnerError` (the transaction then stores nothing)."""
    row = conn.execute(f"UPDATE leases SET expires_at = {_INTERVAL} WHERE mission_id = %(m)s AND owner = %(me)s "
                       "RETURNING 1", {"m": mission_id, "me": server_id, "lease": lease_s}).fetchone()
    if row is None:
        raise not_owner(read_lease(conn, mission_id), mission_id, server_id)


def create(conn: psycopg.Connection[Any], mission_id: str, server_id: str, lease_s: float) -> None:
    conn.execute(f"INSERT INTO leases VALUES (%(m)s, %(me)s, {_INTERVAL})",
                 {"m": mission_id, "me": server_id, "lease": lease_s})


def notify(conn: psycopg.Connection[Any], mission_id: str, last_seq: int) -> None:
    conn.execute("SELECT pg_notify(%s, %s)", (CHANNEL, f"{last_seq} {mission_id}"))


def renew(conn: psycopg.Connection[Any], server_id: str, lease_s: float) -> set[str]:
    rows = conn.execute(f"UPDATE leases SET expires_at = {_INTERVAL} WHERE owner = %(me)s RETURNING mission_id",
                        {"me": server_id, "lease": lease_s}).fetchall()
    return {str(r[0]) for r in rows}


def take_over(conn: psycopg.Connection[Any], mission_id: str, server_id: str, lease_s: float, *,
              force: bool) -> Lease:
    """Make this server the owner once the lease expired (``force``: even before); returns the previous lease."""
    lease = read_lease(conn, mission_id, for_update=True)
    if lease is None:
        raise StoreError(f"unknown mission {mission_id!r}")
    if lease.owner and lease.owner != server_id and not lease.expired and not force:
        raise NotOwnerError(mission_id, lease.owner,
                            f"mission {mission_id!r} is owned by server {lease.owner!r}, whose lease runs "
                            f"{lease.expires_in_s:.1f} s more: take it over once the lease expired (its server "
                            "stopped renewing it), or with force=true if you know that server is gone")
    conn.execute(f"UPDATE leases SET owner = %(me)s, expires_at = {_INTERVAL} WHERE mission_id = %(m)s",
                 {"m": mission_id, "me": server_id, "lease": lease_s})
    return lease


def release(conn: psycopg.Connection[Any], server_id: str, mission_ids: list[str]) -> None:
    conn.execute("UPDATE leases SET owner = '', expires_at = now() WHERE owner = %s AND mission_id = ANY(%s)",
                 (server_id, mission_ids))


def listen(url: str, on_hint: Callable[[str, int], None], on_connect: Callable[[], None], stop: threading.Event,
           *, name: str = LISTENER_NAME, poll_s: float = 0.5, retry_s: float = 1.0) -> None:
    """Until ``stop``: ``on_hint(mission_id, last_seq)`` for each change hint, on a connection of its own;
    ``on_connect()`` after each (re)connection (hints sent while disconnected are lost: catch up then)."""
    while not stop.is_set():
        try:
            with psycopg.connect(url, autocommit=True, connect_timeout=5, application_name=name[:63]) as conn:
                conn.execute(f"LISTEN {CHANNEL}")
                on_connect()
                while not stop.is_set():
                    for note in conn.notifies(timeout=poll_s):
                        seq, _, mission_id = note.payload.partition(" ")
                        with contextlib.suppress(ValueError):
                            on_hint(mission_id, int(seq))
        except psycopg.Error:
            stop.wait(retry_s)
