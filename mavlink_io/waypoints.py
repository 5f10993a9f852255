"""Grid paths become mission items: a survey mission, its fence, its rally point, and summary figures.

A survey mission is, in order::

    [home]            ArduPilot only: NAV_WAYPOINT at home, frame GLOBAL (altitude above mean sea level), seq 0
    NAV_TAKEOFF       at home, to the survey altitude (relative to home)
    DO_CHANGE_SPEED   cruise ground speed
    NAV_WAYPOINT      one per cell centre, survey altitude; param1 hold (s), param2 acceptance radius (m)
    NAV_RETURN_TO_LAUNCH | NAV_LAND (at the last cell)

Exactly one item of each list has ``current = 1`` (MAVSDK's MissionRaw refuses anything else): the takeoff, which
is seq 0 for PX4 and seq 1 for ArduPilot (where seq 0 is home, as MAVSDK's own .plan import lays it out). The
fence is one inclusion polygon (``NAV_FENCE_POLYGON_VERTEX_INCLUSION``, param1 = vertex count) around the grid
grown by a margin; the rally list is one ``NAV_RALLY_POINT`` at home. Positions are WGS84 degrees; altitudes are
metres relative to home except the home item's, which is above mean sea level.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from enum import Enum
from functools import cache

import numpy as np
from pyproj import Geod

from mavlink_io.errors import MavlinkIoError
from mavlink_io.items import Cmd, Frame, MissionItem, MissionType
from mission.grid import Grid

#: Defaults used by :func:`build_plan` and :func:`leg_mission`.
DEFAULT_HOLD_S = 1.0
DEFAULT_FENCE_MARGIN_M = 5.0
#: Vertical rates used by the flight-time estimate (typical multicopter auto-mode limits).
DEFAULT_CLIMB_M_S = 2.0
DEFAULT_DESCENT_M_S = 1.0
MAX_ALT_M = 1000.0
MAX_SPEED_M_S = 50.0
#: MAVLink sequence numbers are uint16 and a count of 65535 is the most a transfer can announce.
MAX_ITEMS = 65535


class WaypointError(MavlinkIoError, ValueError):
    """A path, altitude, speed or home that cannot become a mission; ``field`` names the culprit."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field


class Flavour(str, Enum):
    """Which autopilot the mission is laid out for."""

    PX4 = "px4"
    ARDUPILOT = "ardupilot"


class EndAction(str, Enum):
    """What the vehicle does after the last cell."""

    RTL = "rtl"
    LAND = "land"


@dataclass(frozen=True, slots=True)
class Home:
    """The launch point: WGS84 degrees and ``alt_m`` above mean sea level."""

    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0

    def __post_init__(self) -> None:
        _check_position("home", self.lat_deg, self.lon_deg)
        if not math.isfinite(self.alt_m):
            raise WaypointError("home", f"altitude must be finite, got {self.alt_m!r}")


@dataclass(frozen=True, slots=True)
class MissionPlan:
    """A mission with its fence and rally lists, as uploaded or written to a file."""

    mission: tuple[MissionItem, ...]
    fence: tuple[MissionItem, ...]
    rally: tuple[MissionItem, ...]
    home: Home
    cruise_speed_m_s: float
    flavour: Flavour = Flavour.PX4


@dataclass(frozen=True, slots=True)
class PlanSummary:
    """Figures a person checks before flying: ``path_length_m`` is horizontal (home, cells, back home on RTL);
    ``flight_time_s`` is climb + cruise legs + holds + descent."""

    items: int
    waypoints: int
    path_length_m: float
    flight_time_s: float


# -- validation --------------------------------------------------------------------------------------------
def _check_position(field: str, lat_deg: float, lon_deg: float) -> None:
    if not (math.isfinite(lat_deg) and math.isfinite(lon_deg)):
        raise WaypointError(field, f"coordinates must be finite, got ({lat_deg!r}, {lon_deg!r})")
    if not (-90.0 <= lat_deg <= 90.0 and -180.0 <= lon_deg <= 180.0):
        raise WaypointError(field, f"coordinates out of range: ({lat_deg}, {lon_deg})")


