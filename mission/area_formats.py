"""Search areas from the files operators draw them in: GeoJSON, KML (Google Earth, CalTopo) and QGroundControl
``.plan`` (the polygon of a Survey item, else the geofence's inclusion polygons).

:func:`parse_area` takes a document (a parsed JSON object, or KML text) and returns the area as a GeoJSON
geometry plus the no-go zones the document itself carries (a ``.plan``'s exclusion polygons and circles).
:func:`load_area` reads a file. Errors are :class:`SpecError` naming ``area`` (or the given field).
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

from mission.errors import SpecError
from mission.geometry import LonLatPolygon, polygons_of, to_geojson

#: A parsed area document: the area's GeoJSON geometry and its no-go zones (as accepted by ``NoGoZone.parse``).
AreaDocument = tuple[dict[str, Any], list[dict[str, Any]]]
MAX_FILE_BYTES = 20_000_000


def _kml_coords(field: str, text: str | None) -> list[list[float]]:
    out: list[list[float]] = []
    for token in (text or "").split():
        parts = token.split(",")
        try:
            out.append([float(parts[0]), float(parts[1])])
        except (IndexError, ValueError):
            raise SpecError(field, f"bad KML coordinate {token!r} (expected lon,lat[,alt])") from None
    return out


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def kml_polygons(text: str, field: str = "area") -> list[LonLatPolygon]:
    """Every ``Polygon`` of a KML document (any namespace, any nesting), holes from ``innerBoundaryIs``."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise SpecError(field, f"is not valid KML: {exc}") from None
    polygons: list[Any] = []
    for el in root.iter():
        if _local(el.tag) != "Polygon":
            continue
        outer: list[list[float]] = []
        holes: list[list[list[float]]] = []
        for boundary in el:
            name = _local(boundary.tag)
            if name not in ("outerBoundaryIs", "innerBoundaryIs"):
                continue
            coords = next((c for c in boundary.iter() if _local(c.tag) == "coordinates"), None)
            ring = _kml_coords(field, coords.text if coords is not None else "")
            if name == "outerBoundaryIs":
                outer = ring
            else:
                holes.append(ring)
        if not outer:
            raise SpecError(field, "a KML Polygon has no outerBoundaryIs ring")
        polygons.append([outer, *holes])
    if not polygons:
        raise SpecError(field, "the KML document holds no Polygon")
    return polygons_of(field, {"type": "MultiPolygon", "coordinates": polygons})


def _latlon_ring(field: str, points: Any) -> list[list[float]]:
    if not isinstance(points, list):
        raise SpecError(field, "a .plan polygon must be a list of [lat, lon] points")
    try:
        return [[float(p[1]), float(p[0])] for p in points]  # .plan stores [lat, lon]
    except (TypeError, ValueError, IndexError):
        raise SpecError(field, "a .plan polygon must be a list of [lat, lon] points") from None


def _dict(value: Any) -> dict[str, Any]:
    return value if isinstance(value, dict) else {}


def _list(value: Any) -> list[Any]:
    return value if isinstance(value, list) else []


def plan_area(doc: dict[str, Any], field: str = "area") -> AreaDocument:
    """The area of a QGC ``.plan``: its Survey items' polygons (else its inclusion fence polygons), and its
    exclusion polygons and circles as no-go zones."""
    mission = _dict(doc.get("mission"))
    items = _list(mission.get("items"))
    surveys = [it.get("polygon") for it in items
               if isinstance(it, dict) and it.get("type") == "ComplexItem" and it.get("polygon")]
    fence = _dict(doc.get("geoFence"))
    polys = [p for p in _list(fence.get("polygons")) if isinstance(p, dict)]
    rings = [_latlon_ring(field, s) for s in surveys if s]
    if not rings:
        rings = [_latlon_ring(field, p.get("polygon")) for p in polys if p.get("inclusion", True)]
    if not rings:
        raise SpecError(field, "the .plan has no Survey polygon and no inclusion fence polygon")
    area = to_geojson(polygons_of(field, {"type": "MultiPolygon", "coordinates": [[r] for r in rings]}))
    no_go: list[dict[str, Any]] = [{"type": "Polygon", "coordinates": [_latlon_ring(field, p.get("polygon"))]}
                                   for p in polys if not p.get("inclusion", True)]
    for c in _list(fence.get("circles")):
        if isinstance(c, dict) and not c.get("inclusion", True):
            circle = _dict(c.get("circle"))
            centre = circle.get("center")
            if not isinstance(centre, list) or len(centre) != 2:
                raise SpecError(field, "a .plan fence circle needs a center [lat, lon]")
            no_go.append({"circle": {"lat_deg": centre[0], "lon_deg": centre[1], "radius_m": circle.get("radius")}})
    return area, no_go


def parse_area(document: Any, field: str = "area") -> AreaDocument:
    """An area from a GeoJSON object, a ``.plan`` object (``"fileType": "Plan"``), or KML text."""
    if isinstance(document, str):
        text = document.lstrip()
        if text.startswith("<"):
            return to_geojson(kml_polygons(text, field)), []
        try:
            document = json.loads(text)
        except json.JSONDecodeError as exc:
            raise SpecError(field, f"is neither KML nor JSON: line {exc.lineno}: {exc.msg}") from None
    if isinstance(document, dict) and document.get("fileType") == "Plan":
        return plan_area(document, field)
    return to_geojson(polygons_of(field, document)), []


def load_area(path: str | Path, field: str = "area") -> AreaDocument:
    """:func:`parse_area` of a file (``.geojson``/``.json``, ``.kml``, ``.plan``)."""
    p = Path(path)
    try:
        if p.stat().st_size > MAX_FILE_BYTES:
            raise SpecError(field, f"{path} is larger than {MAX_FILE_BYTES // 1_000_000} MB")
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SpecError(field, f"file not found: {path}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(field, f"cannot read {path}: {type(exc).__name__}") from None
    return parse_area(text, field)


__all__ = ["AreaDocument", "kml_polygons", "load_area", "parse_area", "plan_area"]
