"""``mars download --from URL -o FILE``: read a vehicle's mission, fence and rally points into a mission file."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from mars.cli import CliError
from mars.commands.upload import add_connection_options, run_vehicle

DEFAULT_SPEED_M_S = 5.0


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "download", help="download a vehicle's mission into a mission file",
        description="Download the mission, fence and rally points of a vehicle and write them in the format of "
                    "-o's extension (.plan, .waypoints/.txt, .geojson, .kml). A fence or rally list the vehicle "
                    "does not support is written empty.",
        epilog="example: mars download --from serial:///dev/ttyUSB0:57600 -o onboard.plan")
    add_connection_options(p, flag="--from")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="FILE", help="mission file to write")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from mavlink_io.errors import MissionRejectedError
    from mavlink_io.files import MissionFileError, format_of, write_mission
    from mavlink_io.items import Cmd, MissionType
    from mavlink_io.waypoints import Flavour, Home, MissionPlan

    try:
        format_of(args.output)
    except MissionFileError as exc:
        raise CliError(str(exc)) from None
    if not args.output.parent.is_dir():  # before the transfer, not after it
        raise CliError(f"cannot write {args.output}: {args.output.parent} is not a directory")

    async def job(client: Any) -> tuple[Any, int]:
        mission = await client.download(MissionType.MISSION)
        lists = {}
        for t in (MissionType.FENCE, MissionType.RALLY):
            try:
                lists[t] = await client.download(t)
            except MissionRejectedError:  # a vehicle without fences or rally points
                lists[t] = []
        home = await client.home()
        ardupilot = client.is_ardupilot
        if home is None:
            first = next((it for it in mission if it.lat_deg or it.lon_deg), None)
            home = (first.lat_deg, first.lon_deg, 0.0) if first else (0.0, 0.0, 0.0)
        speed = next((it.param2 for it in mission if it.command == Cmd.DO_CHANGE_SPEED and it.param2 > 0),
                     DEFAULT_SPEED_M_S)
        plan = MissionPlan(mission=tuple(mission), fence=tuple(lists[MissionType.FENCE]),
                           rally=tuple(lists[MissionType.RALLY]), home=Home(*home), cruise_speed_m_s=float(speed),
                           flavour=Flavour.ARDUPILOT if ardupilot else Flavour.PX4)
        return plan, int(client.system_id)

    plan, sysid = run_vehicle(args, job)
    try:
        written = write_mission(args.output, plan)
    except OSError as exc:
        raise CliError(f"cannot write {args.output}: {exc.strerror or exc}") from None
    print(f"downloaded {len(plan.mission)} mission items, {len(plan.fence)} fence items, {len(plan.rally)} rally "
          f"points from vehicle {sysid} to {', '.join(str(p) for p in written)}")
    return 0
