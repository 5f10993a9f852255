"""A search area drawn on the map: the polygon searched, the no-go zones in it, and their cell masks.

The masks are what the rest of MARS uses, two read-only bool arrays of shape ``(rows, cols)``:

- ``inside``: the cell's centre lies inside the area (holes excluded). Cells outside have no prior mass and are
  never recommended, walked or flown.
- ``blocked``: the cell's square shares interior with a no-go zone (polygon or circle): neither the drone nor the
  person may enter it. Conservative on purpose: a straight flight between the centres of two unblocked
  neighbours never enters a zone.

``walkable = inside & ~blocked`` is where agents may be; ``walls = ~walkable`` is what planners treat as walls.
A mission without an area has every cell inside and none blocked (see :class:`mission.MissionConfig`).

The masks are stored with the spec in the mission's first event (packed bits), so a replay rebuilds the exact
masks without recomputing geometry.
"""

from __future__ import annotations

import base64
import math
import zlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
import shapely

from mission.errors import SpecError
from mission.geometry import (
    CIRCLE_VERTICES,
    LonLatPolygon,
    cells_touching,
    centres_inside,
    circle_ring,
    geodesic_area_m2,
    minimum_rectangle_heading_deg,
    polygons_of,
    to_geojson,
    to_plane,
)
from mission.grid import MAX_CELLS, Grid, GridSpec

BoolArray = npt.NDArray[np.bool_]
MAX_NO_GO = 256


@dataclass(frozen=True)
class NoGoZone:
    """A zone neither drone nor person may enter: a polygon (``polygons``, GeoJSON coordinates, holes allowed)
    or a circle (``center_lat_deg``, ``center_lon_deg``, ``radius_m``)."""

    polygons: tuple[LonLatPolygon, ...] = ()
    center_lat_deg: float | None = None
    center_lon_deg: float | None = None
    radius_m: float | None = None
    name: str = ""

    @property
    def is_circle(self) -> bool:
        return self.radius_m is not None

    def rings(self) -> list[LonLatPolygon]:
        """The zone as polygons (a circle as a circumscribed :data:`~mission.geometry.CIRCLE_VERTICES`-gon)."""
        if self.is_circle:
            assert self.center_lat_deg is not None and self.center_lon_deg is not None and self.radius_m is not None
            # circumscribed: the polygon holds the whole circle, so the cells it touches cover the circle
            grown = self.radius_m / math.cos(math.pi / CIRCLE_VERTICES)
            return [[circle_ring(self.center_lat_deg, self.center_lon_deg, grown)]]
        return list(self.polygons)

    @classmethod
    def parse(cls, value: Any, index: int = 0) -> NoGoZone:
        """A GeoJSON Polygon/MultiPolygon/Feature, or ``{"circle": {"lat_deg", "lon_deg", "radius_m"}}``."""
        name = f"no_go[{index}]"
        if not isinstance(value, dict):
            raise SpecError(name, f"must be a GeoJSON polygon or a circle object, got {type(value).__name__}")
        props = value.get("properties")
        label = value.get("name") or (props.get("name") if isinstance(props, dict) else "") or ""
        circle = value.get("circle")
        if circle is not None:
            if not isinstance(circle, dict):
                raise SpecError(name, "circle must be {lat_deg, lon_deg, radius_m}")
            try:
                lat, lon, radius = (float(circle[k]) for k in ("lat_deg", "lon_deg", "radius_m"))
            except (KeyError, TypeError, ValueError):
                raise SpecError(name, "circle needs numbers lat_deg, lon_deg and radius_m") from None
            if not (math.isfinite(lat) and -90 <= lat <= 90 and math.isfinite(lon) and -180 <= lon <= 180):
                raise SpecError(name, f"circle centre ({lat}, {lon}) is not a position")
            if not (math.isfinite(radius) and 0 < radius <= 100_000):
                raise SpecError(name, f"circle radius_m must be in (0, 100000], got {radius}")
            return cls(center_lat_deg=lat, center_lon_deg=lon, radius_m=radius, name=str(label)[:200])
        return cls(polygons=tuple(polygons_of(name, value)), name=str(label)[:200])

    def to_dict(self) -> dict[str, Any]:
        if self.is_circle:
            return {"circle": {"lat_deg": self.center_lat_deg, "lon_deg": self.center_lon_deg,
                               "radius_m": self.radius_m}, "name": self.name}
        return {**to_geojson(self.polygons), "name": self.name}


