"""``mars upload FILE --to URL [--verify]``: upload a mission file's mission, fence and rally points.

Also holds what ``mars download`` and ``mars fly`` share: the connection options and error mapping.
"""

from __future__ import annotations

import argparse
import asyncio
import math
import sys
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import Any, TypeVar

from mars.cli import CliError

T = TypeVar("T")


def add_connection_options(p: argparse.ArgumentParser, *, flag: str) -> None:
    p.add_argument(flag, dest="url", required=True, metavar="URL",
                   help="vehicle connection: udpin://HOST:PORT (listen) or udpout://HOST:PORT (send to)")
    p.add_argument("--backend", choices=("ours", "mavsdk"), default="ours",
                   help="MAVLink implementation: MARS's own client (default) or MAVSDK")
    p.add_argument("--system-id", type=int, default=None, metavar="N",
                   help="vehicle system id (default: the first vehicle heard)")
    p.add_argument("--connect-timeout", type=float, default=10.0, metavar="S",
                   help="seconds to wait for the vehicle's heartbeat (default 10)")


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "upload", help="upload a mission file (.plan or QGC WPL) to a vehicle",
        description="Upload the mission, fence and rally points of a .plan or QGC WPL 110 file (.waypoints/.txt "
                    "with .fence/.rally sidecars) over MAVLink; with --verify, download each and compare.",
        epilog="example: mars upload m.plan --to udpin://0.0.0.0:14550 --verify")
    p.add_argument("file", type=Path, help="mission file (.plan, .waypoints, .txt)")
    add_connection_options(p, flag="--to")
    p.add_argument("--verify", action="store_true", help="download after upload and compare item by item")
    p.set_defaults(func=run)


def read_plan(path: Path) -> Any:
    from mavlink_io.files import MissionFileError, read_mission

    try:
        return read_mission(path)
    except MissionFileError as exc:
        raise CliError(str(exc)) from None


def run_vehicle(args: argparse.Namespace, job: Callable[[Any], Awaitable[T]]) -> T:
    """Connect as ``args`` says, run ``job(client)``, close; domain errors become one-line CLI errors."""
    from mavlink_io.client import connect
    from mavlink_io.errors import MavlinkIoError, UrlError
    from mavlink_io.urls import parse_url

    try:
        parse_url(args.url)
    except UrlError as exc:
        raise CliError(str(exc)) from None
    if not (math.isfinite(args.connect_timeout) and args.connect_timeout > 0):
        raise CliError(f"--connect-timeout must be a positive number of seconds, got {args.connect_timeout}")
    if args.system_id is not None and not 1 <= args.system_id <= 255:
        raise CliError(f"--system-id must be in 1..255, got {args.system_id}")

    async def main() -> T:
        client = await connect(args.url, backend=args.backend, system_id=args.system_id,
                               timeout_s=args.connect_timeout)
        try:
            return await job(client)
        finally:
            await client.close()

    try:
        return asyncio.run(main())
    except MavlinkIoError as exc:
        raise CliError(str(exc)) from None


def plan_items(plan: Any) -> list[Any]:
    return [*plan.mission, *plan.fence, *plan.rally]


def run(args: argparse.Namespace) -> int:
    plan = read_plan(args.file)
    items = plan_items(plan)

    async def job(client: Any) -> int:
        await client.upload(items, verify=args.verify)
        return int(client.system_id)

    sysid = run_vehicle(args, job)
    check = " and verified" if args.verify else ""
    print(f"uploaded{check}: {len(plan.mission)} mission items, {len(plan.fence)} fence items, "
          f"{len(plan.rally)} rally points to vehicle {sysid}")
    print(f"upload: done ({args.file})", file=sys.stderr)
    return 0
