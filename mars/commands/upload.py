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
from mars.commands._link import URL_FORMS, add_signing_option, check_url, signing_key

T = TypeVar("T")


def add_connection_options(p: argparse.ArgumentParser, *, flag: str) -> None:
    p.add_argument(flag, dest="url", required=True, metavar="URL", help=f"vehicle connection: {URL_FORMS}")
    p.set_defaults(url_flag=flag)
    p.add_argument("--backend", choices=("ours", "mavsdk"), default="ours",
                   help="MAVLink implementation: MARS's own client (default) or MAVSDK")
    p.add_argument("--system-id", type=int, default=None, metavar="N",
                   help="vehicle system id (default: the first vehicle heard)")
    p.add_argument("--connect-timeout", type=float, default=10.0, metavar="S",
                   help="seconds to wait for the vehicle's heartbeat (default 10)")
    add_signing_option(p)


def add_start_check_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--max-start-distance", type=float, default=900.0, metavar="M",
                   help="refuse a mission whose first waypoint is farther than M metres from the vehicle's home "
                        "(default 900, PX4's MIS_DIST_1WP): a mission planned for another place")
    p.add_argument("--force", action="store_true", help="upload (and fly) even if the start check fails")


async def check_start(args: argparse.Namespace, plan: Any, client: Any, *, need_home: bool) -> None:
    """Refuse ``plan`` when its first waypoint is more than ``--max-start-distance`` from the vehicle's home
    (``--force`` turns a refusal into a warning). Without a known home: refused when ``need_home``, else a warning."""
    from mavlink_io.preflight import first_waypoint_distance_m

    if not (math.isfinite(args.max_start_distance) and args.max_start_distance > 0):
        raise CliError(f"--max-start-distance must be a positive number of metres, got {args.max_start_distance}")
    home = await client.home()
    problem = None
    if home is None:
        if need_home:
            problem = "the vehicle reports no home position, so the first waypoint's distance cannot be checked"
    else:
        dist = first_waypoint_distance_m(plan, home[0], home[1])
        if dist is not None and dist > args.max_start_distance:
            problem = (f"the first waypoint is {_km(dist)} from the vehicle's home at {home[0]:.6f},{home[1]:.6f} "
                       f"(limit {_km(args.max_start_distance)}, --max-start-distance): is the mission for this "
                       "place?")
    if problem is None:
        if home is None:
            print("warning: the vehicle reports no home position; the first waypoint's distance is not checked",
                  file=sys.stderr)
        return
    if args.force:
        print(f"warning: {problem} (--force: going on)", file=sys.stderr)
        return
    raise CliError(f"{problem}; --force to go on anyway")


def _km(m: float) -> str:
    return f"{m / 1000:.1f} km" if m >= 1000 else f"{m:.0f} m"


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "upload", help="upload a mission file (.plan or QGC WPL) to a vehicle",
        description="Upload the mission, fence and rally points of a .plan or QGC WPL 110 file (.waypoints/.txt "
                    "with .fence/.rally sidecars) over MAVLink; with --verify, download each and compare.",
        epilog="example: mars upload m.plan --to tcpout://127.0.0.1:5760 --verify")
    p.add_argument("file", type=Path, help="mission file (.plan, .waypoints, .txt)")
    add_connection_options(p, flag="--to")
    p.add_argument("--verify", action="store_true", help="download after upload and compare item by item")
    add_start_check_options(p)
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
    from mavlink_io.errors import MavlinkIoError

    url = check_url(args.url, args.url_flag)
    key = signing_key(args)
    if key is not None and args.backend == "mavsdk":
        raise CliError("--signing-key works with --backend ours only (MAVSDK's Python API cannot sign)")
    if not (math.isfinite(args.connect_timeout) and args.connect_timeout > 0):
        raise CliError(f"--connect-timeout must be a positive number of seconds, got {args.connect_timeout}")
    if args.system_id is not None and not 1 <= args.system_id <= 255:
        raise CliError(f"--system-id must be in 1..255, got {args.system_id}")

    async def main() -> T:
        client = await connect(url, backend=args.backend, system_id=args.system_id,
                               timeout_s=args.connect_timeout, signing_key=key)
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
        await check_start(args, plan, client, need_home=False)
        await client.upload(items, verify=args.verify)
        return int(client.system_id)

    sysid = run_vehicle(args, job)
    check = " and verified" if args.verify else ""
    print(f"uploaded{check}: {len(plan.mission)} mission items, {len(plan.fence)} fence items, "
          f"{len(plan.rally)} rally points to vehicle {sysid}")
    print(f"upload: done ({args.file})", file=sys.stderr)
    return 0
