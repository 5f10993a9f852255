"""Moving around walls: which cells can be reached, shortest walks, and a boustrophedon sweep of open cells.

``walls`` is always a bool array of shape ``(rows, cols)``, True where nobody may go (outside the search area or
in a no-go zone; :attr:`mission.MissionConfig.walls`). Moves are one cell N/S/E/W.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from planner.errors import PlanningError
from planner.mdp import MOVE_DELTAS

Cell = tuple[int, int]
BoolArray = npt.NDArray[np.bool_]


def reachable(walls: BoolArray, start: Cell) -> BoolArray:
    """``(rows, cols)``: the open cells connected to ``start`` by N/S/E/W moves (``start`` included)."""
    open_ = ~np.asarray(walls, dtype=np.bool_)
    labels, _ = ndimage.label(open_)
    mark = labels[start]
    if mark == 0:
        out = np.zeros(open_.shape, dtype=np.bool_)
        out[start] = True
        return out
    return np.asarray(labels == mark)


def unreachable(walls: BoolArray, start: Cell) -> BoolArray:
    """``(rows, cols)``: open cells ``start`` cannot reach (cut off by no-go zones or the area's shape)."""
    return np.asarray(~np.asarray(walls, dtype=np.bool_) & ~reachable(walls, start))


def shortest_path(walls: BoolArray | None, start: Cell, goal: Cell) -> list[Cell]:
    """A shortest N/S/E/W walk from ``start`` to ``goal`` through open cells, ``start`` excluded.

    Breadth-first, stopping at ``goal``; ties go to the move order N, S, E, W. Raises :class:`PlanningError`
    when ``goal`` cannot be reached (it is a wall, or walled off).
    """
    if walls is None:
        return _manhattan(start, goal)
    wall = np.asarray(walls, dtype=np.bool_)
    rows, cols = wall.shape
    if wall[goal]:
        raise PlanningError(f"cell {goal} is outside the search area or in a no-go zone")
    if start == goal:
        return []
    parent = np.full(rows * cols, -1, dtype=np.int64)
    s0, g0 = start[0] * cols + start[1], goal[0] * cols + goal[1]
    parent[s0] = s0
    queue: deque[int] = deque([s0])
    while queue:
        s = queue.popleft()
        r, c = divmod(s, cols)
        for dr, dc in MOVE_DELTAS:
            nr, nc = r + dr, c + dc
            if 0 <= nr < rows and 0 <= nc < cols and not wall[nr, nc]:
                n = nr * cols + nc
                if parent[n] < 0:
                    parent[n] = s
                    if n == g0:
                        queue.clear()
                        break
                    queue.append(n)
    if parent[g0] < 0:
        raise PlanningError(f"cell {goal} cannot be reached from {start}: no-go zones or the area's edge wall it off")
    out: list[Cell] = []
    s = g0
    while s != s0:
        out.append((int(s // cols), int(s % cols)))
        s = int(parent[s])
    return out[::-1]


def _manhattan(start: Cell, goal: Cell) -> list[Cell]:
    r, c = start
    out: list[Cell] = []
    while r != goal[0]:
        r += 1 if goal[0] > r else -1
        out.append((r, c))
    while c != goal[1]:
        c += 1 if goal[1] > c else -1
        out.append((r, c))
    return out


def sweep_around(walls: BoolArray, start: Cell, *, rows: tuple[int, int] | None = None) -> list[Cell]:
    """A boustrophedon over the open cells of rows ``[lo, hi)`` that ``start`` can reach, from the band's
    corner cell nearest ``start``, each gap between two consecutive cells walked by :func:`shortest_path`.

    Every reachable open cell of the band appears; cells walked through between them appear again. ``start``
    is not in the list. Unreachable cells are left out (see :func:`unreachable`).
    """
    wall = np.asarray(walls, dtype=np.bool_)
    n_rows, _cols = wall.shape
    lo, hi = rows if rows is not None else (0, n_rows)
    ok = reachable(wall, start)
    band_rows = [r for r in range(lo, hi) if ok[r].any()]
    if not band_rows:
        return []
    top, bottom = band_rows[0], band_rows[-1]

    def ends(r: int) -> tuple[Cell, Cell]:
        cs = np.flatnonzero(ok[r])
        return (r, int(cs[0])), (r, int(cs[-1]))

    corners = [*ends(top), *ends(bottom)]
    corner = min(corners, key=lambda k: (abs(k[0] - start[0]) + abs(k[1] - start[1]), k))
    order = band_rows if corner[0] == top else band_rows[::-1]
    eastward = corner == ends(corner[0])[0]
    targets: list[Cell] = []
    for r in order:
        cs = np.flatnonzero(ok[r])
        targets.extend((r, int(c)) for c in (cs if eastward else cs[::-1]))
        eastward = not eastward
    path: list[Cell] = []
    here = start
    for cell in targets:
        if cell == here:
            continue
        if abs(cell[0] - here[0]) + abs(cell[1] - here[1]) == 1:
            path.append(cell)
        else:
            path.extend(shortest_path(wall, here, cell))
        here = cell
    return path


__all__ = ["reachable", "shortest_path", "sweep_around", "unreachable"]
