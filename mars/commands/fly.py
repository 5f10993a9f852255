"""``mars fly FILE --to URL``: upload (verified), arm, take off, start, and follow the mission to its end."""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import math
import sys
from pathlib import Path
from typing import Any

from mars.cli import CliError
from mars.commands.upload import add_connection_options, plan_items, read_plan, run_vehicle


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "fly", help="upload a mission file and fly it to the end",
        description="Upload a mission file (verified by download), arm, take off, start the mission and show a "
                    "progress bar on stderr until the vehicle reports the mission complete.",
        epilog="example: mars fly m.plan --to udpin://0.0.0.0:14550")
    p.add_argument("file", type=Path, help="mission file (.plan, .waypoints, .txt)")
    add_connection_options(p, flag="--to")
    p.add_argument("--alt", type=float, default=None, metavar="M",
                   help="take-off altitude above home (default: the mission's take-off item, else 10)")
    p.add_argument("--timeout", type=float, default=None, metavar="S",
                   help="give up after S seconds of flight (default: 3x the estimated flight time + 60)")
    p.set_defaults(func=run)


def bar(done: int, total: int, width: int = 30) -> str:
    total = max(total, 1)
    filled = min(width, round(width * done / total))
    return f"[{'#' * filled}{'.' * (width - filled)}] {done}/{total} items"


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
        await client.upload(plan_items(plan), verify=True)
        print(f"uploaded {len(plan.mission)} items; arming", file=sys.stderr)
        await client.arm()
        await client.takeoff(alt_m)
        await client.start_mission()
        total = len(plan.mission)
        last = -1

        async def follow() -> None:
            nonlocal last
            async for prog in client.mission_progress():
                done = total if prog.complete else min(prog.seq, total)
                if done != last:
                    last = done
                    line = bar(done, prog.total or total)
                    print(("\r" + line) if tty else line, end="" if tty else "\n", file=sys.stderr, flush=True)
                if prog.complete:
                    return

        texts: list[str] = []

        async def listen() -> None:
            async for text in client.status_texts():
                texts.append(text)
                print(("\n" if tty else "") + f"vehicle: {text}", file=sys.stderr, flush=True)

        listener = asyncio.create_task(listen())
        try:
            await asyncio.wait_for(follow(), timeout_s)
        except TimeoutError:
            why = f"; vehicle said: {texts[-1]}" if texts else ""
            raise CliError(f"mission not complete after {timeout_s:.0f} s (at item {last} of {total}){why}") from None
        finally:
            listener.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await listener
        if tty:
            print(file=sys.stderr)
        return int(client.system_id)

    sysid = run_vehicle(args, job)
    print(f"mission complete: vehicle {sysid} flew {len(plan.mission)} items of {args.file}")
    return 0
