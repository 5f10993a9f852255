"""Baseline drone planners (lawnmower, random walk, greedy nearest-uncertain) and full survey paths.

Each returns the next cells of one drone (its current cell not included), moving one cell N/S/E/W at a time.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from planner.mdp import MOVE_DELTAS
from planner.reach import reachable, shortest_path, sweep_around

Cell = tuple[int, int]
FloatArray = npt.NDArray[np.floating]
BoolArray = npt.NDArray[np.bool_]


def walk_to(start: Cell, goal: Cell, walls: BoolArray | None = None) -> list[Cell]:
    """A Manhattan path from ``start`` to ``goal`` (rows first, then columns), ``start`` excluded; with ``walls``
    ``(rows, cols)`` a shortest walk around them (:func:`planner.reach.shortest_path`)."""
    return shortest_path(walls, start, goal)


def band(rows: int, index: int, count: int) -> tuple[int, int]:
    """The rows ``[lo, hi)`` of band ``index`` of ``count`` near-equal horizontal bands."""
    edges = np.linspace(0, rows, count + 1).round().astype(int)
    lo, hi = int(edges[index]), int(edges[index + 1])
    return (lo, max(hi, lo + 1))


def lawnmower_path(shape: tuple[int, int], start: Cell, *, rows: tuple[int, int] | None = None,
                   walls: BoolArray | None = None) -> list[Cell]:
    """A boustrophedon sweep along rows of ``rows = [lo, hi)`` (all rows by default) from ``start``.

    The sweep begins at the band's corner nearest ``start`` (walking there first) and covers every cell of the
    band once; ``start`` itself is not in the list. With ``walls`` ``(rows, cols)``: the open cells ``start``
    can reach, walking around the walls (:func:`planner.reach.sweep_around`).
    """
    if walls is not None and np.any(walls):
        return sweep_around(walls, start, rows=rows)
    n_rows, cols = shape
    lo, hi = rows if rows is not None else (0, n_rows)
    corners = [(lo, 0), (lo, cols - 1), (hi - 1, 0), (hi - 1, cols - 1)]
    corner = min(corners, key=lambda k: (abs(k[0] - start[0]) + abs(k[1] - start[1]), k))
    order = range(lo, hi) if corner[0] == lo else range(hi - 1, lo - 1, -1)
    eastward = corner[1] == 0
    sweep: list[Cell] = []
    for r in order:
        cs = range(cols) if eastward else range(cols - 1, -1, -1)
        sweep.extend((r, c) for c in cs)
        eastward = not eastward
    path = walk_to(start, corner)
    path.extend(sweep[1:])  # the sweep starts at the corner, where the walk ends
    return path


def random_leg(shape: tuple[int, int], start: Cell, steps: int, rng: np.random.Generator, *,
               walls: BoolArray | None = None) -> tuple[Cell, ...]:
    """A uniformly random walk of ``steps`` cells on the grid (never into ``walls``)."""
    rows, cols = shape
    r, c = start
    out: list[Cell] = []
    for _ in range(steps):
        options = [(r + dr, c + dc) for dr, dc in MOVE_DELTAS if 0 <= r + dr < rows and 0 <= c + dc < cols
                   and (walls is None or not walls[r + dr, c + dc])]
        if not options:
            break
        r, c = options[int(rng.integers(len(options)))]
        out.append((r, c))
    return tuple(out)


def greedy_leg(pmf: FloatArray, start: Cell, steps: int, *, avoid: Sequence[Cell] = (),
               walls: BoolArray | None = None) -> tuple[Cell, ...]:
    """Fly toward the nearest most-uncertain cell (``0.5 - |0.5 - p|`` within 0.01 of the grid's maximum).

    Re-targets after each cell (the cell just read is treated as known); ``avoid`` are cells other drones claim.
    With ``walls``, only cells reachable from ``start`` are targets and the drone flies around the walls.
    """
    unc = 0.5 - np.abs(0.5 - np.asarray(pmf, dtype=np.float64))
    unc = unc.copy()
    for cell in avoid:
        unc[cell] = 0.0
    reach = np.ones(unc.shape, dtype=bool) if walls is None else reachable(walls, start)
    unc[~reach] = 0.0
    cols = unc.shape[1]
    rr, cc = np.indices(unc.shape)
    r, c = start
    out: list[Cell] = []
    unc[r, c] = 0.0
    for _ in range(steps):
        top = unc.max()
        cand = (unc >= top - 0.01) & reach
        dist = np.abs(rr - r) + np.abs(cc - c)
        dist = np.where(cand & (dist > 0), dist, np.iinfo(np.int64).max)
        if int(dist.min()) == np.iinfo(np.int64).max:
            # no other cell to fly to: a one-cell grid or a walled-in drone (with p in [0, 1] some other
            # reachable cell is always within 0.01 of the top: the top itself, or every cell when all are known)
            break
        flat = int(np.argmin(dist))
        goal = (flat // cols, flat % cols)
        r, c = walk_to((r, c), goal, walls)[0]
        unc[r, c] = 0.0
        out.append((r, c))
    return tuple(out)
