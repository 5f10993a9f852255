"""``QGC WPL 110`` text files, as pymavlink's ``mavwp``, MAVProxy's ``wp load`` and Mission Planner read them.

One header line, then one tab-separated line per item::

    QGC WPL 110
    INDEX  CURRENT  FRAME  COMMAND  P1  P2  P3  P4  LAT  LON  ALT  AUTOCONTINUE

A WPL file holds one list. :func:`write_wpl_plan` writes the mission to ``NAME.EXT`` and, when the plan has
them, the fence to ``NAME.fence.EXT`` and the rally points to ``NAME.rally.EXT`` (MAVProxy's ``fence load`` and
``rally load`` read those); :func:`read_wpl_plan` reads them back when they are there. The list a line belongs to
is implied by its command (5001-5004 fence, 5100 rally).

Home is not stated in a WPL file. ArduPilot missions carry it as item 0 (frame GLOBAL, altitude above mean sea
level); for a PX4 mission the reader takes the takeoff position (else the first positional item) at altitude 0.
NaN parameters are written ``nan``, as ``mavwp`` itself saves them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from mavlink_io.enums import FENCE_COMMANDS
from mavlink_io.files._common import check_writable, cruise_speed_of, mission_current_seq, renumber
from mavlink_io.files.errors import MalformedFileError
from mavlink_io.items import Cmd, Frame, MissionItem, MissionType
from mavlink_io.waypoints import Flavour, Home, MissionPlan

HEADER = "QGC WPL 110"
_FIELDS = ("index", "current", "frame", "command", "param1", "param2", "param3", "param4", "latitude",
           "longitude", "altitude", "autocontinue")
#: Mission Planner writes its home line with command 0 (not a MAV_CMD): read as a waypoint
_HOME_LINE_COMMAND = 0


def _fmt(value: float) -> str:
    if math.isnan(value):
        return "nan"
    return repr(float(value))  # shortest text that parses back to the same double


def wpl_text(items: Sequence[MissionItem]) -> str:
    lines = [HEADER]
    for it in items:
        fields = [str(it.seq), str(int(bool(it.current))), str(int(it.frame)), str(int(it.command)),
                  *(_fmt(p) for p in (it.param1, it.param2, it.param3, it.param4, it.lat_deg, it.lon_deg, it.alt_m)),
                  str(int(bool(it.autocontinue)))]
        lines.append("\t".join(fields))
    return "\n".join(lines) + "\n"


def write_wpl(path: str | Path, items: Sequence[MissionItem]) -> None:
    """Write one list of items (mission, fence or rally) as it is."""
    Path(path).write_text(wpl_text(items), encoding="utf-8")


def sidecar_paths(path: str | Path) -> tuple[Path, Path]:
    """``(fence, rally)`` paths next to a mission file: ``m.waypoints`` -> ``m.fence.waypoints``, ``m.rally...``."""
    p = Path(path)
    return p.with_name(f"{p.stem}.fence{p.suffix}"), p.with_name(f"{p.stem}.rally{p.suffix}")


def write_wpl_plan(path: str | Path, plan: MissionPlan, *, sidecars: bool = True) -> list[Path]:
    """Write the mission (and fence/rally sidecars); returns every path written."""
    check_writable(path, plan)
    written = [Path(path)]
    write_wpl(path, plan.mission)
    if sidecars:
        fence_path, rally_path = sidecar_paths(path)
        for items, p in ((plan.fence, fence_path), (plan.rally, rally_path)):
            if items:
                write_wpl(p, items)
                written.append(p)
    return written


# -- reading -------------------------------------------------------------------------------------------------
def _parse_int(path: str | Path, text: str, line: int, field: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise MalformedFileError(path, f"must be an integer, got {text!r}", line=line, field=field) from None


def _parse_float(path: str | Path, text: str, line: int, field: str, *, finite: bool) -> float:
    try:
        value = float(text)
    except ValueError:
        raise MalformedFileError(path, f"must be a number, got {text!r}", line=line, field=field) from None
    if finite and not math.isfinite(value):
        raise MalformedFileError(path, f"must be finite, got {text!r}", line=line, field=field)
    return value


def read_wpl(path: str | Path) -> list[MissionItem]:
    """The items of one WPL file, as written (seq and current flags kept). Raises :class:`MalformedFileError`
    naming the line and field of the first problem."""
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    if not lines or lines[0].strip() != HEADER:
        got = lines[0].strip() if lines else ""
        raise MalformedFileError(path, f"first line must be {HEADER!r}, got {got!r}", line=1)
    items: list[MissionItem] = []
    for n, raw in enumerate(lines[1:], start=2):
        text = raw.strip()
        if not text or text.startswith("#"):
            continue
        f = text.split()
        if len(f) != 12:
            raise MalformedFileError(path, f"expected 12 fields, got {len(f)}", line=n)
        seq, current, frame, command = (_parse_int(path, f[i], n, _FIELDS[i]) for i in range(4))
        params = [_parse_float(path, f[i], n, _FIELDS[i], finite=False) for i in range(4, 8)]
        lat, lon, alt = (_parse_float(path, f[i], n, _FIELDS[i], finite=True) for i in range(8, 11))
        auto = _parse_int(path, f[11], n, "autocontinue")
        if not -90 <= lat <= 90:
            raise MalformedFileError(path, f"out of range: {lat}", line=n, field="latitude")
        if not -180 <= lon <= 180:
            raise MalformedFileError(path, f"out of range: {lon}", line=n, field="longitude")
        if seq != len(items):
            raise MalformedFileError(path, f"expected index {len(items)}, got {seq}", line=n, field="index")
        if command == _HOME_LINE_COMMAND and seq == 0:
            command = Cmd.NAV_WAYPOINT  # as mavwp does
        mission_type = (MissionType.FENCE if command in FENCE_COMMANDS else
                        MissionType.RALLY if command == Cmd.NAV_RALLY_POINT else MissionType.MISSION)
        items.append(MissionItem(seq=seq, command=command, frame=frame, current=bool(current),
                                 autocontinue=bool(auto), param1=params[0], param2=params[1], param3=params[2],
                                 param4=params[3], lat_deg=lat, lon_deg=lon, alt_m=alt, mission_type=mission_type))
    return items


def _home_of(items: Sequence[MissionItem]) -> tuple[Home, Flavour]:
    first = items[0]
    if first.command == Cmd.NAV_WAYPOINT and first.frame in (Frame.GLOBAL, Frame.GLOBAL_INT) and len(items) > 1:
        return Home(first.lat_deg, first.lon_deg, first.alt_m), Flavour.ARDUPILOT
    for it in items:
        if it.command == Cmd.NAV_TAKEOFF and (it.lat_deg, it.lon_deg) != (0.0, 0.0):
            return Home(it.lat_deg, it.lon_deg, 0.0), Flavour.PX4
    for it in items:
        if (it.lat_deg, it.lon_deg) != (0.0, 0.0):
            return Home(it.lat_deg, it.lon_deg, 0.0), Flavour.PX4
    return Home(0.0, 0.0, 0.0), Flavour.PX4


def read_wpl_plan(path: str | Path) -> MissionPlan:
    """The mission of ``path`` with its fence and rally sidecars when present."""
    mission = read_wpl(path)
    if not mission:
        raise MalformedFileError(path, "has no items")
    stray = [it for it in mission if it.mission_type != MissionType.MISSION]
    if stray:
        raise MalformedFileError(path, f"item {stray[0].seq} is a fence or rally item (command {stray[0].command}) "
                                       "in a mission file", field="command")
    home, flavour = _home_of(mission)
    fence_path, rally_path = sidecar_paths(path)
    fence = read_wpl(fence_path) if fence_path.exists() else []
    rally = read_wpl(rally_path) if rally_path.exists() else []
    flagged = [it.seq for it in mission if it.current]
    start = flagged[0] if len(flagged) == 1 else mission_current_seq(flavour)
    return MissionPlan(mission=renumber(mission, start),
                       fence=renumber(fence, 0) if fence else (), rally=renumber(rally, 0) if rally else (),
                       home=home, cruise_speed_m_s=cruise_speed_of(mission), flavour=flavour)