@dataclass(frozen=True)
class AreaSpec:
    """What the operator gave: the area's polygons (GeoJSON coordinates), the no-go zones, and the grid heading
    (``None``: the heading of the area's minimum-area bounding rectangle)."""

    polygons: tuple[LonLatPolygon, ...]
    no_go: tuple[NoGoZone, ...] = ()
    heading_deg: float | None = None

    @classmethod
    def parse(cls, area: Any, no_go: Any = (), heading_deg: float | None = None) -> AreaSpec:
        if not isinstance(no_go, (list, tuple)):
            raise SpecError("no_go", "must be a list of polygons or circles")
        if len(no_go) > MAX_NO_GO:
            raise SpecError("no_go", f"at most {MAX_NO_GO} zones")
        if heading_deg is not None and not math.isfinite(float(heading_deg)):
            raise SpecError("heading_deg", f"must be finite, got {heading_deg!r}")
        zones = tuple(NoGoZone.parse(z, i) for i, z in enumerate(no_go))
        return cls(polygons=tuple(polygons_of("area", area)), no_go=zones,
                   heading_deg=None if heading_deg is None else float(heading_deg) % 360.0)

    @property
    def geojson(self) -> dict[str, Any]:
        return to_geojson(self.polygons)

    @property
    def area_m2(self) -> float:
        """The area's size on the WGS84 ellipsoid (holes subtracted; no-go zones not)."""
        return geodesic_area_m2(self.polygons)

    def heading(self) -> float:
        return self.heading_deg if self.heading_deg is not None else minimum_rectangle_heading_deg(self.polygons)

    def to_dict(self) -> dict[str, Any]:
        return {"area": self.geojson, "no_go": [z.to_dict() for z in self.no_go], "heading_deg": self.heading_deg}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> AreaSpec:
        return cls.parse(data.get("area"), data.get("no_go") or (), data.get("heading_deg"))


def lay_grid(spec: AreaSpec, cell_size_m: float, *, origin_alt_m: float = 0.0) -> GridSpec:
    """The smallest grid of ``cell_size_m`` cells at ``spec.heading()`` that covers the whole area."""
    heading = spec.heading()
    lon0, lat0 = spec.polygons[0][0][0]
    grid = Grid(GridSpec(rows=1, cols=1, cell_size_m=cell_size_m, origin_lat_deg=lat0, origin_lon_deg=lon0,
                         origin_alt_m=origin_alt_m, heading_deg=heading))
    for _ in range(4):  # each grid has its own projection: re-measure the area in the new one until it fits
        lon = np.array([p[0] for poly in spec.polygons for p in poly[0]])
        lat = np.array([p[1] for poly in spec.polygons for p in poly[0]])
        u, v = grid.latlon_to_uv(lat, lon)
        s = cell_size_m
        eps = 0.01  # an edge within 1% of a cell of a cell boundary adds no row or column of empty cells
        c0, r0 = math.floor(float(u.min()) / s + eps), math.floor(float(v.min()) / s + eps)
        cols = max(1, math.ceil(float(u.max()) / s - eps) - c0)
        rows = max(1, math.ceil(float(v.max()) / s - eps) - r0)
        if rows * cols > MAX_CELLS:
            raise SpecError("cell_size_m", f"{cell_size_m:g} m cells over this area make a {rows}x{cols} grid, "
                                           f"more than {MAX_CELLS} cells; use larger cells")
        if (c0, r0, rows, cols) == (0, 0, grid.rows, grid.cols):
            return grid.spec
        lat_o, lon_o = grid.uv_to_latlon(c0 * s, r0 * s)
        grid = Grid(GridSpec(rows=rows, cols=cols, cell_size_m=s, origin_lat_deg=float(lat_o),
                             origin_lon_deg=float(lon_o), origin_alt_m=origin_alt_m, heading_deg=heading))
    return grid.spec


def _pack(mask: BoolArray) -> str:
    return base64.b64encode(zlib.compress(np.packbits(mask.ravel()).tobytes(), 9)).decode("ascii")


