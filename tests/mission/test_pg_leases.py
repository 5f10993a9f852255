"""Several writers on one PostgreSQL store (:mod:`mission.pgleases`): each owns the missions it created, a write to
another's mission is refused and stores nothing, a lease that runs out may be taken over (and then fences the old
owner), free missions are claimed, and every commit sends a hint that a listener receives. Against a real
PostgreSQL 15 (the session's throwaway cluster)."""

from __future__ import annotations

import threading
from collections.abc import Iterator

import psycopg
import pytest

from bench._pgcluster import PgCluster
from mission import NotOwnerError, Reading, Snapshot, StoreBusyError, StoreError
from mission.pgstore import PgStore
from tests.mission.store_contract import created
from tests.pg import pg_cluster  # noqa: F401 -- the fixture
from tests.waiting import wait_until

pytestmark = pytest.mark.integration


@pytest.fixture
def url(pg_cluster: PgCluster) -> str:  # noqa: F811
    return pg_cluster.create_database()


@pytest.fixture
def two(url: str) -> Iterator[tuple[PgStore, PgStore]]:
    a = PgStore(url, server_id="a", lease_s=0.5)
    b = PgStore(url, server_id="b", lease_s=0.5)
    try:
        yield a, b
    finally:
        a.close()
        b.close()


def _reading(t: float) -> Reading:
    return Reading(t, 0, 1, True)


def test_each_server_writes_only_the_missions_it_owns(two: tuple[PgStore, PgStore]) -> None:
    a, b = two
    a.create_mission(created("m1"))
    b.create_mission(created("m2"))
    assert a.owns("m1") and not a.owns("m2") and b.owns("m2")
    with pytest.raises(NotOwnerError, match="owned by server 'a'; this server \\(b\\) serves it read-only") as err:
        b.append("m1", _reading(101.0))
    assert err.value.owner == "a" and err.value.mission_id == "m1"
    with pytest.raises(NotOwnerError):
        b.append_many("m1", [_reading(101.0), _reading(102.0)])
    assert a.append("m1", _reading(103.0)) == 2  # nothing of b's refused writes was stored
    assert [seq for seq, _ in b.events("m1")] == [1, 2] and b.missions() == ["m1", "m2"]


def test_a_live_lease_refuses_takeover_an_expired_one_allows_it_and_fences_the_old_owner(
        two: tuple[PgStore, PgStore]) -> None:
    a, b = two
    a.create_mission(created("m1"))
    a.renew()
    with pytest.raises(NotOwnerError, match="whose lease runs .* s more"):
        b.take_over("m1")
    # a stops renewing (as a server killed with SIGKILL does): its lease runs out by the database's clock
    wait_until(lambda: b.lease("m1").expired, "a's lease to expire", timeout_s=30)  # type: ignore[union-attr]
    previous = b.take_over("m1")
    assert previous.owner == "a" and previous.expired
    assert b.owns("m1") and not a.owns("m1")
    with pytest.raises(NotOwnerError, match="owned by server 'b'"):
        a.append("m1", _reading(101.0))  # a, come back, cannot write: b holds the lease
    assert "m1" not in a.renew()
    assert b.append("m1", _reading(102.0)) == 2  # gap-free across the owners
    with pytest.raises(StoreError, match="unknown mission"):
        b.take_over("nope")


def test_force_takes_a_live_lease(two: tuple[PgStore, PgStore]) -> None:
    a, b = two
    a.create_mission(created("m1"))
    b.take_over("m1", force=True)
    with pytest.raises(NotOwnerError):
        a.save_snapshot(Snapshot("m1", 1, "test-1", b"state"))  # a snapshot is a write too
    assert b.append("m1", _reading(102.0)) == 2


def test_one_process_per_server_id_and_free_missions_are_claimed(url: str) -> None:
    a = PgStore(url, server_id="a")
    try:
        a.create_mission(created("m1"))
        with pytest.raises(StoreBusyError, match="server id 'a'"):
            PgStore(url, server_id="a")
        a.release(["m1"])
        assert a.lease("m1").owner == ""  # type: ignore[union-attr]
        with pytest.raises(NotOwnerError, match="has no owner"):
            a.append("m1", _reading(101.0))
    finally:
        a.close()
    with PgStore(url, server_id="c") as c:  # the next writer to open the store claims the free mission
        assert c.owns("m1") and c.append("m1", _reading(101.0)) == 2


