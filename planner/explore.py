"""The ``hindsight`` person's exploring mode on large grids (off by default: ``sample_explore_above_cells``).

While no cell is likely yet, the route walks to the unresolved cell with the best ``p * discount ** distance``
(the greedy person's rule) instead of the layouts' route, and the layouts decide whether to act there
(:func:`planner.hindsight.choose`).
"""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import numpy.typing as npt

from planner.human import Route
from planner.mdp import MOVE_DELTAS, MOVES
from planner.reach import reachable, shortest_path

Cell = tuple[int, int]
FloatArray = npt.NDArray[np.floating]
BoolArray = npt.NDArray[np.bool_]


def explore_score(live: FloatArray, person: Cell, cell: Cell, discount: float) -> float:
    """``p * discount ** distance`` of ``cell`` seen from ``person`` (``live``: the unresolved cells' p)."""
    return float(live[cell]) * discount ** (abs(cell[0] - person[0]) + abs(cell[1] - person[1]))


def explore_goal(live: FloatArray, person: Cell, *, discount: float, walls: BoolArray | None = None,
                 heading: str | None = None) -> Cell | None:
    """The cell of ``live`` ``(rows, cols)`` (the unresolved cells' probabilities, 0 elsewhere) other than
    ``person`` with the best ``p * discount ** distance`` (Manhattan; among the cells ``person`` can reach
    around ``walls``), or None if no such cell has ``p > 0``. Exact ties (unread cells at the same distance)
    go to the cell furthest along ``heading`` (the person's last move: they walk on instead of back and forth
    over cells nobody has read), then to the first in row-major order."""
    rr, cc = np.indices(live.shape)
    dist = np.abs(rr - person[0]) + np.abs(cc - person[1])
    score = np.asarray(live, dtype=np.float64) * discount ** dist
    score[person] = 0.0
    if walls is not None:
        score = np.where(reachable(np.asarray(walls, dtype=np.bool_), person), score, 0.0)
    best = float(score.max())
    if best <= 0.0:
        return None
    tied = score == best
    if heading is not None:
        dr, dc = MOVE_DELTAS[MOVES.index(heading)]
        along = np.where(tied, (rr - person[0]) * dr + (cc - person[1]) * dc, np.iinfo(np.int64).min)
        tied = along == along.max()
    flat = int(np.argmax(tied))
    return (flat // live.shape[1], flat % live.shape[1])


def walk_route(start: Cell, goal: Cell, walls: BoolArray | None = None) -> Route:
    """A shortest walk from ``start`` to ``goal`` (around ``walls``), then an act there."""
    path = [start, *shortest_path(walls, start, goal)]
    names = dict(zip(MOVE_DELTAS, MOVES, strict=True))
    moves = tuple(names[(b[0] - a[0], b[1] - a[1])] for a, b in pairwise(path))
    return Route(start=start, actions=(*moves, "act"), path=tuple(path))


__all__ = ["explore_goal", "explore_score", "walk_route"]
