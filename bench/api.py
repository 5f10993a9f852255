"""Guidance service under load: 200 WebSocket clients on one mission served by a `mars serve` subprocess.

Figures: the latency from a detection POST until *every* client holds the new guidance (p50, p99), the person's
actions per second through POST, and the server's resident memory with the clients connected. Baselines, measured
in the same run on the same server: the same POST with no client connected (its HTTP round trip, which already
includes storing the event and re-planning), actions per second with no client, and the server's memory before
the clients connect.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import re
import secrets
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx
import psutil
from websockets.asyncio.client import ClientConnection, connect

_SEQ = re.compile(rb'^\{"type":"(\w+)","seq":(\d+)')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--clients", type=int, default=200, help="WebSocket clients on the mission (default 200)")
    parser.add_argument("--detections", type=int, default=100, help="timed detection POSTs (default 100)")
    parser.add_argument("--actions", type=int, default=200, help="timed action POSTs per phase (default 200)")


def _pct(values: list[float], q: float) -> float:
    ordered = sorted(values)
    if not ordered:
        return float("nan")
    k = min(len(ordered) - 1, max(0, round(q * (len(ordered) - 1))))
    return ordered[k]


class _Server:
    """`mars serve` on an ephemeral port, in its own process (so its memory can be measured alone)."""

    def __init__(self, db: Path, operator: str, viewer: str) -> None:
        env = {**os.environ, "MARS_OPERATOR_TOKEN": operator, "MARS_VIEWER_TOKEN": viewer}
        root = Path(__file__).resolve().parents[1]
        self.proc = subprocess.Popen([sys.executable, "-m", "mars", "serve", "--port", "0", "--db", str(db)],
                                     cwd=root, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        assert self.proc.stderr is not None
        deadline = time.monotonic() + 60
        self.url = ""
        while time.monotonic() < deadline and not self.url:
            line = self.proc.stderr.readline()
            if not line and self.proc.poll() is not None:
                raise RuntimeError("mars serve exited during start-up")
            m = re.search(r"listening on (http://\S+)", line)
            if m:
                self.url = m.group(1)
        if not self.url:
            raise RuntimeError("mars serve did not start")
        self.ps = psutil.Process(self.proc.pid)

    def rss_mb(self) -> float:
        return float(self.ps.memory_info().rss) / 1e6

    def stop(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=15)
        if self.proc.stderr is not None:
            self.proc.stderr.close()


class _Watcher:
    """One client: remembers when each guidance message arrived (parsing only the message's head)."""

    def __init__(self) -> None:
        self.guidance: list[tuple[int, float]] = []
        self.event = asyncio.Event()

    async def run(self, ws: ClientConnection) -> None:
        async for raw in ws:
            data = raw.encode() if isinstance(raw, str) else raw
            m = _SEQ.match(data)
            if m and m.group(1) == b"guidance":
                self.guidance.append((int(m.group(2)), time.perf_counter()))
                self.event.set()

    def first_after(self, seq: int) -> float | None:
        """Arrival time of the first guidance numbered above ``seq`` (None: not here yet)."""
        found = None
        for s, t in reversed(self.guidance):
            if s <= seq:
                break
            found = t
        return found


async def _wait_all(watchers: list[_Watcher], seq: int, timeout_s: float) -> list[float] | None:
    deadline = time.perf_counter() + timeout_s
    while True:
        times = [w.first_after(seq) for w in watchers]
        if all(t is not None for t in times):
            return [t for t in times if t is not None]
        if time.perf_counter() > deadline:
            return None
        await asyncio.sleep(0.0005)


async def _measure(args: argparse.Namespace, server: _Server, operator: str, viewer: str) -> dict[str, Any]:
    n_clients = args.clients
    n_det = 10 if args.quick else args.detections
    n_act = 30 if args.quick else args.actions
    out: dict[str, Any] = {}
    headers = {"Authorization": f"Bearer {operator}"}
    async with httpx.AsyncClient(base_url=server.url, headers=headers, timeout=30) as http:
        # field missions (no simulation): a detection or a move is stored, re-planned and broadcast
        for mid in ("bench-alone", "bench-crowd"):
            r = await http.post("/api/v1/missions", json={"mission_id": mid, "name": "bench", "condition": "combined"})
            r.raise_for_status()

        async def detections(mid: str, count: int) -> list[tuple[float, int]]:
            done = []
            for i in range(count):
                t0 = time.perf_counter()
                r = await http.post(f"/api/v1/missions/{mid}/detections",
                                    json={"row": i % 5, "col": (2 * i) % 9, "present": i % 4 == 0})
                r.raise_for_status()
                done.append((t0, int(r.json()["last_seq"])))
                await asyncio.sleep(0.002)
            return done

        async def actions(mid: str, count: int) -> float:
            t0 = time.perf_counter()
            for i in range(count):
                (await http.post(f"/api/v1/missions/{mid}/actions", json={"action": "E" if i % 2 == 0 else "W"})).raise_for_status()
            return count / (time.perf_counter() - t0)

        # baselines: no client connected
        await detections("bench-alone", 5)  # warm-up
        rtts = []
        for i in range(n_det):
            t0 = time.perf_counter()
            (await http.post("/api/v1/missions/bench-alone/detections",
                             json={"row": i % 5, "col": i % 9, "present": i % 3 == 0})).raise_for_status()
            rtts.append((time.perf_counter() - t0) * 1e3)
        out["rtt_ms"] = rtts
        out["aps_alone"] = await actions("bench-alone", n_act)
        out["rss_idle_mb"] = server.rss_mb()

        # the crowd
        url = server.url.replace("http://", "ws://") + f"/api/v1/missions/bench-crowd/stream?token={viewer}"
        watchers = [_Watcher() for _ in range(n_clients)]
        conns: list[ClientConnection] = []
        t_conn = time.perf_counter()
        for i in range(0, n_clients, 50):
            conns += await asyncio.gather(*(connect(url, max_size=None, ping_interval=None) for _ in range(min(50, n_clients - i))))
        out["connect_s"] = time.perf_counter() - t_conn
        tasks = [asyncio.create_task(w.run(ws)) for w, ws in zip(watchers, conns)]
        try:
            await asyncio.sleep(0.5)
            await detections("bench-crowd", 3)  # warm-up
            await asyncio.sleep(0.2)
            all_ms, each_ms, missed = [], [], 0
            for i in range(n_det):
                t0 = time.perf_counter()
                r = await http.post("/api/v1/missions/bench-crowd/detections",
                                    json={"row": i % 5, "col": (2 * i) % 9, "present": i % 4 == 0})
                r.raise_for_status()
                seq = int(r.json()["last_seq"]) * 1000
                times = await _wait_all(watchers, seq, 10.0)
                if times is None:
                    missed += 1
                    continue
                each_ms += [(t - t0) * 1e3 for t in times]
                all_ms.append((max(times) - t0) * 1e3)
                await asyncio.sleep(0.01)
            out["all_ms"], out["each_ms"], out["missed"] = all_ms, each_ms, missed
            out["rss_crowd_mb"] = server.rss_mb()
            out["aps_crowd"] = await actions("bench-crowd", n_act)
            out["rss_after_mb"] = server.rss_mb()
        finally:
            for ws in conns:
                await ws.close()
            for t in tasks:
                t.cancel()
            await asyncio.gather(*tasks, return_exceptions=True)
    return out


def run(args: argparse.Namespace) -> dict[str, Any]:
    operator, viewer = secrets.token_urlsafe(12), secrets.token_urlsafe(12)
    with tempfile.TemporaryDirectory() as tmp:
        server = _Server(Path(tmp) / "bench.db", operator, viewer)
        try:
            m = asyncio.run(_measure(args, server, operator, viewer))
        finally:
            server.stop()
    n = args.clients
    rtt50, rtt99 = statistics.median(m["rtt_ms"]), _pct(m["rtt_ms"], 0.99)
    p50, p99 = statistics.median(m["all_ms"]) if m["all_ms"] else float("nan"), _pct(m["all_ms"], 0.99)
    base = "same POST, 0 clients (HTTP round trip: store + re-plan)"
    rows = [
        {"figure": f"detection POST -> new guidance at all {n} clients, p50", "value": p50, "unit": "ms",
         "baseline": base + ", p50", "baseline_value": rtt50, "ratio": p50 / rtt50 if rtt50 else None,
         "goal": None, "met": None},
        {"figure": f"detection POST -> new guidance at all {n} clients, p99", "value": p99, "unit": "ms",
         "baseline": base + ", p99", "baseline_value": rtt99, "ratio": p99 / rtt99 if rtt99 else None,
         "goal": "<= 50 ms", "met": bool(p99 <= 50.0 and m["missed"] == 0)},
        {"figure": f"person actions through POST, {n} clients watching", "value": m["aps_crowd"], "unit": "actions/s",
         "baseline": "same, 0 clients", "baseline_value": m["aps_alone"],
         "ratio": m["aps_crowd"] / m["aps_alone"], "goal": None, "met": None},
        {"figure": f"server resident memory, {n} clients", "value": m["rss_crowd_mb"], "unit": "MB",
         "baseline": "same server before the clients connected", "baseline_value": m["rss_idle_mb"],
         "ratio": m["rss_crowd_mb"] / m["rss_idle_mb"], "goal": "< 300 MB", "met": bool(m["rss_crowd_mb"] < 300)},
    ]
    extra = {
        "clients": n,
        "detections_timed": len(m["all_ms"]),
        "detections_missed": m["missed"],
        "per_client_latency_ms_p50": statistics.median(m["each_ms"]) if m["each_ms"] else None,
        "per_client_latency_ms_p99": _pct(m["each_ms"], 0.99),
        "all_clients_latency_ms_max": max(m["all_ms"]) if m["all_ms"] else None,
        "connect_all_s": m["connect_s"],
        "rss_after_actions_mb": m["rss_after_mb"],
        "mission": "field mission, study grid 9x5, 1 drone, combined condition (guidance + pmf + vehicle + mission per POST)",
    }
    return {"name": "api", "rows": rows, "extra": extra}
