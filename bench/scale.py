"""Beyond one machine: ``mars eval`` episodes per second on 1, 2 and 3 worker processes and through a running Dask
``LocalCluster`` (the same episodes, the same run), and the event store's append and replay rates on SQLite and
PostgreSQL side by side (a throwaway PostgreSQL cluster on a free loopback port, as the tests make), and on that
cluster two ``mars serve`` of a command post: how soon a headset on one server gets the guidance of an action the
other acknowledged (:mod:`bench._follow`).

The eval figures time whole ``mars eval`` commands (start-up, the local cluster's start, the episodes, the JSON),
which is what a user waits for; every configuration plays the same episodes and must return the same results.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from bench._follow import follow_rows
from bench._pgcluster import PgCluster, PostgresUnavailable
from mission import MissionConfig, MissionCreated, Reading, Scenario, Store, open_store, replay
from mission.scenario import STUDY_GRID

ROOT = Path(__file__).resolve().parents[1]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--episodes", type=int, default=40, help="episodes per eval configuration (default 40)")
    parser.add_argument("--events", type=int, default=5000, help="events appended and replayed per store")
    parser.add_argument("--follow-actions", type=int, default=200,
                        help="actions on server A timed to a headset on server B (default 200)")


def _eval(episodes: int, extra: list[str], out: Path) -> tuple[float, list[dict[str, Any]]]:
    args = [sys.executable, "-m", "mars", "eval", "--episodes", str(episodes), "--drone-planner", "mars",
            "--human", "compliant", "--no-progress", "--json", str(out), *extra]
    t0 = time.perf_counter()
    done = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=3600, check=False)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise RuntimeError(f"mars eval {' '.join(extra)} failed: {done.stderr.strip()[-500:]}")
    return wall, json.loads(out.read_text())["results"]


def _eval_rows(episodes: int, tmp: Path) -> list[dict[str, Any]]:
    from distributed import LocalCluster

    rows: list[dict[str, Any]] = []
    one_s, expected = _eval(episodes, ["--workers", "1"], tmp / "w1.json")
    base = episodes / one_s
    rows.append({"figure": f"mars eval, {episodes} study episodes, 1 worker (in process)", "value": base,
                 "unit": "episodes/s", "baseline": None, "baseline_value": None, "ratio": None, "goal": None,
                 "met": None})
    runs: list[tuple[str, list[str]]] = [(f"{n} local worker processes", ["--workers", str(n)]) for n in (2, 3)]
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address="127.0.0.1:0", worker_dashboard_address="127.0.0.1:0",  # type: ignore[no-untyped-call]
                      host="127.0.0.1", silence_logs=logging.ERROR) as cluster:
        runs.append(("a running Dask LocalCluster (2 workers), --scheduler", ["--scheduler",
                                                                               cluster.scheduler_address]))
        for label, extra in runs:
            wall, results = _eval(episodes, extra, tmp / "wn.json")
            if results != expected:
                raise RuntimeError(f"mars eval on {label} gave other results than on 1 worker")
            rate = episodes / wall
            rows.append({"figure": f"mars eval, same episodes, {label}", "value": rate, "unit": "episodes/s",
                         "baseline": "1 worker, same run", "baseline_value": base, "ratio": rate / base,
                         "goal": None, "met": None})
    return rows


def _store_rates(store: Store, events: int) -> tuple[float, float]:
    """(appended events/s in batches of 10, as the service writes a turn; replayed events/s)."""
    scenario = Scenario.random(STUDY_GRID, 4, 1)
    store.create_mission(MissionCreated(0.0, MissionConfig.for_scenario("bench", scenario)))
    batch = [Reading(1.0 + i, i % 5, i % 9, bool(i % 3 == 0), source="mavlink", system_id=1, seq=i)
             for i in range(events)]
    t0 = time.perf_counter()
    for start in range(0, events, 10):
        store.append_many("bench", batch[start:start + 10])
    append_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    state = replay(store.load("bench"))
    replay_s = time.perf_counter() - t0
    assert state.readings == events
    return events / append_s, (events + 1) / replay_s


def _store_rows(events: int, tmp: Path, follow_actions: int) -> list[dict[str, Any]]:
    sqlite = open_store(str(tmp / "bench.db"))
    with contextlib.closing(sqlite):
        sq_append, sq_replay = _store_rates(sqlite, events)
    rows = []
    try:
        with PgCluster() as pg:
            store = open_store(pg.create_database("bench"))
            with contextlib.closing(store):
                pg_append, pg_replay = _store_rates(store, events)
            follow = follow_rows(pg, follow_actions)
    except PostgresUnavailable as exc:
        raise RuntimeError(f"PostgreSQL: {exc}") from None
    for what, pg_value, sq_value in (("appended (durable, batches of 10 events)", pg_append, sq_append),
                                     ("replayed (load + fold)", pg_replay, sq_replay)):
        rows.append({"figure": f"store: events/s {what}, {events} events, SQLite (WAL, synchronous=FULL)",
                     "value": sq_value, "unit": "events/s", "baseline": None, "baseline_value": None,
                     "ratio": None, "goal": None, "met": None})
        rows.append({"figure": f"store: events/s {what}, {events} events, PostgreSQL 15 on loopback",
                     "value": pg_value, "unit": "events/s", "baseline": "SQLite, same run",
                     "baseline_value": sq_value, "ratio": pg_value / sq_value, "goal": None, "met": None})
    return rows + follow


def run(args: argparse.Namespace) -> dict[str, Any]:
    episodes = 6 if args.quick else args.episodes
    events = 200 if args.quick else args.events
    follow_actions = 20 if args.quick else args.follow_actions
    with tempfile.TemporaryDirectory(prefix="mars-bench-scale-") as name:
        tmp = Path(name)
        rows = _store_rows(events, tmp, follow_actions) + _eval_rows(episodes, tmp)
    return {
        "name": "scale",
        "rows": rows,
        "notes": "eval: whole `mars eval` commands on the study game (9x5, 4 targets, compliant person, mars "
                 "planner), the same episodes in every configuration (checked equal); a local cluster's start-up "
                 "is in its time. Store: one mission, readings appended 10 per transaction, then loaded and "
                 "folded; PostgreSQL is a throwaway cluster on 127.0.0.1 with fsync on. Command post: two mars serve on "
                 "that cluster, a simulated study mission of A, the person stepping E/W on A, one WebSocket "
                 "headset on B.",
    }