def _positive(field: str, value: float, upper: float) -> float:
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise WaypointError(field, f"must be a positive number, got {value!r}")
    if value > upper:
        raise WaypointError(field, f"must be at most {upper:g}, got {value:g}")
    return value


def _cells(grid: Grid, cells: Iterable[tuple[int, int]]) -> list[tuple[int, int]]:
    out: list[tuple[int, int]] = []
    for i, cell in enumerate(cells):
        try:
            row, col = (int(cell[0]), int(cell[1]))
        except (TypeError, ValueError, IndexError):
            raise WaypointError("path", f"cell {i} is not a (row, col) pair: {cell!r}") from None
        if not grid.contains(row, col):
            raise WaypointError("path", f"cell {i} {(row, col)} is outside the {grid.rows}x{grid.cols} grid")
        out.append((row, col))
    if not out:
        raise WaypointError("path", "is empty: a mission needs at least one cell")
    if len(out) > MAX_ITEMS - 5:
        raise WaypointError("path", f"has {len(out)} cells; a MAVLink mission holds at most {MAX_ITEMS} items")
    return out


def _acceptance(grid: Grid, acceptance_m: float | None) -> float:
    half = grid.cell_size_m / 2.0
    if acceptance_m is None:
        return grid.cell_size_m / 4.0
    value = float(acceptance_m)
    if not math.isfinite(value) or not 0.0 < value < half:
        raise WaypointError("acceptance_m", f"must be in (0, {half:g}) m (under half a cell), got {value!r}")
    return value


# -- items ---------------------------------------------------------------------------------------------------
def _renumber(items: Sequence[MissionItem], current_seq: int) -> tuple[MissionItem, ...]:
    return tuple(replace(it, seq=i, current=(i == current_seq)) for i, it in enumerate(items))


def _nav_items(grid: Grid, cells: list[tuple[int, int]], *, alt_m: float, speed_m_s: float, home: Home,
               flavour: Flavour, takeoff: bool, end: EndAction | None, hold_s: float,
               acceptance_m: float) -> tuple[MissionItem, ...]:
    rows = np.array([c[0] for c in cells])
    cols = np.array([c[1] for c in cells])
    lats, lons = grid.cell_center(rows, cols)
    nan = math.nan
    items: list[MissionItem] = []
    if flavour is Flavour.ARDUPILOT:
        items.append(MissionItem(seq=0, command=Cmd.NAV_WAYPOINT, frame=Frame.GLOBAL, lat_deg=home.lat_deg,
                                 lon_deg=home.lon_deg, alt_m=home.alt_m))
    if takeoff:
        items.append(MissionItem(seq=0, command=Cmd.NAV_TAKEOFF, frame=Frame.GLOBAL_RELATIVE_ALT, param4=nan,
                                 lat_deg=home.lat_deg, lon_deg=home.lon_deg, alt_m=alt_m))
    # param1 1 = ground speed, param3 -1 = throttle unchanged, param4 0 = absolute speed
    items.append(MissionItem(seq=0, command=Cmd.DO_CHANGE_SPEED, frame=Frame.MISSION, param1=1.0,
                             param2=speed_m_s, param3=-1.0, param4=0.0))
    for lat, lon in zip(lats.tolist(), lons.tolist()):
        items.append(MissionItem(seq=0, command=Cmd.NAV_WAYPOINT, frame=Frame.GLOBAL_RELATIVE_ALT, param1=hold_s,
                                 param2=acceptance_m, param3=0.0, param4=nan, lat_deg=lat, lon_deg=lon,
                                 alt_m=alt_m))
    if end is EndAction.RTL:
        items.append(MissionItem(seq=0, command=Cmd.NAV_RETURN_TO_LAUNCH, frame=Frame.MISSION))
    elif end is EndAction.LAND:
        items.append(MissionItem(seq=0, command=Cmd.NAV_LAND, frame=Frame.GLOBAL_RELATIVE_ALT, param4=nan,
                                 lat_deg=float(lats[-1]), lon_deg=float(lons[-1]), alt_m=0.0))
    return _renumber(items, 1 if flavour is Flavour.ARDUPILOT else 0)


