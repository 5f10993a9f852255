"""The TAK bridge: messages and bytes per turn, and the delay from a plan to a TAK client (p50; p99 from at least
``MIN_P99_SAMPLES`` deliveries, else the worst one, labelled with their number).

A simulated study mission (turns pacing) is played through the real :class:`api.service.MissionService` with
the bridge attached to a TAK server (the in-repo relay by default, or ``--server tcp://HOST:PORT``) and a pytak
team member connected. Each turn the person takes the recommended step; the delay is from the moment the plan
listeners are called to the moment the member has read the re-sent route of that plan (matched by the event
seq in its ``<mars>`` detail). The baseline is one CoT event from a plain client to the same member through the
same server (the transport alone). Once with TAK protocol version 0 (XML), once with version 1 (protobuf).
"""

from __future__ import annotations

import argparse
import asyncio
import re
import tempfile
import time
from configparser import ConfigParser
from pathlib import Path
from typing import Any

import numpy as np
import pytak

from api.plan_view import PlanView
from api.service import MissionRuntime, MissionService
from api.tak import TakEndpoint, TakOptions, attach
from api.tak.cot import Cot, to_xml
from api.tak.link import LinkState, stream_frames
from api.tak.parse import parse_frame
from bench._tak_relay import TakRelay
from bench.report import MIN_P99_SAMPLES
from mission import DIRECTIONS, EventStore, MissionConfig, Scenario
from mission.scenario import STUDY_GRID

_SEQ = re.compile(r'<mars [^>]*event_seq="(\d+)"')


def _protos(text: str) -> list[str]:
    values = [v.strip() for v in text.split(",") if v.strip()]
    if not values or any(v not in ("0", "1") for v in values):
        raise argparse.ArgumentTypeError(f"expected 0, 1 or 0,1, got {text!r}")
    return values


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--turns", type=int, default=60, help="turns per encoding (default 60)")
    parser.add_argument("--server", metavar="URL", help="a TAK server's tcp://HOST:PORT instead of the relay")
    parser.add_argument("--protos", type=_protos, default=["0", "1"], help="TAK protocol versions to run, of 0 (XML) and 1 (protobuf); "
                                                        "OpenTAKServer 1.7.13 takes only 0 on TCP (default 0,1)")


class _Member:
    """A pytak client that sent its SA; ``arrivals`` maps a route's event seq to when it was read."""

    def __init__(self, url: str) -> None:
        parser = ConfigParser(interpolation=None)
        parser["m"] = {"COT_URL": url}
        self.config = parser["m"]
        self.arrivals: dict[int, float] = {}
        self.marks: dict[str, float] = {}
        self.frames = 0
        self.bytes = 0
        self.changed = asyncio.Event()

    async def run(self, ready: asyncio.Event) -> None:
        reader, writer = await pytak.protocol_factory(self.config)
        try:
            await asyncio.sleep(1.0)
            now = time.time()
            writer.write(to_xml(Cot(uid="bench-member", type="a-f-G-U-C", how="h-e", lat_deg=47.4, lon_deg=8.5,
                                    time_s=now, stale_s=now + 600, callsign="bench", group_name="Cyan",
                                    group_role="Team Member")))
            await writer.drain()
            ready.set()
            async for frame in stream_frames(reader):
                t = time.monotonic()
                self.frames += 1
                self.bytes += len(frame)
                cot = parse_frame(frame)
                if cot.type == "b-m-r" and (m := _SEQ.search(cot.xml_detail)):
                    self.arrivals.setdefault(int(m.group(1)), t)
                elif cot.uid.startswith("bench-probe"):
                    self.marks.setdefault(cot.uid, t)
                self.changed.set()
        finally:
            writer.close()

    async def until(self, cond: Any, timeout: float = 30.0) -> None:
        async with asyncio.timeout(timeout):
            while not cond():
                self.changed.clear()
                await self.changed.wait()


async def _probe_delays(url: str, member: _Member, n: int) -> list[float]:
    """The baseline: a plain client's CoT through the same server to the member."""
    host, port = url.removeprefix("tcp://").rsplit(":", 1)
    _, writer = await asyncio.open_connection(host, int(port))
    out = []
    try:
        await asyncio.sleep(1.0)
        now = time.time()
        sa = Cot(uid="bench-prober", type="a-f-G-U-C", how="h-e", lat_deg=47.4, lon_deg=8.5, time_s=now,
                 stale_s=now + 600, callsign="prober", group_name="Cyan", group_role="Team Member")
        writer.write(to_xml(sa))
        await writer.drain()
        await asyncio.sleep(1.0)
        for i in range(n):
            uid = f"bench-probe-{i}"
            t0 = time.monotonic()
            writer.write(to_xml(Cot(uid=uid, type="b-m-p-s-m", how="h-e", lat_deg=47.4, lon_deg=8.5,
                                    time_s=time.time(), stale_s=time.time() + 60)))
            await writer.drain()
            await member.until(lambda uid=uid: uid in member.marks)
            out.append(member.marks[uid] - t0)
    finally:
        writer.close()
    return out