def _unpack(text: str, shape: tuple[int, int]) -> BoolArray:
    try:
        raw = zlib.decompress(base64.b64decode(text.encode("ascii"), validate=True))
    except (ValueError, zlib.error):
        raise SpecError("area", "stored mask is corrupt") from None
    bits = np.unpackbits(np.frombuffer(raw, dtype=np.uint8))
    n = shape[0] * shape[1]
    if bits.size < n or bits.size > n + 7:
        raise SpecError("area", f"stored mask does not fit the {shape[0]}x{shape[1]} grid")
    return bits[:n].reshape(shape).astype(np.bool_)


def _readonly(a: BoolArray) -> BoolArray:
    a = np.ascontiguousarray(a, dtype=np.bool_)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class SearchArea:
    """An :class:`AreaSpec` on a grid, with its masks (see the module docstring); build it with :meth:`on`."""

    spec: AreaSpec
    grid: GridSpec
    inside: BoolArray
    blocked: BoolArray
    _walkable: BoolArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        for name in ("inside", "blocked"):
            mask = getattr(self, name)
            if mask.shape != self.grid.shape:
                raise SpecError("area", f"{name} mask of shape {mask.shape} does not fit grid {self.grid.shape}")
            object.__setattr__(self, name, _readonly(mask))
        object.__setattr__(self, "_walkable", _readonly(self.inside & ~self.blocked))
        if not self._walkable.any():
            raise SpecError("area", "no cell of the grid is inside the area and outside every no-go zone "
                                    "(cells larger than the area, or the no-go zones cover it)")

    @classmethod
    def on(cls, spec: AreaSpec, grid: GridSpec) -> SearchArea:
        """Compute the masks of ``spec`` on ``grid``."""
        g = Grid(grid)
        shape = to_plane(g, spec.polygons, "area")
        inside = centres_inside(g, shape)
        blocked = np.zeros(grid.shape, dtype=np.bool_)
        for i, zone in enumerate(spec.no_go):
            blocked |= cells_touching(g, to_plane(g, zone.rings(), f"no_go[{i}]"))
        return cls(spec=spec, grid=grid, inside=inside, blocked=blocked)

    @classmethod
    def laid(cls, spec: AreaSpec, cell_size_m: float, *, origin_alt_m: float = 0.0) -> SearchArea:
        """Lay a grid over ``spec`` (:func:`lay_grid`) and compute the masks on it."""
        return cls.on(spec, lay_grid(spec, cell_size_m, origin_alt_m=origin_alt_m))

    @property
    def walkable(self) -> BoolArray:
        """``(rows, cols)``: inside the area and in no no-go zone."""
        return self._walkable

    @property
    def walls(self) -> BoolArray:
        """``(rows, cols)``: what planners treat as walls (``~walkable``)."""
        return ~self._walkable

    def plane(self) -> shapely.geometry.base.BaseGeometry:
        """The area in the grid's plane (metres ``(u, v)``), the polygon the masks were computed on."""
        return to_plane(Grid(self.grid), self.spec.polygons, "area")

    def plane_area_m2(self) -> float:
        """The area of :meth:`plane` (holes subtracted): what the grid's projection makes of its size."""
        return float(self.plane().area)

    def to_dict(self) -> dict[str, Any]:
        return {**self.spec.to_dict(), "inside": _pack(self.inside), "blocked": _pack(self.blocked)}

    @classmethod
    def from_dict(cls, data: dict[str, Any], grid: GridSpec) -> SearchArea:
        """From :meth:`to_dict`; the stored masks are used as they are (recomputed only when absent)."""
        if not isinstance(data, dict):
            raise SpecError("area", "must be an object with 'area' (GeoJSON) and optional 'no_go'")
        spec = AreaSpec.from_dict(data)
        if isinstance(data.get("inside"), str) and isinstance(data.get("blocked"), str):
            return cls(spec=spec, grid=grid, inside=_unpack(data["inside"], grid.shape),
                       blocked=_unpack(data["blocked"], grid.shape))
        return cls.on(spec, grid)


def everything_open(shape: tuple[int, int]) -> tuple[BoolArray, BoolArray]:
    """``(inside, blocked)`` of a grid without an area: every cell inside, none blocked (read-only)."""
    return _readonly(np.ones(shape, dtype=np.bool_)), _readonly(np.zeros(shape, dtype=np.bool_))


__all__ = ["AreaSpec", "NoGoZone", "SearchArea", "everything_open", "lay_grid"]
