"""Mission upload: upload and verify a 500-item mission to the simulated vehicle, MARS's own client against
MAVSDK's MissionRaw (upload, then download and compare) to the same simulated fleet in the same run, at 0% and
10% datagram loss (each way, applied by the simulator): success rate and median time.

The fleet runs as ``mars sim`` in a child process (one UDP socket, one vehicle per run). Both clients use
their defaults: ours the spec timeouts (1.5 s steps, 250 ms item re-requests, 8 download requests in flight),
MAVSDK its own. Without loss the runs go one at a time, alternating the clients; with loss the time is spent
waiting on timeouts, not CPU, so all runs of both clients go at once (one vehicle each) to keep the benchmark
short. A run fails on any error, on a verify mismatch, or after ``--run-timeout`` seconds.

The same two clients are also timed against MAVSDK's own vehicle side (``MissionRawServer`` of a MAVSDK instance
acting as the autopilot, in this process), without loss: a peer that is not our simulator.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import re
import statistics
import subprocess
import sys
import time
from collections.abc import AsyncIterator, Awaitable, Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

ITEMS, RUNS = 500, 20
QUICK_ITEMS, QUICK_RUNS = 40, 2


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--runs", type=int, default=None, help=f"runs per client and loss (default {RUNS})")
    parser.add_argument("--items", type=int, default=None, help=f"mission items (default {ITEMS}, max 500)")
    parser.add_argument("--run-timeout", type=float, default=300.0, help="seconds before a run counts as failed")
    parser.add_argument("--seed", type=int, default=1, help="simulator seed (link faults)")
    parser.add_argument("--losses", type=str, default="0,10", help="comma-separated loss percentages (default 0,10)")
    parser.add_argument("--no-mavsdk-vehicle", action="store_true",
                        help="skip the runs against MAVSDK's MissionRawServer vehicle")


def mission(n: int) -> list[Any]:
    """``n`` items over the simulator's study grid: a take-off, waypoints, RTL (only stored, never flown)."""
    from mavlink_io.items import Cmd, Frame, MissionItem

    items = [MissionItem(seq=0, command=Cmd.NAV_TAKEOFF, current=True, lat_deg=47.397742, lon_deg=8.545594,
                         alt_m=10.0)]
    for i in range(1, n - 1):
        items.append(MissionItem(seq=i, command=Cmd.NAV_WAYPOINT, param2=1.0,
                                 lat_deg=47.397742 - 3.6e-5 * (i % 5), lon_deg=8.545594 + 5.3e-5 * (i % 9),
                                 alt_m=10.0 + (i % 7) * 0.5))
    items.append(MissionItem(seq=n - 1, command=Cmd.NAV_RETURN_TO_LAUNCH, frame=Frame.MISSION))
    return items


@contextlib.contextmanager
def _sim(vehicles: int, loss: float, seed: int) -> Any:
    cmd = [sys.executable, "-m", "mars", "sim", "--url", "udpin://127.0.0.1:0", "--vehicles", str(vehicles),
           "--loss", str(loss), "--seed", str(seed), "--duration", "3600"]
    with subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True) as proc:
        try:
            assert proc.stdout is not None
            port = None
            for _ in range(vehicles):
                line = proc.stdout.readline()
                m = re.search(r"udpin://[^ ]*:(\d+)", line)
                if m is None:
                    raise RuntimeError(f"mars sim did not start: {line!r}")
                port = int(m.group(1))
            yield f"udpout://127.0.0.1:{port}"
        finally:
            proc.terminate()
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5)


@contextlib.contextmanager
def _mavsdk_vehicle() -> Any:
    """A MAVSDK autopilot (system 1) with ``MissionRawServer`` on a loopback port; yields the URL to reach it."""
    import socket

    from mavsdk import ComponentType, Configuration, Mavsdk, log_subscribe
    from mavsdk.plugins.mission_raw_server.mission_raw_server import MissionRawServer

    log_subscribe(lambda level, message, file, line: True)  # MAVSDK's console log stays out of the report
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:  # MAVSDK cannot bind port 0 itself
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    vehicle = Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT))
    try:
        if int(vehicle.add_any_connection(f"udpin://127.0.0.1:{port}")) != 0:
            raise RuntimeError(f"MAVSDK vehicle could not listen on port {port}")
        server = MissionRawServer(vehicle.server_component())
        server.subscribe_incoming_mission(lambda result, plan, _ud: None)
        try:
            yield f"udpout://127.0.0.1:{port}"
        finally:
            server.destroy()
    finally:
        vehicle.destroy()


@contextlib.asynccontextmanager
async def _clients(url: str, ours_ids: list[int], mavsdk_ids: list[int]) -> AsyncIterator[tuple[list[Any], list[Any]]]:
    from mavlink_io.client import MavlinkClient
    from mavlink_io.link import Link
    from mavlink_io.mavsdk_backend import MavsdkClient

    link = await Link.open(url)
    mavsdk = None
    try:
        vehicles = [await link.wait_vehicle(s, timeout_s=15) for s in ours_ids]
        ours = [MavlinkClient(link, v, owns_link=False) for v in vehicles]
        mavsdk, theirs = await MavsdkClient.connect_many(url, mavsdk_ids, timeout_s=15)
        yield ours, theirs
    finally:
        await link.close()
        if mavsdk is not None:
            mavsdk.destroy()