def _step(runtime: MissionRuntime, rng: np.random.Generator) -> str:
    rec = runtime.recommended()
    if rec in DIRECTIONS:
        return str(rec)
    r, c = runtime.state.person or (0, 0)
    ok = [d for d, (dr, dc) in DIRECTIONS.items() if 0 <= r + dr < STUDY_GRID.rows and 0 <= c + dc < STUDY_GRID.cols]
    return str(rng.choice(ok))


async def _play(url: str, proto: str, turns: int, tmp: Path) -> dict[str, Any]:
    member = _Member(url)
    ready = asyncio.Event()
    member_task = asyncio.create_task(member.run(ready))
    rng = np.random.default_rng(5)
    plans: dict[int, float] = {}

    def on_plan(runtime: MissionRuntime, plan: PlanView, changed: frozenset[int]) -> None:
        plans.setdefault(runtime.last_event_seq, time.monotonic())

    with EventStore(tmp / f"tak-{proto}.db") as store:
        service = MissionService(store)
        await service.start()
        try:
            await asyncio.wait_for(ready.wait(), 30)
            scenario = Scenario(grid=STUDY_GRID, targets=((1, 6),), person_start=(0, 0), drone_starts=((4, 8),))
            options = TakOptions(endpoints=[TakEndpoint.parse(url, proto=proto)], backoff_s=0.2)  # type: ignore[arg-type]
            async with attach(service, options) as bridge:
                link = bridge.links[0]
                async with asyncio.timeout(30):
                    while link.state is not LinkState.CONNECTED:
                        await asyncio.sleep(0.05)
                service.add_plan_listener(on_plan)
                runtime = await service.create(MissionConfig.for_scenario(
                    f"bench-{proto}", scenario, targets_known=False, expected_targets=2.0))
                await member.until(lambda: any(s in member.arrivals for s in plans))
                sent0, bytes0, frames0, mbytes0 = link.sent, link.bytes_sent, member.frames, member.bytes
                delays = []
                for _ in range(turns):
                    await runtime.person_action(_step(runtime, rng))
                    seq = runtime.last_event_seq
                    await member.until(lambda seq=seq: seq in member.arrivals)
                    delays.append(member.arrivals[seq] - plans[seq])
                sent, sent_bytes = link.sent - sent0, link.bytes_sent - bytes0
                received, received_bytes = member.frames - frames0, member.bytes - mbytes0
                probes = await _probe_delays(url, member, turns)
        finally:
            await service.stop()
            member_task.cancel()
            await asyncio.gather(member_task, return_exceptions=True)
    return {"delays": delays, "probes": probes, "sent": sent / turns, "bytes": sent_bytes / turns,
            "received": received / turns, "received_bytes": received_bytes / turns, "proto": link.proto}


async def _measure(args: argparse.Namespace) -> dict[str, dict[str, Any]]:
    turns = 8 if args.quick else args.turns
    out = {}
    with tempfile.TemporaryDirectory(prefix="mars-bench-tak-") as tmp:
        for proto in args.protos:
            if args.server:
                out[proto] = await _play(args.server, proto, turns, Path(tmp))
            else:
                async with TakRelay(offer_proto=True) as relay:
                    out[proto] = await _play(f"tcp://127.0.0.1:{relay.port}", proto, turns, Path(tmp))
    return out


def _ms(values: list[float], q: float) -> float:
    return round(float(np.percentile(np.asarray(values) * 1000, q)), 2)


def run(args: argparse.Namespace) -> dict[str, Any]:
    res = asyncio.run(_measure(args))
    server = args.server or "relay"
    rows = []
    for proto, label in (("0", "XML"), ("1", "protobuf")):
        if proto not in res:
            continue
        r = res[proto]
        for q in (50, 99):
            value, base = _ms(r["delays"], q), _ms(r["probes"], q)
            what = f"p{q}"
            if q == 99 and min(len(r["delays"]), len(r["probes"])) < MIN_P99_SAMPLES:
                # too few deliveries for a p99 to mean anything: the worst one, saying how many there were
                value, base = _ms(r["delays"], 100), _ms(r["probes"], 100)
                what = f"max ({len(r['delays'])} deliveries)"
            rows.append({"figure": f"plan to TAK client {what}, {label} ({server})", "value": value, "unit": "ms",
                         "baseline": "one CoT from a plain client through the same server", "baseline_value": base,
                         "ratio": value / base if base else None, "goal": None, "met": None})
        rows.append({"figure": f"messages sent per turn, {label}", "value": round(r["sent"], 2), "unit": "events",
                     "baseline": "events the member received per turn", "baseline_value": round(r["received"], 2),
                     "ratio": None, "goal": None, "met": None})
    if "0" not in res or "1" not in res:
        return {"name": "tak", "rows": rows}
    xml, pb = res["0"]["bytes"], res["1"]["bytes"]
    rows.append({"figure": "bytes sent per turn, protobuf", "value": round(pb), "unit": "B",
                 "baseline": "bytes sent per turn, XML", "baseline_value": round(xml),
                 "ratio": pb / xml if xml else None, "goal": None, "met": None})
    return {"name": "tak", "rows": rows}
