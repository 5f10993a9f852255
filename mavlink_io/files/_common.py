"""What every writer checks before it writes, and what every reader does after it reads."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

from mavlink_io.files.errors import MissionFileError
from mission.geometry import circle_ring
from mavlink_io.items import Cmd, MissionItem
from mavlink_io.waypoints import Flavour, MissionPlan

#: Cruise speed assumed for a file that states none (no DO_CHANGE_SPEED, no cruiseSpeed).
DEFAULT_CRUISE_M_S = 5.0


def check_writable(path: str | Path, plan: MissionPlan) -> None:
    """Refuse a plan no autopilot could fly: empty mission, non-finite positions or speed."""
    if not plan.mission:
        raise MissionFileError(path, "the mission has no items")
    if not math.isfinite(plan.cruise_speed_m_s) or plan.cruise_speed_m_s <= 0:
        raise MissionFileError(path, f"cruise speed must be a positive number, got {plan.cruise_speed_m_s!r}")
    for name, value in (("lat_deg", plan.home.lat_deg), ("lon_deg", plan.home.lon_deg), ("alt_m", plan.home.alt_m)):
        if not math.isfinite(value):
            raise MissionFileError(path, f"home {name} is not finite ({value!r})")
    for kind, items in (("mission", plan.mission), ("fence", plan.fence), ("rally", plan.rally)):
        for it in items:
            for name in ("lat_deg", "lon_deg", "alt_m"):
                if not math.isfinite(getattr(it, name)):
                    raise MissionFileError(path, f"{kind} item {it.seq}: {name} is not finite ({getattr(it, name)!r})")


def renumber(items: Sequence[MissionItem], current_seq: int) -> tuple[MissionItem, ...]:
    """Sequence numbers 0..n-1 and exactly one ``current`` (at ``current_seq``, clipped to the list)."""
    current_seq = min(current_seq, len(items) - 1)
    return tuple(replace(it, seq=i, current=(i == current_seq)) for i, it in enumerate(items))


def mission_current_seq(flavour: Flavour) -> int:
    """Where a mission starts: after ArduPilot's home item, else at the first item."""
    return 1 if flavour is Flavour.ARDUPILOT else 0


def cruise_speed_of(items: Sequence[MissionItem], fallback: float = DEFAULT_CRUISE_M_S) -> float:
    for it in items:
        if it.command == Cmd.DO_CHANGE_SPEED and math.isfinite(it.param2) and it.param2 > 0:
            return float(it.param2)
    return fallback


def fence_rings(plan: MissionPlan) -> list[tuple[bool, list[tuple[float, float]]]]:
    """Fence polygons as ``(inclusion, [(lat_deg, lon_deg)])``, from consecutive vertex items."""
    return polygon_rings(plan.fence)


def polygon_rings(fence: Sequence[MissionItem]) -> list[tuple[bool, list[tuple[float, float]]]]:
    """:func:`fence_rings` of a list of fence items."""
    rings: list[tuple[bool, list[tuple[float, float]]]] = []
    i = 0
    while i < len(fence):
        it = fence[i]
        if it.command in (Cmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, Cmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION):
            n = max(int(it.param1), 1)
            rings.append((it.command == Cmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                          [(v.lat_deg, v.lon_deg) for v in fence[i:i + n]]))
            i += n
        else:
            i += 1
    return rings


def fence_circles(fence: Sequence[MissionItem]) -> list[tuple[bool, float, float, float]]:
    """Fence circles as ``(inclusion, lat_deg, lon_deg, radius_m)``."""
    return [(it.command == Cmd.NAV_FENCE_CIRCLE_INCLUSION, it.lat_deg, it.lon_deg, float(it.param1)) for it in fence
            if it.command in (Cmd.NAV_FENCE_CIRCLE_INCLUSION, Cmd.NAV_FENCE_CIRCLE_EXCLUSION)]


def circle_latlon(lat_deg: float, lon_deg: float, radius_m: float) -> list[tuple[float, float]]:
    """A fence circle as a 64-vertex ring of ``(lat_deg, lon_deg)`` (for formats without circles)."""
    return [(lat, lon) for lon, lat in circle_ring(lat_deg, lon_deg, radius_m)[:-1]]
