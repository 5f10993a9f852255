"""The PostgreSQL store keeps the store contract (the same tests as SQLite's), against a real PostgreSQL server
started for the test session (Debian's ``postgresql`` package: ``initdb`` + ``pg_ctl`` on a free loopback port),
and its own rules: a writer killed with SIGKILL releases the store, the server going away is a 503-style
``StoreUnavailableError`` and a ``health`` reason, and the store recovers when the server is back."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from collections.abc import Iterator

import pytest

from bench._pgcluster import PgCluster
from mission import MissionConfig, Reading, Store, StoreError, StoreUnavailableError, open_store, replay
from mission.pgstore import PgStore
from mission.storage import redact
from tests.mission.store_contract import StoreContract, created

pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def pg() -> Iterator[PgCluster]:
    with PgCluster() as cluster:
        yield cluster


class TestPgStore(StoreContract):
    @pytest.fixture
    def location(self, pg: PgCluster) -> str:
        return pg.create_database()

    def open_store(self, location: str) -> Store:
        return PgStore(location, server_id="contract")  # one writer per server id: the contract's "store"


def test_open_store_picks_the_backend_by_location(pg: PgCluster, tmp_path: object) -> None:
    url = pg.create_database()
    store = open_store(url)
    try:
        assert isinstance(store, PgStore) and store.path == url
        store.create_mission(created())
        store.append("m1", Reading(101.0, 2, 3, True, source="mavlink", system_id=1, seq=4, confidence=0.9))
        events = store.load("m1")
        assert events[1] == Reading(101.0, 2, 3, True, source="mavlink", system_id=1, seq=4, confidence=0.9)
        assert replay(events).readings == 1
    finally:
        store.close()
    reader = open_store(url, writer=False)  # beside no writer, or beside one: reading needs no lock
    try:
        assert reader.missions() == ["m1"]
        with pytest.raises(StoreError, match="reading only"):
            reader.create_mission(created("m2"))
    finally:
        reader.close()


def test_a_password_never_appears_in_messages() -> None:
    assert redact("postgresql://mars:s3cret@db.example:5432/ops") == "postgresql://mars@db.example:5432/ops"
    with pytest.raises(StoreError) as err:
        PgStore("postgresql://mars:s3cret@127.0.0.1:1/ops", connect_timeout_s=1)
    assert "s3cret" not in str(err.value) and "cannot open event store" in str(err.value)


def test_a_writer_killed_with_sigkill_releases_the_store(pg: PgCluster) -> None:
    url = pg.create_database()
    script = textwrap.dedent(f"""
        import sys, time
        from mission.pgstore import PgStore
        from tests.mission.store_contract import created
        store = PgStore({url!r}, server_id="a")
        store.create_mission(created())
        print("ready", flush=True)
        time.sleep(120)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True,
                            cwd=os.path.dirname(os.path.dirname(os.path.dirname(__file__))))
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
        with pytest.raises(StoreError, match="another process as server id 'a'"):
            PgStore(url, server_id="a")
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        store = PgStore(url, server_id="a")  # the server ends the dead writer's session, and its lock with it
        try:
            assert store.missions() == ["m1"] and store.last_seq("m1") == 1
            assert store.append("m1", Reading(101.0, 0, 0, True)) == 2  # the same id still owns its mission
        finally:
            store.close()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        if proc.stdout is not None:
            proc.stdout.close()


def test_the_server_going_away_is_unavailable_then_recovers() -> None:
    with PgCluster() as own:  # a cluster of its own: this test stops the server
        url = own.create_database()
        store = PgStore(url, connect_timeout_s=2)
        try:
            store.create_mission(created())
            assert store.append("m1", Reading(101.0, 0, 0, True)) == 2
            own.stop("immediate")
            with pytest.raises(StoreUnavailableError, match="cannot store|unreachable"):
                store.append("m1", Reading(102.0, 0, 1, True))
            assert store.health() is not None
            own.start()
            assert store.append("m1", Reading(103.0, 0, 2, True)) == 3  # nothing of the failed write was stored
            assert store.health() is None
            assert [seq for seq, _ in store.events("m1")] == [1, 2, 3]
        finally:
            store.close()


def test_configs_round_trip_bit_identically(pg: PgCluster) -> None:
    url = pg.create_database()
    config = MissionConfig.for_scenario("m1", created().config.scenario)  # type: ignore[arg-type]
    with PgStore(url) as store:
        store.create_mission(created())
        first = store.load("m1")[0]
    assert first == created() and config.mission_id == "m1"
