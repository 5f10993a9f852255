"""Simulated vehicles: how many one process runs with 10 Hz position telemetry before heartbeat jitter passes
100 ms, and the CPU each costs.

The fleet runs in a child process (``python -m bench.sim --worker N PORT``), every vehicle armed and flying
(take-off, then a long guided leg, so the flight model and the sensor work); this process listens on a UDP
port and timestamps each vehicle's heartbeats (kernel receive timestamps, SO_TIMESTAMPNS, where available). Jitter is the largest deviation of a heartbeat interval from
its nominal 1 s; the position rate is the mean GLOBAL_POSITION_INT rate per vehicle. A step passes when the
jitter is <= 100 ms and the position rate is >= 9.5 Hz. CPU is the child's user+system time over the window.
"""

from __future__ import annotations

import argparse
import asyncio
import itertools
import os
import select
import signal
import socket
import struct
import subprocess
import sys
import time
from collections import defaultdict
from typing import Any

STEPS = (10, 25, 50, 75, 100, 150, 200, 250)
QUICK_STEPS = (5, 20)
JITTER_LIMIT_S = 0.100
MIN_POSITION_HZ = 9.5
GOAL_VEHICLES = 50


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--window", type=float, default=6.0, help="seconds measured per step (default 6)")
    parser.add_argument("--steps", type=str, default=",".join(map(str, STEPS)),
                        help="comma-separated fleet sizes to try, in order (default %(default)s)")


def _measure(n: int, window_s: float, warmup_s: float) -> dict[str, Any]:
    import psutil

    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    stamped = hasattr(socket, "SO_TIMESTAMPNS")
    if stamped:  # kernel arrival times: the receiver's own scheduling delays do not count as jitter
        rx.setsockopt(socket.SOL_SOCKET, socket.SO_TIMESTAMPNS, 1)
    rx.bind(("127.0.0.1", 0))
    port = rx.getsockname()[1]
    env = dict(os.environ)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
    child = subprocess.Popen([sys.executable, "-m", "bench.sim", "--worker", str(n), str(port)],
                             stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=env, cwd=root)
    try:
        assert child.stdout is not None
        line = child.stdout.readline()
        if not line.startswith(b"ready"):
            raise RuntimeError(f"simulator worker failed to start ({n} vehicles)")
        proc = psutil.Process(child.pid)
        beats: dict[int, list[float]] = defaultdict(list)
        positions: dict[int, int] = defaultdict(int)
        t_start = time.monotonic()
        t_measure = t_start + warmup_s
        t_end = t_measure + window_s
        cpu0 = None
        while True:
            now = time.monotonic()
            if now >= t_end:
                break
            if cpu0 is None and now >= t_measure:
                c = proc.cpu_times()
                cpu0 = (c.user + c.system, now)
            ready, _, _ = select.select([rx], [], [], 0.05)
            if not ready:
                continue
            while True:
                try:
                    data, ancdata, _, _ = rx.recvmsg(4096, 64, socket.MSG_DONTWAIT)
                except BlockingIOError:
                    break
                if len(data) < 12 or data[0] != 0xFD:
                    continue
                t = time.monotonic()
                if t < t_measure:
                    continue
                for level, kind, payload in ancdata:
                    if level == socket.SOL_SOCKET and stamped and kind == socket.SO_TIMESTAMPNS and len(payload) >= 16:
                        sec, nsec = struct.unpack("qq", payload[:16])
                        t = sec + nsec * 1e-9  # CLOCK_REALTIME: only differences are used
                sysid = data[5]
                msgid = data[7] | data[8] << 8 | data[9] << 16
                if msgid == 0:
                    beats[sysid].append(t)
                elif msgid == 33:
                    positions[sysid] += 1
        c = proc.cpu_times()
        assert cpu0 is not None
        cpu_s = c.user + c.system - cpu0[0]
        wall_s = time.monotonic() - cpu0[1]
    finally:
        child.send_signal(signal.SIGTERM)
        try:
            child.wait(10)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()
        if child.stdout is not None:
            child.stdout.close()
        rx.close()
    deviations = [abs((b - a) - 1.0) for ts in beats.values() for a, b in itertools.pairwise(ts)]
    missing = n - sum(1 for sid in range(1, n + 1) if len(beats.get(sid, [])) >= 2)
    jitter = max(deviations) if deviations else float("inf")
    if missing:
        jitter = float("inf")
    pos_hz = sum(positions.values()) / max(1, n) / window_s
    return {"vehicles": n, "jitter_ms": jitter * 1000.0, "position_hz": pos_hz,
            "cpu_core_pct": 100.0 * cpu_s / wall_s, "cpu_per_vehicle_pct": 100.0 * cpu_s / wall_s / n,
            "silent_vehicles": missing,
            "passed": jitter <= JITTER_LIMIT_S and pos_hz >= MIN_POSITION_HZ}


