"""Prior layers: where a target is more likely before any reading.

- ``uniform``: every open cell alike (the default);
- ``regions``: GeoJSON features, each with a ``weight`` property, the relative likelihood that the target is in
  that region (the way search managers weight segments); a region's weight is spread evenly over its cells (by
  cell centre; a cell in two regions belongs to the first); cells in no region share ``background``;
- ``lkp``: a last known point with distance rings, ``rings_m`` ``[r1, ..., rk]`` and cumulative ``percentiles``
  ``[p1, ..., pk]`` (e.g. 25/50/75/95: a quarter of lost persons are found within r1, ...): the mass between
  two rings is spread over the cells between them (by area, i.e. evenly per cell), the rest beyond ``rk``.

:func:`prior_pmf` turns a layer into per-cell probabilities ``(rows, cols)`` summing to ``expected_targets``
over the open cells (inside the area, outside no-go zones), each below :data:`MAX_P`; walls get 0. The layer is
part of the mission's config, so it is stored in the first event and replay rebuilds the same prior.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from mission.errors import SpecError
from mission.geometry import LonLatPolygon, centres_inside, polygons_of, to_geojson, to_plane
from mission.grid import Grid, GridSpec

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
KINDS = ("uniform", "regions", "lkp")
#: No cell's prior reaches this: a sure target would leave nothing for the search to learn.
MAX_P = 0.99
#: Open cells the layer gives no weight still get this share of the mean weight (a prior of exactly 0 would
#: make a reading there meaningless).
FLOOR = 1e-6
MAX_REGIONS = 1000


@dataclass(frozen=True)
class PriorLayer:
    """One prior layer (see the module docstring); build it from JSON with :meth:`parse`."""

    kind: str = "uniform"
    regions: tuple[tuple[tuple[LonLatPolygon, ...], float], ...] = ()
    background: float = 0.0
    lkp_lat_deg: float = 0.0
    lkp_lon_deg: float = 0.0
    rings_m: tuple[float, ...] = ()
    percentiles: tuple[float, ...] = ()

    @classmethod
    def parse(cls, data: Any) -> PriorLayer:
        if not isinstance(data, dict):
            raise SpecError("prior", "must be an object with a 'kind' of uniform, regions or lkp")
        kind = data.get("kind", "uniform")
        if kind == "uniform":
            return cls()
        if kind == "regions":
            return cls._regions(data)
        if kind == "lkp":
            return cls._lkp(data)
        raise SpecError("prior.kind", f"must be one of {', '.join(KINDS)}, got {kind!r}")

    @classmethod
    def _regions(cls, data: dict[str, Any]) -> PriorLayer:
        features = (data.get("features") or {})
        items = features.get("features") if isinstance(features, dict) else features
        if not isinstance(items, list) or not items:
            raise SpecError("prior.features", "must be a GeoJSON FeatureCollection (or list of Features) with "
                                              "a 'weight' property each")
        if len(items) > MAX_REGIONS:
            raise SpecError("prior.features", f"at most {MAX_REGIONS} regions")
        regions = []
        for i, f in enumerate(items):
            props = f.get("properties") if isinstance(f, dict) else None
            weight = _number(f"prior.features[{i}].properties.weight",
                             props.get("weight") if isinstance(props, dict) else None)
            if weight < 0:
                raise SpecError(f"prior.features[{i}].properties.weight", f"must be >= 0, got {weight}")
            regions.append((tuple(polygons_of(f"prior.features[{i}]", f)), weight))
        background = _number("prior.background", data.get("background", 0.0))
        if background < 0:
            raise SpecError("prior.background", f"must be >= 0, got {background}")
        return cls(kind="regions", regions=tuple(regions), background=background)

    @classmethod
    def _lkp(cls, data: dict[str, Any]) -> PriorLayer:
        lat = _number("prior.lat_deg", data.get("lat_deg"))
        lon = _number("prior.lon_deg", data.get("lon_deg"))
        if not (-90 <= lat <= 90 and -180 <= lon <= 180):
            raise SpecError("prior", f"last known point ({lat}, {lon}) is not a position")
        rings = data.get("rings_m")
        pcts = data.get("percentiles", [25, 50, 75, 95])
        if not isinstance(rings, list) or not isinstance(pcts, list) or not rings or len(rings) != len(pcts):
            raise SpecError("prior.rings_m", "give as many ring radii (metres) as percentiles, e.g. rings_m "
                                             "[200, 500, 1200, 3000] with percentiles [25, 50, 75, 95]")
        r = tuple(_number("prior.rings_m", x) for x in rings)
        p = tuple(_number("prior.percentiles", x) for x in pcts)
        if any(b <= a for a, b in itertools.pairwise(r)) or r[0] <= 0:
            raise SpecError("prior.rings_m", f"must be positive and increasing, got {list(r)}")
        if any(b <= a for a, b in itertools.pairwise(p)) or p[0] <= 0 or p[-1] > 100:
            raise SpecError("prior.percentiles", f"must increase within (0, 100], got {list(p)}")
        return cls(kind="lkp", lkp_lat_deg=lat, lkp_lon_deg=lon, rings_m=r, percentiles=p)

    def to_dict(self) -> dict[str, Any]:
        if self.kind == "regions":
            return {"kind": "regions", "background": self.background, "features": {
                "type": "FeatureCollection",
                "features": [{"type": "Feature", "properties": {"weight": w}, "geometry": to_geojson(polys)}
                             for polys, w in self.regions]}}
        if self.kind == "lkp":
            return {"kind": "lkp", "lat_deg": self.lkp_lat_deg, "lon_deg": self.lkp_lon_deg,
                    "rings_m": list(self.rings_m), "percentiles": list(self.percentiles)}
        return {"kind": "uniform"}


def _number(field: str, value: Any) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise SpecError(field, f"must be a number, got {value!r}") from None
    if not math.isfinite(out):
        raise SpecError(field, f"must be finite, got {value!r}")
    return out


def layer_weights(layer: PriorLayer, grid: GridSpec, open_cells: BoolArray) -> FloatArray:
    """Relative weights ``(rows, cols)`` of the layer on the open cells (0 on walls), not yet normalised."""
    g = Grid(grid)
    shape = grid.shape
    w = np.zeros(shape, dtype=np.float64)
    if layer.kind == "regions":
        taken = np.zeros(shape, dtype=np.bool_)
        for i, (polys, weight) in enumerate(layer.regions):
            cells = centres_inside(g, to_plane(g, list(polys), f"prior.features[{i}]")) & open_cells & ~taken
            if cells.any():
                w[cells] = weight / int(cells.sum())
            taken |= cells
        rest = open_cells & ~taken
        if rest.any():
            w[rest] = layer.background / int(rest.sum())
    elif layer.kind == "lkp":
        u0, v0 = g.latlon_to_uv(layer.lkp_lat_deg, layer.lkp_lon_deg)
        r, c = np.indices(shape)
        s = grid.cell_size_m
        dist = np.hypot((c + 0.5) * s - float(u0), (r + 0.5) * s - float(v0))
        edges = [0.0, *layer.rings_m, math.inf]
        mass = np.diff([0.0, *layer.percentiles, 100.0]) / 100.0
        for k in range(len(edges) - 1):
            band = open_cells & (dist >= edges[k]) & (dist < edges[k + 1])
            if band.any() and mass[k] > 0:
                w[band] = mass[k] / int(band.sum())  # the ring's share spread over its cells: by area
    else:
        w[open_cells] = 1.0
    return w


def prior_pmf(layer: PriorLayer, grid: GridSpec, open_cells: BoolArray, expected_targets: float) -> FloatArray:
    """Per-cell prior ``(rows, cols)``: ``expected_targets * weight / sum(weight)`` on the open cells, each in
    ``(0, MAX_P]`` (mass above MAX_P is passed on to the other cells in proportion), 0 on walls."""
    open_ = np.asarray(open_cells, dtype=np.bool_)
    n = int(open_.sum())
    if not 0 < expected_targets < n * MAX_P:
        raise SpecError("expected_targets", f"must be in (0, {n * MAX_P:g}) for {n} open cells")
    w = layer_weights(layer, grid, open_)
    total = float(w[open_].sum())
    if total <= 0:
        raise SpecError("prior", "the layer gives no weight to any open cell (all regions outside the area?)")
    w = np.where(open_, np.maximum(w, FLOOR * total / n), 0.0)
    p = np.zeros(grid.shape, dtype=np.float64)
    free = open_.copy()
    left = float(expected_targets)
    for _ in range(n + 1):  # water-filling: cap at MAX_P, hand the excess to the uncapped cells
        p[free] = left * w[free] / float(w[free].sum())
        over = free & (p > MAX_P)
        if not over.any():
            break
        p[over] = MAX_P
        free &= ~over
        left = float(expected_targets) - float(p[open_ & ~free].sum())
    return p


__all__ = ["KINDS", "MAX_P", "PriorLayer", "layer_weights", "prior_pmf"]
