"""Polygons on the Earth: GeoJSON geometries checked, measured geodesically, and laid on a grid's plane.

Geometries come in as GeoJSON (RFC 7946: ``[lon, lat]`` positions, rings closed) and are turned into shapely
polygons in a :class:`~mission.grid.Grid`'s local plane, metres ``(u, v)`` from its origin (``u`` along columns,
``v`` along rows), through the grid's own projection: so a mask computed here agrees with every other
conversion of that grid. Nothing here does I/O.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
import shapely
from pyproj import Geod
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from mission.errors import SpecError
from mission.grid import Grid

BoolArray = npt.NDArray[np.bool_]
LonLatRing = list[tuple[float, float]]
#: A polygon as GeoJSON coordinates: ``[outer ring, *holes]``, each a closed list of ``(lon_deg, lat_deg)``.
LonLatPolygon = list[LonLatRing]
_GEOD = Geod(ellps="WGS84")
#: Vertices of the polygon that approximates a circular no-go zone.
CIRCLE_VERTICES = 64
#: Most vertices accepted in one geometry (a hand-drawn area has tens to a few thousands).
MAX_VERTICES = 100_000


def _position(field: str, value: Any) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) < 2:
        raise SpecError(field, f"a position must be [lon, lat], got {value!r}")
    try:
        lon, lat = float(value[0]), float(value[1])
    except (TypeError, ValueError):
        raise SpecError(field, f"a position must be two numbers [lon, lat], got {value!r}") from None
    if not (math.isfinite(lon) and math.isfinite(lat)):
        raise SpecError(field, f"a position must be finite, got {value!r}")
    if not -90.0 <= lat <= 90.0:
        raise SpecError(field, f"latitude {lat} is outside [-90, 90] (GeoJSON positions are [lon, lat]; "
                               "were they swapped?)")
    if not -180.0 <= lon <= 180.0:
        raise SpecError(field, f"longitude {lon} is outside [-180, 180]")
    return lon, lat


def _ring(field: str, value: Any) -> LonLatRing:
    if not isinstance(value, (list, tuple)):
        raise SpecError(field, f"a ring must be a list of positions, got {type(value).__name__}")
    ring = [_position(field, p) for p in value]
    if ring and ring[0] != ring[-1]:
        ring.append(ring[0])  # GeoJSON rings are closed; KML and QGC polygons often are not
    if len(ring) < 4:
        raise SpecError(field, f"a ring needs at least 3 distinct vertices, got {max(len(ring) - 1, 0)}")
    for (lon1, _), (lon2, _) in itertools.pairwise(ring):
        if abs(lon2 - lon1) > 180.0:
            raise SpecError(field, "the polygon crosses the antimeridian (an edge spans more than 180 degrees of "
                                   "longitude); split it at 180 degrees into a MultiPolygon of two parts")
    return ring


def polygons_of(field: str, geometry: Any) -> list[LonLatPolygon]:
    """The polygons of a GeoJSON Polygon, MultiPolygon, Feature or FeatureCollection (of those), checked.

    Raises :class:`SpecError` naming ``field`` for anything else: wrong type, bad positions, open or degenerate
    rings, an antimeridian crossing, too many vertices.
    """
    if not isinstance(geometry, dict):
        raise SpecError(field, f"must be a GeoJSON object, got {type(geometry).__name__}")
    kind = geometry.get("type")
    if kind == "Feature":
        return polygons_of(field, geometry.get("geometry"))
    if kind == "FeatureCollection":
        features = geometry.get("features")
        if not isinstance(features, list) or not features:
            raise SpecError(field, "a FeatureCollection needs a non-empty 'features' list")
        return [p for f in features for p in polygons_of(field, f)]
    coords = geometry.get("coordinates")
    if kind == "Polygon":
        parts = [coords]
    elif kind == "MultiPolygon":
        if not isinstance(coords, list) or not coords:
            raise SpecError(field, "a MultiPolygon needs a non-empty list of polygons")
        parts = coords
    else:
        raise SpecError(field, f"must be a GeoJSON Polygon or MultiPolygon, got type {kind!r}")
    out: list[LonLatPolygon] = []
    for part in parts:
        if not isinstance(part, list) or not part:
            raise SpecError(field, "a polygon needs an outer ring")
        out.append([_ring(field, ring) for ring in part])
    if sum(len(r) for p in out for r in p) > MAX_VERTICES:
        raise SpecError(field, f"more than {MAX_VERTICES} vertices")
    return out


def to_geojson(polygons: Sequence[LonLatPolygon]) -> dict[str, Any]:
    """A canonical GeoJSON geometry: a Polygon for one part, else a MultiPolygon; positions as lists."""
    parts = [[[list(p) for p in ring] for ring in poly] for poly in polygons]
    if len(parts) == 1:
        return {"type": "Polygon", "coordinates": parts[0]}
    return {"type": "MultiPolygon", "coordinates": parts}


def geodesic_area_m2(polygons: Sequence[LonLatPolygon]) -> float:
    """Area on the WGS84 ellipsoid (pyproj's Geod, Karney's algorithm), holes subtracted."""
    total = 0.0
    for poly in polygons:
        for k, ring in enumerate(poly):
            lons = [p[0] for p in ring]
            lats = [p[1] for p in ring]
            a = abs(_GEOD.polygon_area_perimeter(lons, lats)[0])
            total += a if k == 0 else -a
    return total


def circle_ring(lat_deg: float, lon_deg: float, radius_m: float, n: int = CIRCLE_VERTICES) -> LonLatRing:
    """A closed ring of ``n`` vertices on the geodesic circle of ``radius_m`` around a point."""
    az = np.linspace(0.0, 360.0, n, endpoint=False)
    lons, lats, _ = _GEOD.fwd(np.full(n, lon_deg), np.full(n, lat_deg), az, np.full(n, radius_m))
    ring = [(float(a), float(b)) for a, b in zip(lons, lats)]
    return [*ring, ring[0]]


def to_plane(grid: Grid, polygons: Sequence[LonLatPolygon], field: str = "area") -> BaseGeometry:
    """The polygons in ``grid``'s plane (metres ``(u, v)``), as one shapely geometry; invalid ones refused."""
    shapes = []
    for poly in polygons:
        rings = []
        for ring in poly:
            lon = np.array([p[0] for p in ring])
            lat = np.array([p[1] for p in ring])
            u, v = grid.latlon_to_uv(lat, lon)
            rings.append(np.column_stack([u, v]))
        shape = Polygon(rings[0], rings[1:])
        if not shape.is_valid:
            raise SpecError(field, f"the polygon is not valid: {shapely.is_valid_reason(shape)} "
                                   "(a ring crosses itself or a hole lies outside its outer ring)")
        shapes.append(shape)
    merged = shapely.union_all(shapes)
    if merged.is_empty or merged.area <= 0:
        raise SpecError(field, "the polygon has no area")
    return merged