def fence_items(grid: Grid, margin_m: float = DEFAULT_FENCE_MARGIN_M) -> tuple[MissionItem, ...]:
    """One inclusion polygon: the grid's outline grown by ``margin_m`` (4 vertices, mission_type FENCE)."""
    if not math.isfinite(margin_m) or margin_m < 0:
        raise WaypointError("fence_margin_m", f"must be a non-negative number, got {margin_m!r}")
    corners = grid.outline(margin_m)
    items = [MissionItem(seq=0, command=Cmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, frame=Frame.GLOBAL,
                         autocontinue=False, param1=float(len(corners)), lat_deg=lat, lon_deg=lon,
                         mission_type=MissionType.FENCE) for lat, lon in corners]
    return _renumber(items, 0)


def rally_items(home: Home, alt_m: float) -> tuple[MissionItem, ...]:
    """One rally point at home, ``alt_m`` relative to home (mission_type RALLY)."""
    return (MissionItem(seq=0, command=Cmd.NAV_RALLY_POINT, frame=Frame.GLOBAL_RELATIVE_ALT, current=True,
                        autocontinue=False, lat_deg=home.lat_deg, lon_deg=home.lon_deg, alt_m=alt_m,
                        mission_type=MissionType.RALLY),)


def default_home(grid: Grid, cell: tuple[int, int]) -> Home:
    """The centre of ``cell`` at the grid's origin altitude: a launch point that is always inside the fence."""
    lat, lon = grid.cell_center(cell[0], cell[1])
    return Home(float(lat), float(lon), grid.spec.origin_alt_m)


def _check_home_in_fence(grid: Grid, home: Home, margin_m: float) -> None:
    u, v = grid.latlon_to_uv(home.lat_deg, home.lon_deg)
    w, h = grid.cols * grid.cell_size_m, grid.rows * grid.cell_size_m
    if not (-margin_m <= float(u) <= w + margin_m and -margin_m <= float(v) <= h + margin_m):
        raise WaypointError("home", f"({home.lat_deg:.7f}, {home.lon_deg:.7f}) is outside the fence "
                                    f"(grid outline + {margin_m:g} m): the vehicle could not arm")


def build_plan(grid: Grid, path: Iterable[tuple[int, int]], *, alt_m: float, speed_m_s: float,
               home: Home | None = None, flavour: Flavour | str = Flavour.PX4,
               end: EndAction | str = EndAction.RTL, hold_s: float = DEFAULT_HOLD_S,
               acceptance_m: float | None = None, fence_margin_m: float = DEFAULT_FENCE_MARGIN_M,
               rally_alt_m: float | None = None, fence: Sequence[MissionItem] | None = None) -> MissionPlan:
    """The survey mission over ``path`` (cells ``(row, col)`` in flight order), its fence and rally point.

    ``fence`` replaces the grid's outline fence (e.g. a search area's, :func:`mavlink_io.geofence.area_fence_items`;
    the caller then checks home against it). ``home`` defaults to the centre of the first cell at the grid's
    origin altitude. Raises
    :class:`WaypointError` for an empty path, a cell off the grid, a non-finite or out-of-range number, an
    acceptance radius of half a cell or more, or a home outside the fence.
    """
    cells = _cells(grid, path)
    alt_m = _positive("alt_m", alt_m, MAX_ALT_M)
    speed_m_s = _positive("speed_m_s", speed_m_s, MAX_SPEED_M_S)
    flavour, end = Flavour(flavour), EndAction(end)
    if not math.isfinite(hold_s) or hold_s < 0:
        raise WaypointError("hold_s", f"must be a non-negative number, got {hold_s!r}")
    home = home if home is not None else default_home(grid, cells[0])
    if fence is None:
        fence = fence_items(grid, fence_margin_m)
        _check_home_in_fence(grid, home, fence_margin_m)
    mission = _nav_items(grid, cells, alt_m=alt_m, speed_m_s=speed_m_s, home=home, flavour=flavour, takeoff=True,
                         end=end, hold_s=float(hold_s), acceptance_m=_acceptance(grid, acceptance_m))
    rally = rally_items(home, alt_m if rally_alt_m is None else _positive("rally_alt_m", rally_alt_m, MAX_ALT_M))
    return MissionPlan(mission=mission, fence=tuple(fence), rally=rally, home=home, cruise_speed_m_s=speed_m_s,
                       flavour=flavour)


