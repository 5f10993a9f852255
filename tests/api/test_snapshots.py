"""A restart from the newest snapshot is bit-identical to replaying the whole log, and plays on identically."""

from __future__ import annotations

import dataclasses
import hashlib
import sqlite3
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import anyio
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from api.service import MissionRuntime, MissionService
from mission import EventStore, MissionConfig, Reading, Scenario
from mission.scenario import STUDY_GRID


def _same(a: Any, b: Any, where: str = "") -> None:
    """Deep, exact equality (arrays bit for bit, floats by value, dataclasses field by field)."""
    assert type(a) is type(b), f"{where}: {type(a).__name__} vs {type(b).__name__}"
    if isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b, equal_nan=True), where
    elif dataclasses.is_dataclass(a) and not isinstance(a, type):
        for f in dataclasses.fields(a):
            _same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, dict):
        assert list(a) == list(b), f"{where}: keys {list(a)} vs {list(b)}"
        for k in a:
            _same(a[k], b[k], f"{where}[{k!r}]")
    elif isinstance(a, (list, tuple)) or type(a).__name__ == "deque":
        assert len(a) == len(b), f"{where}: length {len(a)} vs {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{where}[{i}]")
    elif hasattr(a, "__dict__") and not isinstance(a, type):
        _same(vars(a), vars(b), where)
    elif hasattr(a, "__slots__"):
        for name in a.__slots__:
            _same(getattr(a, name), getattr(b, name), f"{where}.{name}")
    else:
        assert a == b, f"{where}: {a!r} vs {b!r}"


def _runtime_same(a: MissionRuntime, b: MissionRuntime) -> None:
    for name in ("state", "plan", "memory", "pending", "turns_flown", "alerts", "last_event_seq"):
        _same(getattr(a, name), getattr(b, name), name)
    assert a.guidance_view() == b.guidance_view() and a.pmf_view() == b.pmf_view()
    assert a.mission_view() == b.mission_view()


def _config(seed: int) -> MissionConfig:
    rng = np.random.default_rng(seed)
    cells = {(int(rng.integers(STUDY_GRID.rows)), int(rng.integers(STUDY_GRID.cols))) for _ in range(3)}
    return MissionConfig.for_scenario("snap", Scenario(grid=STUDY_GRID, targets=tuple(sorted(cells))))


def _moves(runtime: MissionRuntime, rng: np.random.Generator) -> str:
    """The recommended action most of the time, else a random step that stays on the grid."""
    rec = runtime.recommended()
    if rec is not None and rng.random() < 0.7:
        return rec
    r, c = runtime.state.person or (0, 0)
    options = [d for d, (dr, dc) in (("N", (-1, 0)), ("S", (1, 0)), ("E", (0, 1)), ("W", (0, -1)))
               if 0 <= r + dr < STUDY_GRID.rows and 0 <= c + dc < STUDY_GRID.cols]
    return str(rng.choice(options))


async def _play(runtime: MissionRuntime, rng: np.random.Generator, turns: int) -> None:
    for _ in range(turns):
        if runtime.state.ended:
            return
        action = _moves(runtime, rng)
        if action == "act" and runtime.state.belief.resolved[runtime.state.person]:
            action = "N" if runtime.state.person[0] > 0 else "S"
        await runtime.person_action(action)
        if rng.random() < 0.2 and not runtime.state.ended:  # a field reading now and then: a lone input's plan
            r, c = int(rng.integers(STUDY_GRID.rows)), int(rng.integers(STUDY_GRID.cols))
            await runtime.submit([Reading(1.0e9 + rng.random(), r, c, bool(rng.random() < 0.5), source="http")])


async def _restarted(db: Path, *, snapshot_every: int) -> tuple[EventStore, MissionService]:
    store = EventStore(db)
    service = MissionService(store, snapshot_every=snapshot_every)
    await service.start()
    return store, service


def _snapshot_seqs(db: Path) -> Iterable[int]:
    with sqlite3.connect(db) as raw:
        return [int(r[0]) for r in raw.execute("SELECT seq FROM snapshots ORDER BY seq")]


@pytest.mark.timeout(600)  # a safety bound only: each example plays and replays missions several times
@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 10_000), every=st.integers(5, 40), turns=st.integers(3, 18))
def test_a_restart_from_a_snapshot_equals_a_full_replay(tmp_path_factory: Any, seed: int, every: int,
                                                         turns: int) -> None:
    db = tmp_path_factory.mktemp("snap") / "mars.db"

    async def main() -> None:
        rng = np.random.default_rng(seed)
        with EventStore(db) as store:
            service = MissionService(store, snapshot_every=every)
            runtime = await service.create(_config(seed))
            await _play(runtime, rng, turns)
            live_last = runtime.last_event_seq
        store, from_snapshot = await _restarted(db, snapshot_every=every)
        snaps = list(store.snapshots("snap"))
        store.close()
        store2, full = await _restarted(db, snapshot_every=0)
        try:
            a, b = from_snapshot.get("snap"), full.get("snap")
            assert a.last_event_seq == live_last
            if live_last > every + 1:
                assert snaps, "a log longer than the interval has a snapshot"
            if snaps:
                assert a.snapshot_seq == snaps[0].seq  # it did start from the newest snapshot
            _runtime_same(a, b)
            # and both play on identically (same inputs, same plans, same noise)
            store2.close()
            store3, again = await _restarted(db, snapshot_every=every)
            try:
                await _play(again.get("snap"), np.random.default_rng(seed + 1), 3)
                after_snapshot_path = again.get("snap")
                last = after_snapshot_path.last_event_seq
            finally:
                store3.close()
            store4, replayed = await _restarted(db, snapshot_every=0)
            try:
                assert replayed.get("snap").last_event_seq == last
                _runtime_same(after_snapshot_path, replayed.get("snap"))
            finally:
                store4.close()
        finally:
            store2.close()

    anyio.run(main)


def test_a_snapshot_that_does_not_load_falls_back_to_the_log(tmp_path: Path) -> None:
    db = tmp_path / "mars.db"

    async def main() -> None:
        with EventStore(db) as store:
            runtime = await MissionService(store, snapshot_every=10).create(_config(3))
            await _play(runtime, np.random.default_rng(3), 12)
        assert _snapshot_seqs(db), "snapshots were taken"
        payload = b"not a pickle"
        with sqlite3.connect(db) as raw:  # intact checksum, current format, but a payload that does not load
            raw.execute("UPDATE snapshots SET payload=?, sha256=?", (payload, hashlib.sha256(payload).hexdigest()))
        store, service = await _restarted(db, snapshot_every=10)
        store.close()
        store2, full = await _restarted(db, snapshot_every=0)
        store2.close()
        _runtime_same(service.get("snap"), full.get("snap"))

    anyio.run(main)