def cell_centres_uv(grid: Grid) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """``(u, v)`` of every cell centre, two ``(rows, cols)`` arrays."""
    s = grid.cell_size_m
    r, c = np.indices(grid.shape, dtype=np.float64)
    return (c + 0.5) * s, (r + 0.5) * s


def centres_inside(grid: Grid, shape: BaseGeometry) -> BoolArray:
    """``(rows, cols)``: True where the cell's centre lies inside ``shape`` (holes excluded, edges excluded)."""
    u, v = cell_centres_uv(grid)
    shapely.prepare(shape)
    return np.asarray(shapely.contains_xy(shape, u, v), dtype=np.bool_)


def cells_touching(grid: Grid, shape: BaseGeometry) -> BoolArray:
    """``(rows, cols)``: True where the cell's square shares interior with ``shape`` (a conservative mask: a
    path between the centres of two unmarked neighbours never enters ``shape``)."""
    out = np.zeros(grid.shape, dtype=np.bool_)
    s = grid.cell_size_m
    u0, v0, u1, v1 = shape.bounds
    c0, c1 = max(0, math.floor(u0 / s)), min(grid.cols, math.ceil(u1 / s))
    r0, r1 = max(0, math.floor(v0 / s)), min(grid.rows, math.ceil(v1 / s))
    if c0 >= c1 or r0 >= r1:
        return out
    rr, cc = np.indices((r1 - r0, c1 - c0))
    rr, cc = rr + r0, cc + c0
    boxes = shapely.box(cc * s, rr * s, (cc + 1) * s, (rr + 1) * s)
    shapely.prepare(shape)
    hit = shapely.intersects(shape, boxes) & ~shapely.touches(shape, boxes)
    out[r0:r1, c0:c1] = hit
    return out


def minimum_rectangle_heading_deg(polygons: Sequence[LonLatPolygon]) -> float:
    """The grid heading (degrees in (-90, 90]) whose rows run along the long side of the minimum-area rectangle
    bounding the polygons, measured in a plane centred on their first vertex."""
    lon0, lat0 = polygons[0][0][0]
    pts = np.array([p for poly in polygons for p in poly[0]], dtype=np.float64)
    az, _, dist = _GEOD.inv(np.full(len(pts), lon0), np.full(len(pts), lat0), pts[:, 0], pts[:, 1])
    east = dist * np.sin(np.radians(az))
    north = dist * np.cos(np.radians(az))
    rect = shapely.minimum_rotated_rectangle(shapely.MultiPoint(np.column_stack([east, north])))
    if not isinstance(rect, Polygon):
        raise SpecError("area", "the polygon has no area")
    xy = np.asarray(rect.exterior.coords)[:4]
    edges = np.diff(np.vstack([xy, xy[:1]]), axis=0)
    long_edge = edges[int(np.argmax(np.hypot(edges[:, 0], edges[:, 1])))]
    bearing = math.degrees(math.atan2(float(long_edge[0]), float(long_edge[1])))  # of the rows (column axis)
    heading = (bearing - 90.0) % 180.0
    # in (-90, 90] (row 0 faces north-ish), to 0.01 degree: an area drawn square to north gets heading 0
    return round(heading - 180.0 if heading > 90.0 else heading, 2) + 0.0


__all__ = ["CIRCLE_VERTICES", "LonLatPolygon", "cells_touching", "centres_inside", "circle_ring",
           "geodesic_area_m2", "minimum_rectangle_heading_deg", "polygons_of", "to_geojson", "to_plane"]