def leg_mission(grid: Grid, cells: Iterable[tuple[int, int]], *, alt_m: float, speed_m_s: float, home: Home,
                flavour: Flavour | str = Flavour.PX4, takeoff: bool = True, end: EndAction | str | None = None,
                hold_s: float = DEFAULT_HOLD_S, acceptance_m: float | None = None) -> list[MissionItem]:
    """One drone's leg (a few cells) for the running service: [home], [takeoff], speed, waypoints, [end].

    ``takeoff=False`` for a vehicle already in the air. With ``end=None`` the vehicle holds at the last cell
    (both autopilots loiter at the end of a mission) until the next leg is uploaded.
    """
    ordered = _cells(grid, cells)
    alt_m = _positive("alt_m", alt_m, MAX_ALT_M)
    speed_m_s = _positive("speed_m_s", speed_m_s, MAX_SPEED_M_S)
    if not math.isfinite(hold_s) or hold_s < 0:
        raise WaypointError("hold_s", f"must be a non-negative number, got {hold_s!r}")
    end_action = None if end is None else EndAction(end)
    return list(_nav_items(grid, ordered, alt_m=alt_m, speed_m_s=speed_m_s, home=home, flavour=Flavour(flavour),
                           takeoff=takeoff, end=end_action, hold_s=float(hold_s),
                           acceptance_m=_acceptance(grid, acceptance_m)))


# -- summary -------------------------------------------------------------------------------------------------
@cache
def _geod() -> Geod:
    return Geod(ellps="WGS84")


@dataclass(frozen=True, slots=True)
class TrackPoint:
    """A position the vehicle flies through: ``alt_m`` relative to home; ``speed_m_s`` is the cruise speed of
    the leg that arrives here and ``hold_s`` the time spent here; ``item`` is None for the start at home."""

    lat_deg: float
    lon_deg: float
    alt_m: float
    speed_m_s: float
    hold_s: float
    item: MissionItem | None


_ABSOLUTE_FRAMES = (Frame.GLOBAL, Frame.GLOBAL_INT)


def has_home_item(plan: MissionPlan) -> bool:
    """ArduPilot's item 0 is home: it is uploaded but not flown to."""
    first = plan.mission[0] if plan.mission else None
    return (plan.flavour is Flavour.ARDUPILOT and first is not None and first.command == Cmd.NAV_WAYPOINT
            and first.frame in _ABSOLUTE_FRAMES)


def relative_alt_m(item: MissionItem, home: Home) -> float:
    """The item's altitude relative to home (frames 0/5 are above mean sea level, the others relative)."""
    return item.alt_m - home.alt_m if item.frame in _ABSOLUTE_FRAMES else item.alt_m


