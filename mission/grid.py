"""Geo-referenced square grids.

A grid is ``rows x cols`` square cells of ``cell_size_m`` metres. Its *origin* is the outer corner of cell
``(0, 0)`` (the north-west corner when ``heading_deg`` is 0) at WGS84 ``origin_lat_deg``/``origin_lon_deg`` and
``origin_alt_m`` (metres above mean sea level). ``heading_deg`` rotates the grid clockwise about the origin: the
direction of increasing column points to bearing ``heading_deg + 90`` and row 0 is the edge that faces bearing
``heading_deg``. Cells are indexed ``(row, col)``, row 0 at the grid's "north" edge, as images are drawn.

Conversions go through a local azimuthal-equidistant projection centred on the grid's centre (pyproj), so they
are sub-millimetre exact anywhere on Earth, the poles and the antimeridian included. All conversions are
vectorized: inputs may be scalars or arrays of any (matching) shape and outputs have that shape.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import numpy.typing as npt
from pyproj import CRS, Geod, Transformer

from mission.errors import SpecError

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: Largest number of cells accepted in one grid (a 4096 x 4096 grid); beyond that the PMF alone is > 128 MB.
MAX_CELLS = 4096 * 4096
#: Largest side of a grid in metres (beyond a few hundred km a local plane is the wrong model).
MAX_EXTENT_M = 200_000.0
_GEOD = Geod(ellps="WGS84")


def _finite(name: str, value: float) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise SpecError(name, f"must be a number, got {value!r}") from None
    if not math.isfinite(out):
        raise SpecError(name, f"must be finite, got {value!r}")
    return out


@dataclass(frozen=True, slots=True)
class GridSpec:
    """What defines a grid; validated on construction (a bad field raises :class:`SpecError` naming it)."""

    rows: int
    cols: int
    cell_size_m: float
    origin_lat_deg: float
    origin_lon_deg: float
    origin_alt_m: float = 0.0
    heading_deg: float = 0.0

    def __post_init__(self) -> None:
        for name in ("rows", "cols"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise SpecError(name, f"must be an integer, got {value!r}")
            if value <= 0:
                raise SpecError(name, f"must be positive, got {value}")
            object.__setattr__(self, name, int(value))
        if self.rows * self.cols > MAX_CELLS:
            raise SpecError("rows", f"grid of {self.rows}x{self.cols} cells exceeds the limit of {MAX_CELLS} cells")
        size = _finite("cell_size_m", self.cell_size_m)
        if size <= 0:
            raise SpecError("cell_size_m", f"must be positive, got {size}")
        if size < 0.01:
            raise SpecError("cell_size_m", f"must be at least 0.01 m, got {size}")
        if max(self.rows, self.cols) * size > MAX_EXTENT_M:
            raise SpecError("cell_size_m", f"grid side of {max(self.rows, self.cols) * size:.0f} m exceeds {MAX_EXTENT_M:.0f} m")
        lat = _finite("origin_lat_deg", self.origin_lat_deg)
        if not -90.0 <= lat <= 90.0:
            raise SpecError("origin_lat_deg", f"must be in [-90, 90], got {lat}")
        lon = _finite("origin_lon_deg", self.origin_lon_deg)
        if not -180.0 <= lon <= 180.0:
            raise SpecError("origin_lon_deg", f"must be in [-180, 180], got {lon}")
        alt = _finite("origin_alt_m", self.origin_alt_m)
        if not -1000.0 <= alt <= 10000.0:
            raise SpecError("origin_alt_m", f"must be in [-1000, 10000] m, got {alt}")
        heading = _finite("heading_deg", self.heading_deg)
        object.__setattr__(self, "cell_size_m", size)
        object.__setattr__(self, "origin_lat_deg", lat)
        object.__setattr__(self, "origin_lon_deg", lon)
        object.__setattr__(self, "origin_alt_m", alt)
        object.__setattr__(self, "heading_deg", heading % 360.0)

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)``."""
        return (self.rows, self.cols)

    @property
    def n_cells(self) -> int:
        return self.rows * self.cols

    def to_dict(self) -> dict[str, Any]:
        return {
            "rows": self.rows,
            "cols": self.cols,
            "cell_size_m": self.cell_size_m,
            "origin_lat_deg": self.origin_lat_deg,
            "origin_lon_deg": self.origin_lon_deg,
            "origin_alt_m": self.origin_alt_m,
            "heading_deg": self.heading_deg,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> GridSpec:
        known = {k: data[k] for k in cls.__dataclass_fields__ if k in data}
        for required in ("rows", "cols", "cell_size_m", "origin_lat_deg", "origin_lon_deg"):
            if required not in known:
                raise SpecError(required, "is required")
        return cls(**known)


@dataclass(frozen=True)
class Grid:
    """A :class:`GridSpec` with its projection; converts cells to and from WGS84.

    Local grid coordinates ``(u, v)`` are metres from the origin: ``u`` along increasing columns, ``v`` along
    increasing rows. Cell ``(r, c)`` spans ``u in [c*s, (c+1)*s)``, ``v in [r*s, (r+1)*s)``.
    """

    spec: GridSpec
    _cache: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def rows(self) -> int:
        return self.spec.rows

    @property
    def cols(self) -> int:
        return self.spec.cols

    @property
    def shape(self) -> tuple[int, int]:
        return self.spec.shape

    @property
    def cell_size_m(self) -> float:
        return self.spec.cell_size_m

    @cached_property
    def _rotation(self) -> tuple[float, float]:
        h = math.radians(self.spec.heading_deg)
        return math.cos(h), math.sin(h)

    def _uv_to_en_origin(self, u: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Grid (u, v) to east/north metres relative to the origin."""
        cos_h, sin_h = self._rotation
        # column axis points to bearing h+90: (cos h, -sin h) in (east, north);
        # row axis points to bearing h+180: (-sin h, -cos h).
        east = u * cos_h - v * sin_h
        north = -u * sin_h - v * cos_h
        return east, north

    def _en_origin_to_uv(self, east: FloatArray, north: FloatArray) -> tuple[FloatArray, FloatArray]:
        cos_h, sin_h = self._rotation
        u = east * cos_h - north * sin_h
        v = -east * sin_h - north * cos_h
        return u, v

    @cached_property
    def _projection(self) -> tuple[Transformer, Transformer, float, float]:
        """(forward, inverse, origin_x, origin_y) of an aeqd projection centred on the grid's centre."""
        s = self.spec
        half_u, half_v = s.cols * s.cell_size_m / 2.0, s.rows * s.cell_size_m / 2.0
        east, north = self._uv_to_en_origin(np.array(half_u), np.array(half_v))
        dist = math.hypot(float(east), float(north))
        if dist > 0:
            az = math.degrees(math.atan2(float(east), float(north)))
            lon_c, lat_c, _ = _GEOD.fwd(s.origin_lon_deg, s.origin_lat_deg, az, dist)
        else:
            lon_c, lat_c = s.origin_lon_deg, s.origin_lat_deg
        # Iterate so that the projected origin sits exactly at -(east, north) from the centre: aeqd preserves
        # distances from its centre only, so one geodesic step leaves a sub-mm residual we remove here.
        for _ in range(3):
            crs = CRS.from_proj4(f"+proj=aeqd +lat_0={lat_c!r} +lon_0={lon_c!r} +ellps=WGS84 +units=m +no_defs")
            fwd = Transformer.from_crs("EPSG:4326", crs, always_xy=True)
            inv = Transformer.from_crs(crs, "EPSG:4326", always_xy=True)
            ox, oy = fwd.transform(s.origin_lon_deg, s.origin_lat_deg)
            err_e, err_n = ox + float(east), oy + float(north)
            if math.hypot(err_e, err_n) < 1e-6:
                break
            lon_c, lat_c = inv.transform(err_e, err_n)
        return fwd, inv, float(ox), float(oy)

    # -- conversions ---------------------------------------------------------------------------------------
    def uv_to_latlon(self, u: npt.ArrayLike, v: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Grid metres ``(u, v)`` to ``(lat_deg, lon_deg)``; longitudes in [-180, 180]."""
        _, inv, ox, oy = self._projection
        east, north = self._uv_to_en_origin(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        lon, lat = inv.transform(east + ox, north + oy)
        return np.asarray(lat, dtype=np.float64), np.asarray(lon, dtype=np.float64)

    def latlon_to_uv(self, lat_deg: npt.ArrayLike, lon_deg: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``(lat_deg, lon_deg)`` to grid metres ``(u, v)``."""
        fwd, _, ox, oy = self._projection
        x, y = fwd.transform(np.asarray(lon_deg, dtype=np.float64), np.asarray(lat_deg, dtype=np.float64))
        return self._en_origin_to_uv(np.asarray(x) - ox, np.asarray(y) - oy)

    def cell_center(self, row: npt.ArrayLike, col: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Centre of cell(s) ``(row, col)`` as ``(lat_deg, lon_deg)``. Cells need not be on the grid."""
        s = self.cell_size_m
        r = np.asarray(row, dtype=np.float64)
        c = np.asarray(col, dtype=np.float64)
        return self.uv_to_latlon((c + 0.5) * s, (r + 0.5) * s)

    def cell_centers(self) -> tuple[FloatArray, FloatArray]:
        """Centres of every cell: two arrays of shape ``(rows, cols)``: ``(lat_deg, lon_deg)``."""
        r, c = np.indices(self.shape)
        return self.cell_center(r, c)

    def cell_corners(self, row: int, col: int) -> list[tuple[float, float]]:
        """The four corners of one cell as ``[(lat_deg, lon_deg)]``, clockwise from the origin-side corner."""
        s = self.cell_size_m
        u = np.array([col, col + 1, col + 1, col], dtype=np.float64) * s
        v = np.array([row, row, row + 1, row + 1], dtype=np.float64) * s
        lat, lon = self.uv_to_latlon(u, v)
        return [(float(a), float(b)) for a, b in zip(lat, lon)]

    def outline(self, margin_m: float = 0.0) -> list[tuple[float, float]]:
        """The grid's boundary polygon (4 corners, ``(lat_deg, lon_deg)``), grown by ``margin_m`` on each side."""
        w, h = self.cols * self.cell_size_m, self.rows * self.cell_size_m
        m = float(margin_m)
        u = np.array([-m, w + m, w + m, -m])
        v = np.array([-m, -m, h + m, h + m])
        lat, lon = self.uv_to_latlon(u, v)
        return [(float(a), float(b)) for a, b in zip(lat, lon)]

    def latlon_to_cell_float(self, lat_deg: npt.ArrayLike, lon_deg: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Fractional ``(row, col)``: cell (r, c) covers ``[r, r+1) x [c, c+1)``; centres at ``r + 0.5``."""
        u, v = self.latlon_to_uv(lat_deg, lon_deg)
        return v / self.cell_size_m, u / self.cell_size_m

    def latlon_to_cell(
        self, lat_deg: npt.ArrayLike, lon_deg: npt.ArrayLike
    ) -> tuple[IntArray, IntArray, npt.NDArray[np.bool_]]:
        """Cell indices ``(row, col, inside)``; where ``inside`` is False, row and col are -1."""
        rf, cf = self.latlon_to_cell_float(lat_deg, lon_deg)
        with np.errstate(invalid="ignore"):
            r = np.floor(rf)
            c = np.floor(cf)
            inside = (r >= 0) & (r < self.rows) & (c >= 0) & (c < self.cols) & np.isfinite(rf) & np.isfinite(cf)
        row = np.where(inside, r, -1).astype(np.int64)
        col = np.where(inside, c, -1).astype(np.int64)
        return row, col, np.asarray(inside)

    def cell_of(self, lat_deg: float, lon_deg: float) -> tuple[int, int] | None:
        """The cell holding one position, or ``None`` when it is outside the grid."""
        row, col, inside = self.latlon_to_cell(lat_deg, lon_deg)
        return (int(row), int(col)) if bool(inside) else None

    def contains(self, row: int, col: int) -> bool:
        return 0 <= row < self.rows and 0 <= col < self.cols


def geodesic_distance_m(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    """WGS84 geodesic distance in metres (pyproj.Geod)."""
    return float(_GEOD.inv(lon1, lat1, lon2, lat2)[2])
