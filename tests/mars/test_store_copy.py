"""``mars store copy``: a SQLite file to a real PostgreSQL database and back, verified by replaying both."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bench._pgcluster import PgCluster
from mission import EventStore, PersonMoved, Reading, Snapshot, open_store, replay
from tests.mission.store_contract import created
from tests.pg import pg_cluster  # noqa: F401 -- the fixture

pytestmark = pytest.mark.integration
ROOT = Path(__file__).resolve().parents[2]


def _mars(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "mars", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=120, check=False)


def test_copy_sqlite_to_postgresql_and_back_keeps_every_event_and_the_pmf(tmp_path: Path,
                                                                         pg_cluster: PgCluster) -> None:  # noqa: F811
    src = tmp_path / "field.db"
    rng = np.random.default_rng(3)
    with EventStore(src) as store:
        for mid in ("m1", "m2"):
            store.create_mission(created(mid))
            store.append_many(mid, [Reading(101.0 + i, int(rng.integers(0, 5)), int(rng.integers(0, 9)),
                                            bool(rng.integers(0, 2)), source="mavlink", system_id=1, seq=i)
                                    for i in range(2500)])  # more than one copy batch
            store.append(mid, PersonMoved(3000.0, "E", 0, 1))
        store.save_snapshot(Snapshot("m1", 50, "test-1", b"state"))
    url = pg_cluster.create_database("copy")
    done = _mars("store", "copy", str(src), url)
    assert done.returncode == 0, done.stderr
    assert "m1: 2502 events copied, log and replayed PMF equal" in done.stdout
    back = tmp_path / "back.db"
    done = _mars("store", "copy", url, str(back), "--mission", "m2")
    assert done.returncode == 0, done.stderr
    with EventStore(src, writer=False) as a, EventStore(back, writer=False) as b:
        assert b.missions() == ["m2"] and b.load("m2") == a.load("m2")
        assert np.array_equal(replay(b.load("m2")).pmf(), replay(a.load("m2")).pmf())
    pg = open_store(url, writer=False)
    try:
        assert [(s.seq, s.payload) for s in pg.snapshots("m1")] == [(50, b"state")]
    finally:
        pg.close()
    again = _mars("store", "copy", str(src), url)  # the missions are there already: refused, nothing changed
    assert again.returncode == 2 and "already holds mission(s) m1, m2: nothing copied" in again.stderr


def test_copy_refuses_what_it_cannot_do(tmp_path: Path) -> None:
    missing = _mars("store", "copy", str(tmp_path / "nope.db"), str(tmp_path / "out.db"))
    assert missing.returncode == 2 and "no such event store" in missing.stderr
    src = tmp_path / "a.db"
    with EventStore(src) as store:
        store.create_mission(created("m1"))
    unknown = _mars("store", "copy", str(src), str(tmp_path / "b.db"), "--mission", "zz")
    assert unknown.returncode == 2 and "no mission 'zz'" in unknown.stderr
    same = _mars("store", "copy", str(src), str(src))
    assert same.returncode == 2 and "same store" in same.stderr