def run(args: argparse.Namespace) -> dict[str, Any]:
    quick = bool(getattr(args, "quick", False))
    steps = QUICK_STEPS if quick else tuple(int(s) for s in str(args.steps).split(",") if s.strip())
    window = 2.5 if quick else float(args.window)
    results = []
    for n in steps:
        r = _measure(n, window, warmup_s=1.5)
        results.append(r)
        print(f"  {n:4d} vehicles: jitter {r['jitter_ms']:.0f} ms, position {r['position_hz']:.1f} Hz, "
              f"CPU {r['cpu_core_pct']:.0f}% of a core", file=sys.stderr)
        if not r["passed"]:
            break
    passed = [r for r in results if r["passed"]]
    best = passed[-1] if passed else None
    capped = best is not None and best is results[-1]  # every step passed: the limit is higher still
    n_max = float(best["vehicles"]) if best else 0.0
    at_goal = next((r for r in results if r["vehicles"] == GOAL_VEHICLES), None)
    rows = [
        {"figure": "vehicles in one process, 10 Hz position, heartbeat jitter <= 100 ms"
                   + (" (largest size tried)" if capped else ""),
         "value": n_max, "unit": "vehicles", "baseline": None, "baseline_value": None,  # a goal, not a baseline
         "ratio": None, "goal": f">= {GOAL_VEHICLES}", "met": n_max >= GOAL_VEHICLES if not quick else None},
        {"figure": f"CPU per vehicle at {int(n_max)} vehicles", "value": best["cpu_per_vehicle_pct"] if best else float("nan"),
         "unit": "% of a core", "baseline": "", "baseline_value": None, "ratio": None, "goal": None, "met": None},
    ]
    if at_goal is not None:
        rows.append({"figure": f"heartbeat jitter at {GOAL_VEHICLES} vehicles", "value": at_goal["jitter_ms"],
                     "unit": "ms", "baseline": None, "baseline_value": None, "ratio": None, "goal": "<= 100",
                     "met": at_goal["jitter_ms"] <= JITTER_LIMIT_S * 1000.0})
    return {"name": "sim", "rows": rows, "extra": {"steps": results, "window_s": window, "quick": quick,
                                                    "cpu_count": os.cpu_count()}}


# -- the child process ------------------------------------------------------------------------------------

async def _worker(n: int, port: int) -> None:
    from sim_vehicle import SimFleet

    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    async with SimFleet(None, f"udpout://127.0.0.1:{port}", n, seed=0) as fleet:
        for v in fleet.vehicles.values():
            v.fc.arm()
            v.fc.takeoff()
        print("ready", flush=True)
        await asyncio.sleep(1.0)
        for v in fleet.vehicles.values():  # a long guided leg: the vehicles keep flying through the window
            lat, lon, _ = v.fc.position()
            v.fc.reposition(lat + 0.01, lon + 0.01, None, amsl=False, speed_m_s=10.0)
        await stop.wait()


def _worker_main(argv: list[str]) -> None:
    asyncio.run(_worker(int(argv[0]), int(argv[1])))


if __name__ == "__main__":  # pragma: no cover - the benchmark's child process
    if len(sys.argv) >= 4 and sys.argv[1] == "--worker":
        _worker_main(sys.argv[2:])