async def _timed(who: str, job: Callable[[], Awaitable[None]], timeout_s: float) -> float | None:
    t0 = time.perf_counter()
    try:
        await asyncio.wait_for(job(), timeout_s)
    except Exception as exc:  # noqa: BLE001 - a failed run is a data point, not a crash
        print(f"bench upload: {who} run failed after {time.perf_counter() - t0:.1f} s: "
              f"{type(exc).__name__}: {exc}", file=sys.stderr)
        return None
    return time.perf_counter() - t0


async def _measure(url: str, items: list[Any], runs: int, parallel: bool, timeout_s: float, *,
                   mavsdk_ids: list[int] | None = None) -> dict[str, list[float | None]]:
    """Time ``runs`` uploads+verifies of each client. By default each client has its own vehicles (ids
    ``1..n`` ours, ``n+1..2n`` MAVSDK's); ``mavsdk_ids`` gives MAVSDK the same vehicles as ours instead."""
    n = runs if parallel else 1
    # MAVSDK's asyncio wrapper runs each blocking call in the default executor: give every concurrent run its
    # own thread, or MAVSDK's runs would queue behind each other and be timed waiting.
    asyncio.get_running_loop().set_default_executor(ThreadPoolExecutor(max_workers=2 * n + 8))
    ours_ids = list(range(1, n + 1))
    mavsdk_ids = mavsdk_ids or list(range(n + 1, 2 * n + 1))
    async with _clients(url, ours_ids, mavsdk_ids) as (ours, theirs):
        await asyncio.sleep(1.0)  # let MAVSDK finish its start-up requests (AUTOPILOT_VERSION, home)
        if parallel:
            jobs = [_timed("ours" if i < n else "MAVSDK", lambda c=c: c.upload(items, verify=True), timeout_s)
                    for i, c in enumerate(ours + theirs)]
            times = await asyncio.gather(*jobs)
            return {"ours": list(times[:n]), "mavsdk": list(times[n:])}
        out: dict[str, list[float | None]] = {"ours": [], "mavsdk": []}
        for _ in range(runs):
            out["ours"].append(await _timed("ours", lambda: ours[0].upload(items, verify=True), timeout_s))
            out["mavsdk"].append(await _timed("MAVSDK", lambda: theirs[0].upload(items, verify=True), timeout_s))
        return out


def _summary(times: list[float | None]) -> tuple[float, float | None]:
    ok = [t for t in times if t is not None]
    return len(ok) / len(times), (statistics.median(ok) if ok else None)


def _rows(label: str, times: dict[str, list[float | None]]) -> list[dict[str, Any]]:
    """Median time and success rate of our client beside MAVSDK's MissionRaw, on the same vehicle."""
    ours_ok, ours_med = _summary(times["ours"])
    peer_ok, peer_med = _summary(times["mavsdk"])
    ratio = ours_med / peer_med if ours_med is not None and peer_med is not None else None
    print(f"bench upload: {label}: ours {ours_ok:.0%} ok, median {ours_med}; "
          f"MAVSDK {peer_ok:.0%} ok, median {peer_med}", file=sys.stderr)
    return [{"figure": f"{label}: median time", "value": ours_med if ours_med is not None else float("nan"),
             "unit": "s", "baseline": "MAVSDK MissionRaw upload+download", "baseline_value": peer_med,
             "ratio": ratio, "goal": "ratio <= 1.0", "met": None if ratio is None else bool(ratio <= 1.0)},
            {"figure": f"{label}: success rate", "value": 100.0 * ours_ok, "unit": "%",
             "baseline": "MAVSDK MissionRaw upload+download", "baseline_value": 100.0 * peer_ok,
             "ratio": None, "goal": "100%", "met": bool(ours_ok == 1.0)}]


def run(args: argparse.Namespace) -> dict[str, Any]:
    quick = bool(getattr(args, "quick", False))
    runs = args.runs or (QUICK_RUNS if quick else RUNS)
    n_items = args.items or (QUICK_ITEMS if quick else ITEMS)
    if not 3 <= n_items <= 500:
        raise ValueError(f"--items must be in 3..500 (the simulator holds 500), got {n_items}")
    if runs < 1:
        raise ValueError(f"--runs must be >= 1, got {runs}")
    items = mission(n_items)
    rows: list[dict[str, Any]] = []
    extra: dict[str, Any] = {"items": n_items, "runs": runs, "vehicle": "mars sim (child process)", "raw_s": {}}
    try:
        losses = [float(x) / 100.0 for x in str(getattr(args, "losses", "0,10")).split(",") if x.strip()]
    except ValueError:
        raise ValueError(f"--losses must be comma-separated percentages, got {args.losses!r}") from None
    if not losses or not all(0.0 <= x < 1.0 for x in losses):
        raise ValueError(f"--losses must be percentages in [0, 100), got {args.losses!r}")
    for loss in losses:
        parallel = loss > 0
        with _sim(2 * (runs if parallel else 1), loss, args.seed) as url:
            times = asyncio.run(_measure(url, items, runs, parallel, args.run_timeout))
        extra["raw_s"][f"{loss:.0%}"] = times
        rows += _rows(f"{n_items}-item upload+verify, {loss:.0%} loss", times)
    if not getattr(args, "no_mavsdk_vehicle", False):
        with _mavsdk_vehicle() as url:
            times = asyncio.run(_measure(url, items, runs, False, args.run_timeout, mavsdk_ids=[1]))
        extra["raw_s"]["MissionRawServer"] = times
        rows += _rows(f"{n_items}-item upload+verify to MAVSDK MissionRawServer, 0% loss", times)
    return {"name": "upload", "rows": rows, "extra": extra}
