"""The contract every event store keeps (see :mod:`mission.storage`), as tests a backend's test module inherits.

A backend's tests subclass :class:`StoreContract` and provide ``open_store(location)`` (a new handle on the store
at ``location``) and a ``location`` fixture; ``tests/mission/test_store_sqlite.py`` does it for SQLite.
"""

from __future__ import annotations

import math
from typing import Any

import pytest

from mission import (
    STUDY_GRID,
    MissionConfig,
    MissionCreated,
    Reading,
    Scenario,
    Snapshot,
    Store,
    StoreBusyError,
    StoreError,
)
from mission.errors import EventError


def created(mission_id: str = "m1") -> MissionCreated:
    return MissionCreated(100.0, MissionConfig.for_scenario(mission_id, Scenario(grid=STUDY_GRID, targets=((1, 1),))))


class StoreContract:
    """Tests of :class:`mission.Store`; a subclass defines :meth:`open_store` and the ``location`` fixture."""

    def open_store(self, location: Any) -> Store:
        raise NotImplementedError

    def test_is_a_store(self, location: Any) -> None:
        store = self.open_store(location)
        try:
            assert isinstance(store, Store)
            assert store.health() is None
        finally:
            store.close()

    def test_seqs_start_at_one_without_gaps_and_a_batch_is_all_or_none(self, location: Any) -> None:
        store = self.open_store(location)
        try:
            assert store.create_mission(created()) == 1
            assert store.append_many("m1", [Reading(101.0, 0, 0, True), Reading(102.0, 0, 1, False)]) == [2, 3]
            with pytest.raises(EventError):  # the second event cannot be stored: neither is
                store.append_many("m1", [Reading(103.0, 0, 2, True), Reading(104.0, 0, 3, True,
                                                                              confidence=math.nan)])
            assert store.append("m1", Reading(105.0, 1, 0, True)) == 4
            assert [seq for seq, _ in store.events("m1")] == [1, 2, 3, 4]
            assert store.last_seq("m1") == 4
            with pytest.raises(StoreError, match="already exists"):
                store.create_mission(created())
        finally:
            store.close()

    def test_snapshots_newest_first_and_only_the_newest_kept(self, location: Any) -> None:
        store = self.open_store(location)
        try:
            store.create_mission(created())
            assert list(store.snapshots("m1")) == []
            for seq in (1, 5, 9):
                store.save_snapshot(Snapshot("m1", seq, "test-1", f"state at {seq}".encode()), keep=2)
            assert [(s.seq, s.payload) for s in store.snapshots("m1")] == [(9, b"state at 9"), (5, b"state at 5")]
        finally:
            store.close()

    def test_one_writer_per_store(self, location: Any) -> None:
        first = self.open_store(location)
        try:
            first.create_mission(created())
            with pytest.raises(StoreBusyError, match="another process"):
                self.open_store(location)
        finally:
            first.close()
        again = self.open_store(location)  # once the first is closed, a writer opens again
        try:
            assert again.missions() == ["m1"]
        finally:
            again.close()
