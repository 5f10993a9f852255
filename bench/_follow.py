"""Two ``mars serve`` on one PostgreSQL (``mars bench scale``'s command-post rows): how long after server A
acknowledged a person's action a headset connected to server B holds the new guidance (A's commit sends a NOTIFY
hint, B's follower reads the events from the table, replays them, re-planning where the log planned, and
broadcasts on its stream).

Each sample: A's ``POST .../actions`` returns (the events are durable), then B's WebSocket client waits for the
first guidance message folded from that action. The baseline is the same action's own round trip on A.
"""

from __future__ import annotations

import json
import secrets
import statistics
import time
from typing import Any

import httpx
from websockets.sync.client import connect

from api.runtime_views import SEQ_PER_EVENT
from bench._pgcluster import PgCluster
from bench.api import _pct, _Server


def follow_rows(pg: PgCluster, actions: int) -> list[dict[str, Any]]:
    url = pg.create_database("follow")
    operator, viewer = secrets.token_urlsafe(12), secrets.token_urlsafe(12)
    a = _Server(url, operator, viewer, "--server-id", "bench-a")
    b = _Server(url, operator, viewer, "--server-id", "bench-b")
    try:
        auth = {"Authorization": f"Bearer {operator}"}
        with httpx.Client(base_url=a.url, headers=auth, timeout=30) as on_a, \
                httpx.Client(base_url=b.url, headers=auth, timeout=30) as on_b:
            r = on_a.post("/api/v1/missions", json={"mission_id": "watched", "simulation": {"seed": 3}})
            r.raise_for_status()
            deadline = time.monotonic() + 60
            while on_b.get("/api/v1/missions/watched").status_code != 200:  # B learns of it from the hint
                if time.monotonic() > deadline:
                    raise RuntimeError("server B never listed server A's mission")
                time.sleep(0.02)
            ack_ms, follow_ms = _samples(on_a, f"{b.url.replace('http', 'ws')}/api/v1/missions/watched/stream?"
                                               f"token={viewer}", actions)
    finally:
        a.stop()
        b.stop()
    p50, base = statistics.median(follow_ms), statistics.median(ack_ms)
    n = len(follow_ms)
    return [
        {"figure": f"command post: A acknowledges an action -> guidance on a headset of server B, p50 ({n} actions)",
         "value": p50, "unit": "ms", "baseline": "the action's POST round trip on A, p50", "baseline_value": base,
         "ratio": p50 / base if base else None, "goal": None, "met": None},
        {"figure": f"command post: A acknowledges an action -> guidance on a headset of server B, p90 ({n} actions)",
         "value": _pct(follow_ms, 0.9), "unit": "ms", "baseline": None, "baseline_value": None, "ratio": None,
         "goal": None, "met": None},
    ]


def _samples(on_a: httpx.Client, ws_url: str, actions: int) -> tuple[list[float], list[float]]:
    """(A's action round trips, ack -> B's guidance), in ms. The person steps E and W (never ending the round)."""
    ack_ms: list[float] = []
    follow_ms: list[float] = []
    with connect(ws_url) as ws:
        ws.recv(timeout=30)  # the snapshot
        step = 0
        while len(follow_ms) < actions:
            step += 1
            t0 = time.perf_counter()
            r = on_a.post("/api/v1/missions/watched/actions", json={"action": "EW"[step % 2]})
            acked = time.perf_counter()
            if r.status_code == 422:  # a wall: the other way
                continue
            r.raise_for_status()
            last = int(r.json()["last_seq"])
            while True:
                msg = json.loads(ws.recv(timeout=30))
                # a stream seq is SEQ_PER_EVENT x the store seq folded, plus a counter: this one folded the action
                if msg.get("type") == "guidance" and msg["seq"] > last * SEQ_PER_EVENT:
                    break
            follow_ms.append((time.perf_counter() - acked) * 1e3)
            ack_ms.append((acked - t0) * 1e3)
    return ack_ms, follow_ms