def flight_track(plan: MissionPlan) -> list[TrackPoint]:
    """The positions flown, in order: home, the takeoff climb, every waypoint, the end (RTL: back over home,
    then down; land: down at the land position or where the vehicle is)."""
    home = plan.home
    speed = plan.cruise_speed_m_s
    here = TrackPoint(home.lat_deg, home.lon_deg, 0.0, speed, 0.0, None)
    out = [here]
    skip_first = has_home_item(plan)
    for i, it in enumerate(plan.mission):
        if i == 0 and skip_first:
            continue
        if it.command == Cmd.DO_CHANGE_SPEED and math.isfinite(it.param2) and it.param2 > 0:
            speed = float(it.param2)
            continue
        if it.command == Cmd.NAV_TAKEOFF:
            nxt = [TrackPoint(here.lat_deg, here.lon_deg, relative_alt_m(it, home), speed, 0.0, it)]
        elif it.command == Cmd.NAV_WAYPOINT:
            hold = float(it.param1) if math.isfinite(it.param1) and it.param1 > 0 else 0.0
            nxt = [TrackPoint(it.lat_deg, it.lon_deg, relative_alt_m(it, home), speed, hold, it)]
        elif it.command == Cmd.NAV_RETURN_TO_LAUNCH:
            nxt = [TrackPoint(home.lat_deg, home.lon_deg, here.alt_m, speed, 0.0, it),
                   TrackPoint(home.lat_deg, home.lon_deg, 0.0, speed, 0.0, it)]
        elif it.command == Cmd.NAV_LAND:
            lat, lon = (it.lat_deg, it.lon_deg) if (it.lat_deg, it.lon_deg) != (0.0, 0.0) else \
                (here.lat_deg, here.lon_deg)
            nxt = [TrackPoint(lat, lon, here.alt_m, speed, 0.0, it), TrackPoint(lat, lon, 0.0, speed, 0.0, it)]
        else:
            continue
        out.extend(nxt)
        here = out[-1]
    return out


def _leg_times(track: list[TrackPoint], climb_m_s: float, descent_m_s: float
               ) -> list[tuple[TrackPoint, float, float]]:
    """Each leg of ``track`` as (its end point, horizontal metres, seconds: cruise + climb/descent + hold)."""
    if len(track) < 2:
        return []
    lats = np.array([p.lat_deg for p in track])
    lons = np.array([p.lon_deg for p in track])
    dist = np.asarray(_geod().inv(lons[:-1], lats[:-1], lons[1:], lats[1:])[2], dtype=np.float64)
    out = []
    for d, a, b in zip(dist.tolist(), track, track[1:]):
        climb = b.alt_m - a.alt_m
        out.append((b, d, d / b.speed_m_s + (climb / climb_m_s if climb > 0 else -climb / descent_m_s) + b.hold_s))
    return out


def remaining_time_s(plan: MissionPlan, current_seq: int, *, climb_m_s: float = DEFAULT_CLIMB_M_S,
                     descent_m_s: float = DEFAULT_DESCENT_M_S) -> float:
    """Estimated seconds left while the vehicle flies towards item ``current_seq``: every leg that ends at that
    item or a later one (the same figures as :func:`summarize`)."""
    return sum(t for end, _, t in _leg_times(flight_track(plan), climb_m_s, descent_m_s)
               if end.item is not None and end.item.seq >= current_seq)


def summarize(plan: MissionPlan, *, climb_m_s: float = DEFAULT_CLIMB_M_S,
              descent_m_s: float = DEFAULT_DESCENT_M_S) -> PlanSummary:
    """Item count, horizontal path length and estimated flight time, read from the items themselves (so a plan
    read back from a file gives the same figures): every leg of :func:`flight_track` at its cruise speed, every
    hold, and vertical legs (takeoff climb, final descent) at ``climb_m_s``/``descent_m_s``.
    """
    track = flight_track(plan)
    legs = _leg_times(track, climb_m_s, descent_m_s)
    length_m = sum(d for _, d, _ in legs)
    time_s = sum(t for _, _, t in legs)
    waypoints = sum(1 for p in track if p.item is not None and p.item.command == Cmd.NAV_WAYPOINT)
    return PlanSummary(items=len(plan.mission), waypoints=waypoints, path_length_m=length_m, flight_time_s=time_s)


__all__ = [
    "EndAction",
    "Flavour",
    "Home",
    "MissionPlan",
    "PlanSummary",
    "TrackPoint",
    "WaypointError",
    "build_plan",
    "default_home",
    "fence_items",
    "flight_track",
    "has_home_item",
    "leg_mission",
    "rally_items",
    "relative_alt_m",
    "remaining_time_s",
    "summarize",
]
