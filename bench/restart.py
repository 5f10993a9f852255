"""Restart time of a mission service: rebuilding a long mission from its newest snapshot, against a full replay.

One simulated study mission (turns pacing, the person stepping as guided, never ending) is played through the real
:class:`api.service.MissionService` into a SQLite store, snapshotting as in service. At each checkpoint (1k, 10k,
100k events by default) the service is stopped and restarted twice on the same file: from the newest snapshot, and
with snapshots off (the whole log replayed, planning again wherever the log planned).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path
from typing import Any

import anyio
import numpy as np

from api.service import SNAPSHOT_EVERY, MissionRuntime, MissionService
from mission import DIRECTIONS, EventStore, MissionConfig, Scenario
from mission.scenario import STUDY_GRID

MID = "long"
GOAL_S = 2.0


def _counts(text: str) -> list[int]:
    try:
        values = sorted({int(x) for x in text.split(",") if x.strip()})
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated event counts, got {text!r}") from None
    if not values or values[0] < 10:
        raise argparse.ArgumentTypeError(f"event counts must be at least 10, got {text!r}")
    return values


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--events", type=_counts, default=[1_000, 10_000, 100_000],
                        help="checkpoints, in events (default 1000,10000,100000)")
    parser.add_argument("--every", type=int, default=SNAPSHOT_EVERY,
                        help=f"events between snapshots (default {SNAPSHOT_EVERY}, as mars serve)")


def _step(runtime: MissionRuntime, rng: np.random.Generator) -> str:
    """The recommended step, else a random one that stays on the grid (the person never acts: no end)."""
    rec = runtime.recommended()
    if rec in DIRECTIONS and rng.random() < 0.8:
        return str(rec)
    r, c = runtime.state.person or (0, 0)
    ok = [d for d, (dr, dc) in DIRECTIONS.items() if 0 <= r + dr < STUDY_GRID.rows and 0 <= c + dc < STUDY_GRID.cols]
    return str(rng.choice(ok))


async def _grow(db: Path, until: int, every: int, rng: np.random.Generator) -> None:
    with EventStore(db) as store:
        service = MissionService(store, snapshot_every=every)
        if MID in store.missions():
            await service.start()
            runtime = service.get(MID)
        else:
            scenario = Scenario(grid=STUDY_GRID, targets=((1, 6), (3, 2), (4, 7)))
            runtime = await service.create(MissionConfig.for_scenario(MID, scenario, targets_known=False))
        while runtime.last_event_seq < until:
            await runtime.person_action(_step(runtime, rng))
        await service.stop()


async def _restart(db: Path, every: int) -> tuple[float, int]:
    t0 = time.perf_counter()
    with EventStore(db) as store:
        service = MissionService(store, snapshot_every=every)
        await service.start()
        elapsed = time.perf_counter() - t0
        runtime = service.get(MID)
        return elapsed, runtime.last_event_seq - runtime.snapshot_seq


def run(args: argparse.Namespace) -> dict[str, Any]:
    checkpoints = [300, 1_500] if args.quick else args.events
    rng = np.random.default_rng(7)
    rows: list[dict[str, Any]] = []
    extra: dict[str, Any] = {"snapshot_every": args.every}
    with tempfile.TemporaryDirectory(prefix="mars-bench-restart-") as tmp:
        db = Path(tmp) / "restart.db"
        for n in checkpoints:
            t0 = time.perf_counter()
            anyio.run(_grow, db, n, args.every, rng)
            extra[f"build_{n}_s"] = time.perf_counter() - t0
            snap_s, tail = anyio.run(_restart, db, args.every)
            full_s, _ = anyio.run(_restart, db, 0)
            with EventStore(db, writer=False) as store:
                events = store.last_seq(MID)
            extra[f"events_at_{n}"] = events
            extra[f"replayed_after_snapshot_{n}"] = tail
            big = n >= 100_000
            rows.append({"figure": f"restart with {events} events in the log (from the newest snapshot)",
                         "value": snap_s, "unit": "s", "baseline": "full replay, same store",
                         "baseline_value": full_s, "ratio": snap_s / full_s,
                         "goal": f"<= {GOAL_S:g} s" if big else None, "met": snap_s <= GOAL_S if big else None})
    return {
        "name": "restart",
        "rows": rows,
        "extra": extra,
        "notes": f"one simulated study mission (5x9 grid, one drone, turns pacing), snapshots every {args.every} "
                 "events; a restart opens the store and rebuilds the mission (its PMF, plan and planner memory).",
    }