def test_a_store_from_before_leases_is_migrated_and_its_missions_claimed(url: str) -> None:
    with PgStore(url, server_id="old") as old:
        old.create_mission(created("m1"))
    with psycopg.connect(url, autocommit=True) as conn:  # back to schema 1: no leases table
        conn.execute("DROP TABLE leases")
        conn.execute("UPDATE mars_schema SET version = 1")
    with PgStore(url, writer=False) as reader:  # a reader reads version 1 as it is
        assert reader.missions() == ["m1"]
    with PgStore(url, server_id="new") as new:
        assert new.owns("m1") and new.append("m1", _reading(101.0)) == 2


def test_every_commit_sends_a_hint_to_listeners(two: tuple[PgStore, PgStore]) -> None:
    a, b = two
    hints: list[tuple[str, int]] = []
    connected = threading.Event()
    stop = threading.Event()
    listener = threading.Thread(target=b.listen, args=(lambda m, s: hints.append((m, s)), connected.set, stop))
    listener.start()
    try:
        assert connected.wait(30)
        a.create_mission(created("m1"))
        a.append_many("m1", [_reading(101.0), _reading(102.0)])
        with pytest.raises(NotOwnerError):
            b.append("m1", _reading(103.0))  # a refused write commits nothing, and hints nothing
        a.append("m1", _reading(104.0))
        a.create_mission(created("m2"))
        # hints arrive in commit order on the listener's connection: once m2's is here, all of m1's are
        wait_until(lambda: ("m2", 1) in hints, "the hint of m2", timeout_s=30)
        assert hints == [("m1", 1), ("m1", 3), ("m1", 4), ("m2", 1)]
    finally:
        stop.set()
        listener.join(10)


def test_missions_copied_in_are_free_for_the_next_server(url: str, tmp_path: object) -> None:
    from pathlib import Path

    from mars.commands.store import copy_missions
    from mission import EventStore

    src = EventStore(Path(str(tmp_path)) / "field.db")
    try:
        src.create_mission(created("m1"))
        src.append("m1", _reading(101.0))
        with PgStore(url, server_id="copy") as dst:
            assert copy_missions(src, dst, ["m1"]) == {"m1": 2}
            assert dst.lease("m1").owner == ""  # type: ignore[union-attr]
    finally:
        src.close()
    with PgStore(url, server_id="team") as team:
        assert team.owns("m1") and team.append("m1", _reading(102.0)) == 3


def test_a_listener_whose_connection_is_cut_reconnects_and_says_so(two: tuple[PgStore, PgStore], url: str) -> None:
    a, b = two
    hints: list[tuple[str, int]] = []
    connections: list[float] = []
    stop = threading.Event()
    listener = threading.Thread(target=b.listen, args=(lambda m, s: hints.append((m, s)),
                                                       lambda: connections.append(1.0), stop))
    listener.start()
    try:
        wait_until(lambda: len(connections) == 1, "the listener to connect", timeout_s=30)
        with psycopg.connect(url, autocommit=True) as admin:  # the database drops the listener's session
            cut = admin.execute("SELECT pg_terminate_backend(pid) FROM pg_stat_activity WHERE application_name = %s",
                                ("mars-listen b",)).fetchall()
        assert cut == [(True,)]
        # on_connect again: the follower then catches up from the table (hints sent meanwhile are lost)
        wait_until(lambda: len(connections) == 2, "the listener to reconnect", timeout_s=30)
        a.create_mission(created("m1"))
        wait_until(lambda: ("m1", 1) in hints, "a hint after the reconnection", timeout_s=30)
    finally:
        stop.set()
        listener.join(10)


def test_a_closed_writer_gives_its_server_id_back_at_once(url: str) -> None:
    # the server id's session lock is given back by close() itself, not left for PostgreSQL to drop once it
    # notices the session ended: a successor opening right after a clean close must not be told it is busy.
    # Checked without the race: the unlock is what frees it, the watching session still open
    from mission import pgleases

    with psycopg.connect(url, autocommit=True) as holder, psycopg.connect(url, autocommit=True) as other:
        pgleases.hold_identity(holder, "s1", "here")
        with pytest.raises(StoreBusyError):
            pgleases.hold_identity(other, "s1", "here")
        pgleases.drop_identity(holder, "s1")
        pgleases.hold_identity(other, "s1", "here")  # free while the first session is still open
    for _ in range(20):  # and through the store: open, close, open again, at once
        PgStore(url, server_id="s2").close()
