"""Polygons for tests, drawn in a grid's plane (metres) and turned into GeoJSON rings."""

from __future__ import annotations

import numpy as np

from mission import Grid, GridSpec


def plane_ring(grid: Grid | GridSpec, uv: list[tuple[float, float]]) -> list[list[float]]:
    """Vertices in ``grid``'s plane (metres ``(u, v)`` from its origin) as a closed GeoJSON ring of [lon, lat]."""
    g = grid if isinstance(grid, Grid) else Grid(grid)
    lat, lon = g.uv_to_latlon(np.array([p[0] for p in uv]), np.array([p[1] for p in uv]))
    out = [[float(b), float(a)] for a, b in zip(lat, lon)]
    return [*out, out[0]]
