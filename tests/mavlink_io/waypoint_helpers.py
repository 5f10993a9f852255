"""Shared builders for the waypoint and file tests."""

from __future__ import annotations

import math

from hypothesis import strategies as st

from mavlink_io.items import MissionItem


def snake(rows: int, cols: int) -> list[tuple[int, int]]:
    """A boustrophedon over the whole grid, row by row (a test path, not a planner)."""
    return [(r, c) for r in range(rows) for c in (range(cols) if r % 2 == 0 else range(cols - 1, -1, -1))]


def same_float(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


def items_equal(a: list[MissionItem] | tuple[MissionItem, ...], b: list[MissionItem] | tuple[MissionItem, ...]) -> bool:
    """Exact equality, field by field (NaN equals NaN), the ``current`` flag included."""
    fields = ("param1", "param2", "param3", "param4", "lat_deg", "lon_deg", "alt_m")
    return len(a) == len(b) and all(
        (x.seq, x.command, x.frame, x.current, x.autocontinue, x.mission_type)
        == (y.seq, y.command, y.frame, y.current, y.autocontinue, y.mission_type)
        and all(same_float(getattr(x, f), getattr(y, f)) for f in fields)
        for x, y in zip(a, b)
    )


params = st.one_of(st.just(math.nan), st.floats(-1e6, 1e6, allow_nan=False), st.integers(-100, 100).map(float))
lats = st.floats(-90, 90, allow_nan=False)
lons = st.floats(-180, 180, allow_nan=False)
alts = st.floats(-500, 5000, allow_nan=False)
