"""The simulated autopilot's geofence: its shape from the fence list's items (local metres ``(north, east)`` of
the vehicle's frame), the breach test flown every step, and the check it makes before it takes a mission: every
waypoint inside the inclusion fence (when there is one) and no straight flight between two consecutive positions
(the start first) through an exclusion fence.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from shapely.geometry import LineString, Point, Polygon

from mavlink_io.enums import FENCE_CIRCLE_COMMANDS, FENCE_POLYGON_COMMANDS, MavCmd
from mavlink_io.items import MissionItem
from sim_vehicle.kinematics import LocalFrame


@dataclass(frozen=True, slots=True)
class Fence:
    """Geofence in local metres: inclusion/exclusion polygons (lists of (north, east)) and circles."""

    include_polygons: tuple[tuple[tuple[float, float], ...], ...] = ()
    exclude_polygons: tuple[tuple[tuple[float, float], ...], ...] = ()
    include_circles: tuple[tuple[float, float, float], ...] = ()
    exclude_circles: tuple[tuple[float, float, float], ...] = ()

    @property
    def empty(self) -> bool:
        return not (self.include_polygons or self.exclude_polygons or self.include_circles or self.exclude_circles)

    def breached(self, north_m: float, east_m: float) -> bool:
        if self.empty:
            return False
        inside_any = [(_in_polygon(north_m, east_m, p)) for p in self.include_polygons]
        inside_any += [math.hypot(north_m - n, east_m - e) <= r for n, e, r in self.include_circles]
        if inside_any and not any(inside_any):
            return True
        if any(_in_polygon(north_m, east_m, p) for p in self.exclude_polygons):
            return True
        return any(math.hypot(north_m - n, east_m - e) < r for n, e, r in self.exclude_circles)


def _in_polygon(y: float, x: float, poly: tuple[tuple[float, float], ...]) -> bool:
    inside = False
    n = len(poly)
    for i in range(n):
        y1, x1 = poly[i]
        y2, x2 = poly[(i + 1) % n]
        if (y1 > y) != (y2 > y) and x < (x2 - x1) * (y - y1) / (y2 - y1) + x1:
            inside = not inside
    return inside


def fence_from_items(frame: LocalFrame, items: list[MissionItem]) -> Fence:
    """Fence items (MAV_CMD_NAV_FENCE_*: polygon vertices grouped by their vertex count in param1)."""
    inc_p: list[tuple[tuple[float, float], ...]] = []
    exc_p: list[tuple[tuple[float, float], ...]] = []
    inc_c: list[tuple[float, float, float]] = []
    exc_c: list[tuple[float, float, float]] = []
    i = 0
    while i < len(items):
        it = items[i]
        n, e, _ = frame.to_local(it.lat_deg, it.lon_deg)
        if it.command in FENCE_POLYGON_COMMANDS:
            count = max(3, int(it.param1))
            verts = []
            for vert in items[i:i + count]:
                vn, ve, _ = frame.to_local(vert.lat_deg, vert.lon_deg)
                verts.append((vn, ve))
            (inc_p if it.command == MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION else exc_p).append(tuple(verts))
            i += count
            continue
        if it.command in FENCE_CIRCLE_COMMANDS:
            (inc_c if it.command == MavCmd.NAV_FENCE_CIRCLE_INCLUSION else exc_c).append((n, e, float(it.param1)))
        i += 1
    return Fence(tuple(inc_p), tuple(exc_p), tuple(inc_c), tuple(exc_c))


Position = tuple[float, float]


def mission_problem(fence: Fence, home: Position, positions: Sequence[Position]) -> str | None:
    """Why the vehicle refuses to fly ``positions`` from ``home`` inside ``fence``, or None when it may."""
    if fence.empty or not positions:
        return None
    include = [Polygon([(e, n) for n, e in p]) for p in fence.include_polygons]
    include += [Point(e, n).buffer(r, quad_segs=32) for n, e, r in fence.include_circles]
    exclude = [Polygon([(e, n) for n, e in p]) for p in fence.exclude_polygons]
    exclude += [Point(e, n).buffer(r, quad_segs=32) for n, e, r in fence.exclude_circles]
    if include:
        for k, (n, e) in enumerate(positions):
            if not any(zone.covers(Point(e, n)) for zone in include):
                return f"waypoint {k} outside the inclusion fence"
    track = [home, *positions]
    for k in range(len(track) - 1):
        (n1, e1), (n2, e2) = track[k], track[k + 1]
        seg = Point(e1, n1) if math.isclose(n1, n2) and math.isclose(e1, e2) else LineString([(e1, n1), (e2, n2)])
        for zone in exclude:
            if seg.intersects(zone) and not seg.touches(zone):
                return f"path to waypoint {k} crosses an exclusion fence"
    return None
