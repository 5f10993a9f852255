"""Guidance service under load: 200 WebSocket clients on one mission served by a `mars serve` subprocess.

Figures: the latency from a detection POST until *every* client holds the new guidance (p50, p99), the person's
actions per second through POST, and the server's resident memory with the clients connected. Baselines, measured
in the same run on the same server: the same POST with no client connected (its HTTP round trip, which already
includes storing the event and re-planning), actions per second with no client, and the server's memory before
the clients connect. Both phases post the same detections (the same cells and outcomes, in the same order) to the
same kind of mission (a field mission on the study grid). A p99 is reported only from at least 1000 samples.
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
from websockets.client import ClientProtocol
from websockets.frames import Frame, Opcode
from websockets.uri import parse_uri

from bench.report import MIN_P99_SAMPLES

_SEQ = re.compile(rb'^\{"type":"(\w+)","seq":(\d+)')


def detection(i: int) -> dict[str, Any]:
    """The ``i``-th detection posted, with or without clients: the same cells and outcomes in both phases."""
    return {"row": i % 5, "col": (2 * i) % 9, "present": i % 4 == 0}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--clients", type=int, default=200, help="WebSocket clients on the mission (default 200)")
    parser.add_argument("--detections", type=int, default=MIN_P99_SAMPLES,
                        help=f"timed detection POSTs per phase (default {MIN_P99_SAMPLES}: a p99 needs that many)")
    parser.add_argument("--actions", type=int, default=200, help="timed action POSTs per phase (default 200)")


WARMUP = 3  # detections posted before the timed ones, in each phase


def _pct(values: list[float], q: float) -> float:
    ordered = sorted(values)
    if not ordered:
        return float("nan")
    k = min(len(ordered) - 1, max(0, round(q * (len(ordered) - 1))))
    return ordered[k]


class _Server:
    """`mars serve` on an ephemeral port, in its own process (so its memory can be measured alone)."""

    def __init__(self, db: Path | str, operator: str, viewer: str, *options: str) -> None:
        env = {**os.environ, "MARS_OPERATOR_TOKEN": operator, "MARS_VIEWER_TOKEN": viewer}
        root = Path(__file__).resolve().parents[1]
        self.proc = subprocess.Popen([sys.executable, "-m", "mars", "serve", "--port", "0", "--db", str(db), *options],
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


class _Round:
    """One detection: every client notes when the first guidance numbered above ``seq`` reached it."""

    def __init__(self, seq: int, clients: int) -> None:
        self.seq = seq
        self.arrivals: dict[int, tuple[int, float]] = {}  # client -> (seq, perf_counter time)
        self.clients = clients
        self.done = asyncio.Event()

    def arrived(self, client: int, seq: int, t: float) -> None:
        if seq > self.seq and client not in self.arrivals:
            self.arrivals[client] = (seq, t)
            if len(self.arrivals) == self.clients:
                self.done.set()

    def times(self) -> list[float]:
        return [t for _, t in self.arrivals.values()]


class _Client(asyncio.Protocol):
    """A light WebSocket client (websockets' sans-I/O protocol on a plain asyncio transport): it reads each
    message's head only, so that on a small machine the clients' own CPU distorts the latency as little as
    possible."""

    def __init__(self, index: int, url: str, bench: _Bench) -> None:
        self.index = index
        self.bench = bench
        self.proto = ClientProtocol(parse_uri(url), max_size=None)
        self.transport: asyncio.Transport | None = None
        self.open = asyncio.get_running_loop().create_future()

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        assert isinstance(transport, asyncio.Transport)
        self.transport = transport
        self.proto.send_request(self.proto.connect())
        self._flush()

    def _flush(self) -> None:
        assert self.transport is not None
        for chunk in self.proto.data_to_send():
            if chunk:
                self.transport.write(chunk)

    def data_received(self, data: bytes) -> None:
        self.proto.receive_data(data)
        now = time.perf_counter()
        for event in self.proto.events_received():
            if isinstance(event, Frame):
                if event.opcode == Opcode.TEXT:
                    m = _SEQ.match(event.data)
                    if m and m.group(1) == b"guidance" and self.bench.round is not None:
                        self.bench.round.arrived(self.index, int(m.group(2)), now)
            elif not self.open.done():
                self.open.set_result(None)
        self._flush()  # pongs to protocol pings

    def connection_lost(self, exc: Exception | None) -> None:
        if not self.open.done():
            self.open.set_exception(exc or ConnectionError("closed during the handshake"))

    def close(self) -> None:
        if self.transport is not None:
            self.transport.close()


class _Bench:
    def __init__(self) -> None:
        self.round: _Round | None = None


async def _measure(args: argparse.Namespace, server: _Server, operator: str, viewer: str) -> dict[str, Any]:
    n_clients = args.clients
    n_det = 10 if args.quick else args.detections
    if n_det < 1:
        raise ValueError(f"--detections must be >= 1, got {n_det}")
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
                r = await http.post(f"/api/v1/missions/{mid}/detections", json=detection(i))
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
        await detections("bench-alone", WARMUP)
        rtts = []
        for i in range(WARMUP, WARMUP + n_det):
            t0 = time.perf_counter()
            (await http.post("/api/v1/missions/bench-alone/detections", json=detection(i))).raise_for_status()
            rtts.append((time.perf_counter() - t0) * 1e3)
        out["rtt_ms"] = rtts
        out["aps_alone"] = await actions("bench-alone", n_act)
        out["rss_idle_mb"] = server.rss_mb()

        # the crowd
        url = server.url.replace("http://", "ws://") + f"/api/v1/missions/bench-crowd/stream?token={viewer}"
        host, port = server.url.removeprefix("http://").rsplit(":", 1)
        bench = _Bench()
        loop = asyncio.get_running_loop()
        clients: list[_Client] = []
        t_conn = time.perf_counter()
        for i in range(n_clients):
            _, c = await loop.create_connection(lambda i=i: _Client(i, url, bench), host, int(port))  # type: ignore[misc]
            clients.append(c)
        await asyncio.gather(*(c.open for c in clients))
        out["connect_s"] = time.perf_counter() - t_conn
        try:
            await asyncio.sleep(0.5)
            await detections("bench-crowd", WARMUP)
            await asyncio.sleep(0.2)
            all_ms, each_ms, missed = [], [], 0
            for i in range(WARMUP, WARMUP + n_det):
                t0 = time.perf_counter()
                # the guidance this POST causes is numbered above every message sent so far
                bench.round = _Round(0, n_clients)
                r = await http.post("/api/v1/missions/bench-crowd/detections", json=detection(i))
                r.raise_for_status()
                seq = int(r.json()["last_seq"]) * 1000
                early = bench.round
                bench.round = _Round(seq, n_clients)
                for client, (s, t) in early.arrivals.items():  # what arrived while the POST was in flight
                    bench.round.arrived(client, s, t)
                try:
                    await asyncio.wait_for(bench.round.done.wait(), 10.0)
                except TimeoutError:
                    missed += 1
                    continue
                times = bench.round.times()
                each_ms += [(t - t0) * 1e3 for t in times]
                all_ms.append((max(times) - t0) * 1e3)
                bench.round = None
                await asyncio.sleep(0.01)
            out["all_ms"], out["each_ms"], out["missed"] = all_ms, each_ms, missed
            out["rss_crowd_mb"] = server.rss_mb()
            out["aps_crowd"] = await actions("bench-crowd", n_act)
            out["rss_after_mb"] = server.rss_mb()
        finally:
            for c in clients:
                c.close()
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
    base = "same POSTs, same kind of mission, 0 clients (HTTP round trip: store + re-plan)"
    rows = [
        {"figure": f"detection POST -> new guidance at all {n} clients, p50", "value": p50, "unit": "ms",
         "baseline": base + ", p50", "baseline_value": rtt50, "ratio": p50 / rtt50 if rtt50 else None,
         "goal": None, "met": None},
    ]
    if min(len(m["all_ms"]), len(m["rtt_ms"])) >= MIN_P99_SAMPLES:  # else a p99 is one or two samples: not shown
        rows.append(
            {"figure": f"detection POST -> new guidance at all {n} clients, p99 ({len(m['all_ms'])} samples)",
             "value": p99, "unit": "ms", "baseline": base + f", p99 ({len(m['rtt_ms'])} samples)",
             "baseline_value": rtt99, "ratio": p99 / rtt99 if rtt99 else None,
             "goal": "<= 50 ms", "met": bool(p99 <= 50.0 and m["missed"] == 0)})
    rows += [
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
        "baseline_detections_timed": len(m["rtt_ms"]),
        "detections_missed": m["missed"],
        "per_client_latency_ms_p50": statistics.median(m["each_ms"]) if m["each_ms"] else None,
        "per_client_latency_ms_p99": _pct(m["each_ms"], 0.99) if len(m["each_ms"]) >= MIN_P99_SAMPLES else None,
        "all_clients_latency_ms_max": max(m["all_ms"]) if m["all_ms"] else None,
        "connect_all_s": m["connect_s"],
        "rss_after_actions_mb": m["rss_after_mb"],
        "mission": "field mission, study grid 9x5, 1 drone, combined condition (guidance + pmf + vehicle + mission per POST)",
    }
    return {"name": "api", "rows": rows, "extra": extra}
