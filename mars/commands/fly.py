"""``mars fly FILE --to URL``: check, upload (verified), arm, take off, start, and follow the mission to its end.

Before arming, a mission whose first waypoint is far from the vehicle's home is refused (``--force`` flies it).
While flying: progress (items reached, ETA) on stderr, and the flight ends at once, exit 3, when the vehicle
disarms, lands before its last item or breaches its fence.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import math
import sys
from pathlib import Path
from typing import Any

from mars.cli import CliError
from mars.commands.upload import (
    add_connection_options,
    add_start_check_options,
    check_start,
    plan_items,
    read_plan,
    run_vehicle,
)

#: exit status when the vehicle stopped flying the mission (disarmed, landed early, fence breached)
EXIT_STOPPED = 3


class FlightStopped(CliError):
    """The vehicle stopped flying the mission; ``mars fly`` exits with :data:`EXIT_STOPPED`."""


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "fly", help="upload a mission file and fly it to the end",
        description="Check the mission starts near the vehicle's home, upload it (verified by download), arm, "
                    "take off, start the mission and show progress (items reached, ETA) on stderr until the "
                    "vehicle reports the mission complete. Exits 3 at once if the vehicle disarms, lands before "
                    "the last item or breaches its fence.",
        epilog="example: mars fly m.plan --to serial:///dev/ttyUSB0:57600")
    p.add_argument("file", type=Path, help="mission file (.plan, .waypoints, .txt)")
    add_connection_options(p, flag="--to")
    p.add_argument("--alt", type=float, default=None, metavar="M",
                   help="take-off altitude above home (default: the mission's take-off item, else 10)")
    p.add_argument("--timeout", type=float, default=None, metavar="S",
                   help="give up after S seconds of flight (default: 3x the estimated flight time + 60)")
    add_start_check_options(p)
    p.set_defaults(func=run)


def bar(done: int, total: int, width: int = 30, eta_s: float | None = None) -> str:
    total = max(total, 1)
    filled = min(width, round(width * done / total))
    eta = "" if eta_s is None else f", ETA {int(eta_s // 60)} min {int(eta_s % 60):02d} s"
    return f"[{'#' * filled}{'.' * (width - filled)}] {done}/{total} items{eta}"


class Eta:
    """Seconds left: the plan's estimate for the legs still to fly, scaled by the pace flown so far (a vehicle
    slower than planned, wind, a simulator's speed-up)."""

    def __init__(self, plan: Any, now_s: float) -> None:
        from mavlink_io.waypoints import remaining_time_s, summarize

        self.plan = plan
        self.total_s = summarize(plan).flight_time_s
        self.t0 = now_s
        self._remaining = remaining_time_s

    def __call__(self, seq: int, now_s: float) -> float:
        left = self._remaining(self.plan, seq)
        done = self.total_s - left
        # the pace only once a quarter of the plan is flown: early on, take-off and one leg say little
        pace = (now_s - self.t0) / done if done >= 0.25 * self.total_s and now_s > self.t0 else 1.0
        return max(0.0, left * pace)


def _takeoff_alt(plan: Any, explicit: float | None) -> float:
    from mavlink_io.items import Cmd

    if explicit is not None:
        if not 1.0 <= explicit <= 500.0:
            raise CliError(f"--alt must be in [1, 500] m, got {explicit}")
        return explicit
    item = next((it for it in plan.mission if it.command == Cmd.NAV_TAKEOFF), None)
    return float(item.alt_m) if item is not None and item.alt_m > 0 else 10.0


def run(args: argparse.Namespace) -> int:
    from mavlink_io.waypoints import summarize

    plan = read_plan(args.file)
    if not plan.mission:
        raise CliError(f"{args.file} has no mission items to fly")
    alt_m = _takeoff_alt(plan, args.alt)
    if args.timeout is not None and not (math.isfinite(args.timeout) and args.timeout > 0):
        # checked before connecting: a bad value must not arm the vehicle and then give up
        raise CliError(f"--timeout must be a positive number of seconds, got {args.timeout}")
    timeout_s = args.timeout if args.timeout is not None else 3.0 * summarize(plan).flight_time_s + 60.0
    tty = sys.stderr.isatty()

    async def job(client: Any) -> int:
        await check_start(args, plan, client, need_home=True)
        await client.upload(plan_items(plan), verify=True)
        print(f"uploaded {len(plan.mission)} items; arming", file=sys.stderr)
        await client.arm()
        await client.takeoff(alt_m)
        await client.start_mission()
        if not client.watches_flight:
            print("note: this backend does not watch for disarm, landing or fence breach", file=sys.stderr)
        loop = asyncio.get_running_loop()
        eta = Eta(plan, loop.time())
        total = len(plan.mission)
        last = -1

        async def follow() -> None:
            nonlocal last
            async for prog in client.mission_progress():
                done = total if prog.complete else min(prog.seq, total)
                if done != last:
                    last = done
                    line = bar(done, prog.total or total, eta_s=None if prog.complete else eta(prog.seq, loop.time()))
                    print(("\r" + line) if tty else line, end="" if tty else "\n", file=sys.stderr, flush=True)
                if prog.complete:
                    return

        texts: list[str] = []

        async def listen() -> None:
            async for text in client.status_texts():
                texts.append(text)
                print(("\n" if tty else "") + f"vehicle: {text}", file=sys.stderr, flush=True)

        async def watch() -> str:
            async for reason in client.flight_stops(plan.mission):
                return str(reason)
            return ""

        listener = asyncio.create_task(listen())
        follower = asyncio.create_task(follow())
        watcher = asyncio.create_task(watch())
        try:
            done_set, _ = await asyncio.wait({follower, watcher}, timeout=timeout_s,
                                             return_when=asyncio.FIRST_COMPLETED)
            if watcher in done_set and follower not in done_set:
                await asyncio.sleep(0.2)  # the status text that says why usually comes with it
                why = f"; vehicle said: {texts[-1]}" if texts else ""
                raise FlightStopped(f"mission stopped: {watcher.result()}{why}")
            if not done_set:
                why = f"; vehicle said: {texts[-1]}" if texts else ""
                raise CliError(f"mission not complete after {timeout_s:.0f} s (at item {last} of {total}){why}")
            follower.result()
        finally:
            for task in (listener, follower, watcher):
                task.cancel()
            for task in (listener, follower, watcher):
                with contextlib.suppress(asyncio.CancelledError, Exception):
                    await task
        if tty:
            print(file=sys.stderr)
        return int(client.system_id)

    try:
        sysid = run_vehicle(args, job)
    except FlightStopped as exc:
        print(f"mars fly: error: {exc}", file=sys.stderr)
        return EXIT_STOPPED
    print(f"mission complete: vehicle {sysid} flew {len(plan.mission)} items of {args.file}")
    return 0
