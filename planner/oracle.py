"""The oracle: the fewest person actions (moves plus one act per target) that act on every true target.

Exact: the person's shortest tour from ``start`` through all targets (Manhattan distances on the grid, or
breadth-first walking distances around ``walls``; a shortest walk between two targets that crosses a third only
makes visiting that one first no worse), solved by dynamic programming over subsets of targets (Held-Karp),
``O(2^K K^2)``; fine up to ~16 targets.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from planner.errors import PlanningError
from planner.reach import shortest_path

Cell = tuple[int, int]
MAX_TARGETS = 16


def _d(a: Cell, b: Cell) -> int:
    return abs(a[0] - b[0]) + abs(a[1] - b[1])


def oracle_moves(start: Cell, targets: Sequence[Cell], *, walls: npt.NDArray[np.bool_] | None = None) -> int:
    """Fewest actions (steps + acts) that act on every cell of ``targets`` starting from ``start``, walking
    around ``walls`` ``(rows, cols)`` when given (a target that cannot be reached raises PlanningError)."""
    cells: list[Cell] = list(dict.fromkeys((int(t[0]), int(t[1])) for t in targets))
    k = len(cells)
    if k == 0:
        return 0
    if k > MAX_TARGETS:
        raise PlanningError(f"the exact oracle handles at most {MAX_TARGETS} targets, got {k}")
    if walls is not None:
        spots = [start, *cells]
        table = {(a, b): len(shortest_path(walls, a, b)) for a in spots for b in spots}

        def dist(a: Cell, b: Cell) -> int:
            return table[(a, b)]
    else:
        dist = _d
    inf = 1 << 30
    best = [[inf] * k for _ in range(1 << k)]  # best[mask][j]: shortest walk covering mask, ending at j
    for j, t in enumerate(cells):
        best[1 << j][j] = dist(start, t)
    for mask in range(1, 1 << k):
        row = best[mask]
        for j in range(k):
            cost = row[j]
            if cost >= inf or not mask >> j & 1:
                continue
            for m in range(k):
                if mask >> m & 1:
                    continue
                nxt = mask | 1 << m
                c = cost + dist(cells[j], cells[m])
                best[nxt][m] = min(best[nxt][m], c)
    return min(best[(1 << k) - 1]) + k
