"""Mission core: vectorized Bayes reading updates and geo conversions, against naive per-cell Python loops."""

from __future__ import annotations

import argparse
import math
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from mission import Belief, Grid, GridSpec, SensorModel


def _at_least(low: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be at least {low}, got {value}")
        return value

    return parse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--size", type=_at_least(2), default=512, help="grid side in cells (default 512)")
    parser.add_argument("--repeats", type=_at_least(1), default=5, help="timed repetitions (median reported)")


def _median_time(fn: Callable[[], Any], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def run(args: argparse.Namespace) -> dict[str, Any]:
    size = 128 if args.quick else args.size
    repeats = 2 if args.quick else args.repeats
    sensor = SensorModel(0.10, 0.01)
    rng = np.random.default_rng(0)
    n = size * size
    rows = rng.integers(0, size, n)
    cols = rng.integers(0, size, n)
    hits = rng.random(n) < 0.2
    belief = Belief.uniform((size, size), 4, sensor)

    def vectorized() -> None:
        belief.update(rows, cols, hits).pmf()

    t_vec = _median_time(vectorized, repeats)
    vec_rate = n / t_vec

    # The naive way: a probability per cell in nested lists, Bayes' rule one reading at a time.
    sample = min(n, 20_000)
    fp, fn = sensor.fp_rate, sensor.fn_rate

    def naive() -> None:
        grid = [[4 / n] * size for _ in range(size)]
        for i in range(sample):
            r, c = int(rows[i]), int(cols[i])
            p = grid[r][c]
            if hits[i]:
                grid[r][c] = p * (1 - fn) / (p * (1 - fn) + (1 - p) * fp)
            else:
                grid[r][c] = p * fn / (p * fn + (1 - p) * (1 - fp))

    t_naive = _median_time(naive, repeats)
    naive_rate = sample / t_naive

    grid = Grid(GridSpec(rows=size, cols=size, cell_size_m=4.0, origin_lat_deg=47.4, origin_lon_deg=8.5))
    r_idx, c_idx = np.indices((size, size))

    def geo_vectorized() -> None:
        lat, lon = grid.cell_center(r_idx, c_idx)
        grid.latlon_to_cell(lat, lon)

    grid.cell_center(0, 0)  # build the projection outside the timing
    t_geo = _median_time(geo_vectorized, repeats)
    geo_rate = 2 * n / t_geo
    geo_sample = 1000 if args.quick else 4000

    def geo_naive() -> None:
        for i in range(geo_sample // 2):
            lat, lon = grid.cell_center(int(rows[i]), int(cols[i]))
            grid.cell_of(float(lat), float(lon))

    t_geo_naive = _median_time(geo_naive, max(1, repeats // 2))
    geo_naive_rate = geo_sample / t_geo_naive
    label = f"{size}x{size}"
    return {
        "name": "core",
        "rows": [
            {"figure": f"Bayes reading updates/s, vectorized batch, {label} grid", "value": vec_rate, "unit": "readings/s",
             "baseline": "per-reading Python loop", "baseline_value": naive_rate, "ratio": vec_rate / naive_rate,
             "goal": None, "met": None},
            {"figure": f"geo conversions/s (cell->lat/lon and back), {label}", "value": geo_rate, "unit": "conversions/s",
             "baseline": "per-point pyproj calls", "baseline_value": geo_naive_rate, "ratio": geo_rate / geo_naive_rate,
             "goal": None, "met": None},
        ],
        "extra": {"grid": label, "readings": n, "batch_update_ms": t_vec * 1e3, "geo_batch_ms": t_geo * 1e3,
                  "log10_speedup_bayes": math.log10(vec_rate / naive_rate)},
        "notes": f"one batch of {n} readings (one per cell on average) folded into a {label} belief, then the PMF; "
                 f"geo: every cell centre to WGS84 and back to a cell.",
    }
