"""The check an autopilot makes before it takes a mission: every waypoint inside the inclusion fence (when there
is one) and no straight flight between two consecutive positions (home first) through an exclusion fence.

Positions are local metres ``(north, east)`` of the vehicle's frame (:class:`~sim_vehicle.flight.Fence`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from shapely.geometry import LineString, Point, Polygon

from sim_vehicle.flight import Fence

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
