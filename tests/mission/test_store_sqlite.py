"""The SQLite store keeps the store contract, and its own file rules (a damaged snapshot is skipped)."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest

from mission import EventStore, Snapshot, Store, StoreError
from tests.mission.store_contract import StoreContract, created


class TestSqliteStore(StoreContract):
    @pytest.fixture
    def location(self, tmp_path: Path) -> Path:
        return tmp_path / "contract.db"

    def open_store(self, location: Path) -> Store:
        return EventStore(location)


def test_a_damaged_snapshot_is_skipped_for_the_one_before(tmp_path: Path) -> None:
    db = tmp_path / "s.db"
    with EventStore(db) as store:
        store.create_mission(created())
        store.save_snapshot(Snapshot("m1", 1, "f", b"older"))
        store.save_snapshot(Snapshot("m1", 2, "f", b"newer"))
    with sqlite3.connect(db) as raw:
        raw.execute("UPDATE snapshots SET payload=? WHERE seq=2", (b"newer, but flipped bits",))
    with EventStore(db) as store:
        assert [s.payload for s in store.snapshots("m1")] == [b"older"]


def test_a_reader_opens_beside_the_writer_and_cannot_write(tmp_path: Path) -> None:
    db = tmp_path / "r.db"
    with EventStore(db) as writer:
        writer.create_mission(created())
        with EventStore(db, writer=False) as reader:
            assert reader.missions() == ["m1"]
            with pytest.raises(StoreError, match="reading only"):
                reader.create_mission(created("m2"))
