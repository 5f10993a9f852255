"""A search area as a MAVLink geofence: the area's polygons as inclusion fences, its holes and no-go zones as
exclusion fences (``MAV_CMD_NAV_FENCE_*`` items, mission_type FENCE), and the checks an autopilot makes.

Items, in order: for each polygon of the area, its outer ring as ``NAV_FENCE_POLYGON_VERTEX_INCLUSION``
(param1 = vertex count, param2 = the inclusion group, as ArduPilot numbers them; one group per part, so the
vehicle may be in any part), then its holes as ``..._VERTEX_EXCLUSION``; then each no-go polygon as exclusion
vertices and each no-go circle as one ``NAV_FENCE_CIRCLE_EXCLUSION`` (param1 = radius in metres). Rings are
sent without their closing vertex.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon

from mavlink_io.files._common import polygon_rings
from mavlink_io.items import Cmd, Frame, MissionItem, MissionType
from mission.area import SearchArea
from mission.grid import Grid


def _vertices(ring: Sequence[tuple[float, float]], command: Cmd, group: int = 0) -> list[MissionItem]:
    open_ring = list(ring[:-1]) if len(ring) > 1 and ring[0] == ring[-1] else list(ring)
    return [MissionItem(seq=0, command=command, frame=Frame.GLOBAL, autocontinue=False,
                        param1=float(len(open_ring)), param2=float(group), lat_deg=float(lat), lon_deg=float(lon),
                        mission_type=MissionType.FENCE) for lon, lat in open_ring]


def area_fence_items(area: SearchArea) -> tuple[MissionItem, ...]:
    """The area and its no-go zones as fence items (see the module docstring), numbered from 0."""
    items: list[MissionItem] = []
    for group, poly in enumerate(area.spec.polygons):
        items += _vertices(poly[0], Cmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, group)
        for hole in poly[1:]:
            items += _vertices(hole, Cmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION)
    for zone in area.spec.no_go:
        if zone.is_circle:
            assert zone.center_lat_deg is not None and zone.center_lon_deg is not None and zone.radius_m is not None
            items.append(MissionItem(seq=0, command=Cmd.NAV_FENCE_CIRCLE_EXCLUSION, frame=Frame.GLOBAL,
                                     autocontinue=False, param1=float(zone.radius_m), lat_deg=zone.center_lat_deg,
                                     lon_deg=zone.center_lon_deg, mission_type=MissionType.FENCE))
            continue
        for poly in zone.polygons:
            items += _vertices(poly[0], Cmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION)
    return tuple(replace(it, seq=i, current=i == 0) for i, it in enumerate(items))


def fence_problem(grid: Grid, fence: Sequence[MissionItem],
                  track: Sequence[tuple[float, float]]) -> str | None:
    """Why an autopilot would refuse to fly ``track`` (``(lat_deg, lon_deg)`` in flight order, home first)
    inside ``fence``, or None: a point outside every inclusion polygon, or a straight flight between two points
    that enters an exclusion polygon or circle. Measured in ``grid``'s plane."""
    include: list[Polygon] = []
    exclude: list[shapely.geometry.base.BaseGeometry] = []
    for inclusion, ring in polygon_rings(fence):
        u, v = grid.latlon_to_uv(np.array([p[0] for p in ring]), np.array([p[1] for p in ring]))
        (include if inclusion else exclude).append(Polygon(np.column_stack([u, v])))
    for it in fence:
        if it.command == Cmd.NAV_FENCE_CIRCLE_EXCLUSION:
            u, v = grid.latlon_to_uv(it.lat_deg, it.lon_deg)
            exclude.append(Point(float(u), float(v)).buffer(float(it.param1), quad_segs=32))
    if not track:
        return None
    u, v = grid.latlon_to_uv(np.array([p[0] for p in track]), np.array([p[1] for p in track]))
    points = list(zip(u.tolist(), v.tolist()))
    if include:
        for k, (pu, pv) in enumerate(points):
            if not any(poly.covers(Point(pu, pv)) for poly in include):
                lat, lon = track[k]
                return f"point {k} ({lat:.7f}, {lon:.7f}) is outside the inclusion fence"
    for k in range(len(points)):
        seg = LineString(points[k:k + 2]) if k + 1 < len(points) else Point(points[k])
        for zone in exclude:
            if seg.intersects(zone) and not seg.touches(zone):
                return (f"the flight from point {k} to point {k + 1} crosses an exclusion fence" if k + 1 < len(points)
                        else f"point {k} is inside an exclusion fence")
    return None


__all__ = ["area_fence_items", "fence_problem"]
