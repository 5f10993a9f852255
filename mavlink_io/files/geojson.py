"""GeoJSON (RFC 7946) export of a plan, for GIS tools and web maps (writer only).

One ``FeatureCollection``; each feature's ``properties.kind`` says what it is:

- ``path``: a ``LineString`` through home, takeoff, every waypoint and the end (home again after RTL), with the
  plan's summary figures (``items``, ``waypoints``, ``path_length_m``, ``flight_time_s``, ``cruise_speed_m_s``,
  ``flavour``);
- ``home``: a ``Point`` (``alt_amsl_m``);
- ``waypoint``: a ``Point`` per mission item with a position (``seq``, ``command``, ``index`` among the
  waypoints, ``alt_m``, ``hold_s``, ``acceptance_m``);
- ``fence``: a ``Polygon`` per fence polygon (``inclusion``), exterior ring counter-clockwise and closed; a fence
  circle as a 64-vertex ``Polygon`` with ``shape: "circle"``, ``center`` ``[lon, lat]`` and ``radius_m``;
- ``rally``: a ``Point`` per rally point.

Positions are ``[lon, lat, alt]`` with altitude in metres relative to home (``altitude_reference`` in the
collection's properties).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from mavlink_io.files._common import check_writable, circle_latlon, fence_circles, fence_rings
from mavlink_io.items import Cmd
from mavlink_io.waypoints import MissionPlan, flight_track, summarize


def _feature(geometry: dict[str, Any], **properties: Any) -> dict[str, Any]:
    return {"type": "Feature", "geometry": geometry, "properties": properties}


def _ccw_ring(latlon: list[tuple[float, float]]) -> list[list[float]]:
    ring = [[lon, lat] for lat, lon in latlon]
    area2 = sum(a[0] * b[1] - b[0] * a[1] for a, b in zip(ring, ring[1:] + ring[:1]))
    if area2 < 0:  # clockwise: RFC 7946 wants exterior rings counter-clockwise
        ring.reverse()
    return ring + [ring[0]]


def _num(value: float) -> float | None:
    return None if math.isnan(value) else value


def plan_to_geojson(plan: MissionPlan, path: str | Path = "<geojson>") -> dict[str, Any]:
    check_writable(path, plan)
    s = summarize(plan)
    track = flight_track(plan)
    features = [
        _feature({"type": "LineString", "coordinates": [[p.lon_deg, p.lat_deg, p.alt_m] for p in track]},
                 kind="path", items=s.items, waypoints=s.waypoints, path_length_m=round(s.path_length_m, 3),
                 flight_time_s=round(s.flight_time_s, 3), cruise_speed_m_s=plan.cruise_speed_m_s,
                 flavour=plan.flavour.value),
        _feature({"type": "Point", "coordinates": [plan.home.lon_deg, plan.home.lat_deg, 0.0]}, kind="home",
                 alt_amsl_m=plan.home.alt_m),
    ]
    waypoints = [p for p in track if p.item is not None and p.item.command == Cmd.NAV_WAYPOINT]
    for index, p in enumerate(waypoints):
        it = p.item
        assert it is not None
        features.append(_feature({"type": "Point", "coordinates": [p.lon_deg, p.lat_deg, p.alt_m]},
                                 kind="waypoint", seq=it.seq, command=int(it.command), index=index,
                                 alt_m=p.alt_m, hold_s=_num(it.param1), acceptance_m=_num(it.param2)))
    for inclusion, ring in fence_rings(plan):
        features.append(_feature({"type": "Polygon", "coordinates": [_ccw_ring(ring)]}, kind="fence",
                                 inclusion=inclusion))
    for inclusion, lat, lon, radius in fence_circles(plan.fence):
        features.append(_feature({"type": "Polygon", "coordinates": [_ccw_ring(circle_latlon(lat, lon, radius))]},
                                 kind="fence", inclusion=inclusion, shape="circle", center=[lon, lat],
                                 radius_m=radius))
    for r in plan.rally:
        features.append(_feature({"type": "Point", "coordinates": [r.lon_deg, r.lat_deg, r.alt_m]}, kind="rally",
                                 seq=r.seq, alt_m=r.alt_m))
    return {"type": "FeatureCollection", "properties": {"generator": "MARS", "altitude_reference": "home"},
            "features": features}


def write_geojson(path: str | Path, plan: MissionPlan) -> None:
    doc = plan_to_geojson(plan, path)
    Path(path).write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n", encoding="utf-8")
