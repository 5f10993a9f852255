"""Search areas: cell masks of a complex polygon (vectorized shapely against a per-cell loop), and planner time
on a masked grid (a concave area with a no-go strip) against the same grid unmasked."""

from __future__ import annotations

import argparse
import math
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Point

from mission import AreaSpec, Grid, GridSpec, SearchArea
from planner import PlannerConfig, plan_arrays


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--size", type=int, default=512, help="mask grid side in cells (default 512)")
    parser.add_argument("--vertices", type=int, default=2000, help="vertices of the area's outline (default 2000)")
    parser.add_argument("--plan-size", type=int, default=48, help="planner grid side in cells (default 48)")
    parser.add_argument("--repeats", type=int, default=3, help="timed repetitions (median reported)")


def _median(fn: Callable[[], Any], repeats: int) -> float:
    times = []
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def complex_area(grid: GridSpec, vertices: int, holes: int = 12) -> AreaSpec:
    """A star-like outline of ``vertices`` vertices filling the grid, with ``holes`` round holes, and two no-go
    zones (a strip and a circle)."""
    g = Grid(grid)
    side = grid.cols * grid.cell_size_m
    c = side / 2
    t = np.linspace(0, 2 * math.pi, vertices, endpoint=False)
    radius = c * (0.75 + 0.2 * np.sin(7 * t) + 0.04 * np.sin(53 * t))

    def ring(u: np.ndarray, v: np.ndarray) -> list[list[float]]:
        lat, lon = g.uv_to_latlon(u, v)
        out = [[float(b), float(a)] for a, b in zip(lat, lon)]
        return [*out, out[0]]

    rings = [ring(c + radius * np.cos(t), c + radius * np.sin(t))]
    for k in range(holes):
        a = 2 * math.pi * k / holes
        s = np.linspace(0, 2 * math.pi, 24, endpoint=False)
        rings.append(ring(c + 0.4 * c * math.cos(a) + 0.05 * c * np.cos(s),
                          c + 0.4 * c * math.sin(a) + 0.05 * c * np.sin(s)))
    strip = [ring(np.array([c - 0.02 * c, c + 0.02 * c, c + 0.02 * c, c - 0.02 * c]),
                  np.array([0.1 * c, 0.1 * c, 1.2 * c, 1.2 * c]))]
    lat, lon = g.uv_to_latlon(1.5 * c, 1.5 * c)
    no_go = [{"type": "Polygon", "coordinates": strip},
             {"circle": {"lat_deg": float(lat), "lon_deg": float(lon), "radius_m": 0.08 * side}}]
    return AreaSpec.parse({"type": "Polygon", "coordinates": rings}, no_go, heading_deg=0.0)


def _plan_time(walls: np.ndarray | None, size: int, planner: str, repeats: int) -> float:
    base = np.random.default_rng(1).uniform(0.002, 0.05, (size, size))  # the same uneven PMF for both
    pmf = base if walls is None else np.where(walls, 0.0, base)
    resolved = np.zeros((size, size), dtype=bool) if walls is None else walls.copy()
    cfg = PlannerConfig(drone_planner=planner)

    def once() -> None:
        plan_arrays(pmf, resolved, person=(size // 2, 2), drones={1: (size // 2, size - 3)}, goals_left=4.0,
                    fp_rate=0.1, fn_rate=0.01, memory=None, config=cfg, walls=walls)

    return _median(once, repeats)


def run(args: argparse.Namespace) -> dict[str, Any]:
    size = 96 if args.quick else args.size
    vertices = 300 if args.quick else args.vertices
    repeats = 1 if args.quick else args.repeats
    grid = GridSpec(rows=size, cols=size, cell_size_m=2.0, origin_lat_deg=47.4, origin_lon_deg=8.5)
    spec = complex_area(grid, vertices)
    t_mask = _median(lambda: SearchArea.on(spec, grid), repeats)
    area = SearchArea.on(spec, grid)
    n = size * size
    shape = area.plane()
    sample = 2000 if args.quick else 5000
    rng = np.random.default_rng(0)
    cells = rng.integers(0, size, (sample, 2))

    def naive() -> None:
        for r, c in cells:  # one shapely point test per cell, the obvious loop
            shape.contains(Point((c + 0.5) * 2.0, (r + 0.5) * 2.0))

    t_naive = _median(naive, max(1, repeats // 2))
    plan_size = 24 if args.quick else args.plan_size
    pgrid = GridSpec(rows=plan_size, cols=plan_size, cell_size_m=4.0, origin_lat_deg=47.4, origin_lon_deg=8.5)
    walls = SearchArea.on(complex_area(pgrid, 200, holes=4), pgrid).walls
    rows = [
        {"figure": f"cells masked/s, {size}x{size} grid, {vertices}-vertex area with 12 holes and 2 no-go zones",
         "value": n / t_mask, "unit": "cells/s", "baseline": "per-cell shapely contains loop",
         "baseline_value": sample / t_naive, "ratio": (n / t_mask) / (sample / t_naive), "goal": None, "met": None},
    ]
    for planner in ("mars", "lawnmower"):
        masked = _plan_time(walls, plan_size, planner, repeats + 2)
        plain = _plan_time(None, plan_size, planner, repeats + 2)
        rows.append({"figure": f"plan_arrays ({planner} drone + person), {plan_size}x{plan_size} masked grid "
                               f"({int(walls.sum())} wall cells)", "value": masked * 1e3, "unit": "ms",
                     "baseline": "same grid unmasked", "baseline_value": plain * 1e3, "ratio": masked / plain,
                     "goal": None, "met": None})
    return {
        "name": "area",
        "rows": rows,
        "extra": {"mask_s": t_mask, "inside_cells": int(area.inside.sum()), "blocked_cells": int(area.blocked.sum()),
                  "shapely": shapely.__version__},
        "notes": "masks: every cell centre tested against the area (shapely.contains_xy, prepared) plus the cells "
                 "touching each no-go zone; planner: one plan_arrays call from scratch (no warm start).",
    }
