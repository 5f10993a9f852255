"""KML 2.2 export of a plan, for Google Earth and most GIS tools (writer only).

A ``Document`` with folders: ``Path`` (one ``LineString`` placemark through home, the waypoints and the end,
its description holding the summary figures), ``Waypoints`` (a ``Point`` placemark per waypoint, named by seq),
``Fence`` (a ``Polygon`` per fence polygon, a 64-gon per fence circle) and ``Rally``; plus a ``Home`` placemark.
Coordinates are ``lon,lat,alt`` with ``altitudeMode`` ``relativeToGround`` (altitudes are relative to home).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from mavlink_io.files._common import check_writable, circle_latlon, fence_circles, fence_rings
from mavlink_io.items import Cmd
from mavlink_io.waypoints import MissionPlan, flight_track, summarize

KML_NS = "http://www.opengis.net/kml/2.2"


def _sub(parent: ET.Element, tag: str, text: str | None = None) -> ET.Element:
    el = ET.SubElement(parent, f"{{{KML_NS}}}{tag}")
    if text is not None:
        el.text = text
    return el


def _coords(points: list[tuple[float, float, float]]) -> str:
    return " ".join(f"{lon!r},{lat!r},{alt!r}" for lat, lon, alt in points)


def _placemark(parent: ET.Element, name: str, description: str | None = None) -> ET.Element:
    pm = _sub(parent, "Placemark")
    _sub(pm, "name", name)
    if description:
        _sub(pm, "description", description)
    return pm


def plan_to_kml(plan: MissionPlan, path: str | Path = "<kml>") -> bytes:
    check_writable(path, plan)
    ET.register_namespace("", KML_NS)
    s = summarize(plan)
    root = ET.Element(f"{{{KML_NS}}}kml")
    doc = _sub(root, "Document")
    _sub(doc, "name", "MARS mission")
    summary = (f"{s.items} items, {s.waypoints} waypoints, path {s.path_length_m:.1f} m, "
               f"est. flight time {s.flight_time_s:.0f} s, cruise {plan.cruise_speed_m_s:g} m/s, "
               f"{plan.flavour.value}")
    _sub(doc, "description", summary)

    home = _placemark(doc, "Home", f"altitude {plan.home.alt_m:g} m above mean sea level")
    _sub(_sub(home, "Point"), "coordinates", _coords([(plan.home.lat_deg, plan.home.lon_deg, 0.0)]))

    folder = _sub(doc, "Folder")
    _sub(folder, "name", "Path")
    track = flight_track(plan)
    line = _sub(_placemark(folder, "Flight path", summary), "LineString")
    _sub(line, "altitudeMode", "relativeToGround")
    _sub(line, "coordinates", _coords([(p.lat_deg, p.lon_deg, p.alt_m) for p in track]))

    folder = _sub(doc, "Folder")
    _sub(folder, "name", "Waypoints")
    for p in track:
        it = p.item
        if it is None or it.command != Cmd.NAV_WAYPOINT:
            continue
        pm = _placemark(folder, f"WP {it.seq}", f"hold {it.param1:g} s, acceptance {it.param2:g} m")
        point = _sub(pm, "Point")
        _sub(point, "altitudeMode", "relativeToGround")
        _sub(point, "coordinates", _coords([(p.lat_deg, p.lon_deg, p.alt_m)]))

    folder = _sub(doc, "Folder")
    _sub(folder, "name", "Fence")
    circles = [(inc, circle_latlon(lat, lon, r)) for inc, lat, lon, r in fence_circles(plan.fence)]
    for k, (inclusion, ring) in enumerate([*fence_rings(plan), *circles]):
        pm = _placemark(folder, f"Fence {k} ({'inclusion' if inclusion else 'exclusion'})")
        poly = _sub(pm, "Polygon")
        _sub(poly, "altitudeMode", "clampToGround")
        closed = [(lat, lon, 0.0) for lat, lon in ring + ring[:1]]
        _sub(_sub(_sub(poly, "outerBoundaryIs"), "LinearRing"), "coordinates", _coords(closed))

    folder = _sub(doc, "Folder")
    _sub(folder, "name", "Rally")
    for r in plan.rally:
        point = _sub(_placemark(folder, f"Rally {r.seq}"), "Point")
        _sub(point, "altitudeMode", "relativeToGround")
        _sub(point, "coordinates", _coords([(r.lat_deg, r.lon_deg, r.alt_m)]))
    ET.indent(root)
    out: bytes = ET.tostring(root, encoding="utf-8", xml_declaration=True)
    return out


def write_kml(path: str | Path, plan: MissionPlan) -> None:
    Path(path).write_bytes(plan_to_kml(plan, path) + b"\n")
