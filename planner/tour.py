"""Shortest walks through target sets on the grid (Manhattan distances, open paths: the walk ends at its last
target), batched over many sampled layouts at once.

- Exact, up to :data:`EXACT_TARGETS` targets: Held-Karp over subsets. ``H[m, R, j]`` is the shortest walk that
  starts at target ``j`` of layout ``m`` and visits every target of the subset ``R`` (``j`` in ``R``); the walk
  from a cell ``s`` through ``R`` is then ``min_j d(s, j) + H[m, R, j]``. One table answers every start cell
  and every subset (after an act or a detonation removes a target), filled level by level (subsets of equal
  size at once), vectorized over the layouts.
- Beyond: a heuristic. Each layout's targets get one order (nearest neighbour from the person, then 2-opt on
  the open path); a walk through a subset follows that order from whichever end is nearer. Not optimal; on
  random layouts of 13-16 targets it is within a few percent of the exact tour (tested on small cases).
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]
EXACT_TARGETS = 12
#: On a grid of at most this many cells x targets x layouts, the distances from every cell are tabled at once.
GRID_TABLE_BUDGET = 1 << 18


def manhattan(a: IntArray, b: IntArray) -> IntArray:
    """Distances between ``(..., 2)`` cell arrays (broadcast)."""
    out: IntArray = np.abs(a[..., 0] - b[..., 0]) + np.abs(a[..., 1] - b[..., 1])
    return out


@functools.lru_cache(maxsize=16)
def _levels(k: int) -> tuple[tuple[IntArray, IntArray, IntArray, IntArray], ...]:
    """Per subset size ``L >= 2``: ``(masks (C,), j (C, L), l (C, L, L-1), prev (C, L))`` with ``prev = mask
    without j`` and ``l`` the other members of the mask."""
    out = []
    for size in range(2, k + 1):
        masks, js, ls, prevs = [], [], [], []
        for combo in itertools.combinations(range(k), size):
            mask = sum(1 << b for b in combo)
            masks.append(mask)
            js.append(list(combo))
            ls.append([[x for x in combo if x != j] for j in combo])
            prevs.append([mask & ~(1 << j) for j in combo])
        arrays = (np.array(masks, dtype=np.int64), np.array(js, dtype=np.int64),
                  np.array(ls, dtype=np.int64), np.array(prevs, dtype=np.int64))
        for a in arrays:
            a.setflags(write=False)
        out.append(arrays)
    return tuple(out)


class TourTable:
    """Shortest open walks through every subset of each layout's targets.

    ``targets`` ``(M, k, 2)``: ``M`` layouts of ``k`` target cells each (``k <= EXACT_TARGETS`` exact, else the
    heuristic order; ``exact`` forces either). :meth:`walk` answers "from cell ``s``, through the targets in
    ``mask``". ``start``: where the heuristic orders begin (the person).
    """

    def __init__(self, targets: IntArray, *, start: tuple[int, int] | None = None,
                 exact: bool | None = None, grid: tuple[int, int] | None = None) -> None:
        self.targets = np.asarray(targets, dtype=np.int64)
        if self.targets.ndim != 3 or self.targets.shape[2] != 2:
            raise ValueError(f"targets must be (layouts, k, 2), got shape {self.targets.shape}")
        m, k = int(self.targets.shape[0]), int(self.targets.shape[1])
        self.k = k
        self.exact = k <= EXACT_TARGETS if exact is None else exact
        if self.exact:
            # layouts last: every gather below moves contiguous rows of M values
            dist = manhattan(self.targets.transpose(1, 0, 2)[:, None], self.targets.transpose(1, 0, 2)[None, :])
            dist = dist.astype(np.float64)  # (k, k, M)
            self.h = np.full((1 << k, max(k, 1), m), np.inf, dtype=np.float64)
            for j in range(k):
                self.h[1 << j, j] = 0.0
            for masks, js, ls, prevs in _levels(k):
                # H[mask, j, m] = min_l D[j, l, m] + H[mask - j, l, m]
                best = dist[js[:, :, None], ls] + self.h[prevs[:, :, None], ls]  # (C, L, L-1, M)
                self.h[masks[:, None], js] = best.min(axis=2)
            # walk() reads H[mask_m, :, m] for each layout m: flat indices mask_m * k * M + (j * M + m)
            self._flat = self.h.ravel()
            self._within = np.arange(k)[:, None] * m + np.arange(m)[None, :]  # (k, M)
        else:
            origin = np.asarray(start if start is not None else (0, 0), dtype=np.int64)
            self.order = np.stack([heuristic_order(self.targets[i], origin) for i in range(m)])
        self._by_target = np.ascontiguousarray(self.targets.transpose(2, 1, 0))  # (2, k, M)
        self._to: dict[tuple[int, int], FloatArray] = {}
        self._axis: dict[tuple[int, int], FloatArray] = {}
        # on a small ``grid`` (rows, cols) every cell's distances are tabled at once, on first use
        self._grid = grid if grid is not None and grid[0] * grid[1] * k * m <= GRID_TABLE_BUDGET else None
        self._grid_to: FloatArray | None = None

    @property
    def full(self) -> int:
        return (1 << self.k) - 1

    def to(self, cell: tuple[int, int]) -> FloatArray:
        """``(k, M)``: the distance from ``cell`` to target ``j`` of layout ``m`` (kept: a route prices the same
        cells many times)."""
        grid = self._grid_table()
        if grid is not None:
            at: FloatArray = grid[cell[0], cell[1]]
            return at
        out = self._to.get(cell)
        if out is None:
            out = self._axis_distance(0, cell[0]) + self._axis_distance(1, cell[1])
            out.setflags(write=False)
            self._to[cell] = out
        return out

    def _grid_table(self) -> FloatArray | None:
        """``(rows, cols, k, M)``: :meth:`to` of every cell of the grid (None: no grid, or too large)."""
        if self._grid is not None and self._grid_to is None:
            rows = np.abs(np.arange(self._grid[0])[:, None, None] - self._by_target[0]).astype(np.float64)
            cols = np.abs(np.arange(self._grid[1])[:, None, None] - self._by_target[1]).astype(np.float64)
            self._grid_to = rows[:, None] + cols[None, :]
            self._grid_to.setflags(write=False)
        return self._grid_to

    def _axis_distance(self, axis: int, at: int) -> FloatArray:
        """``(k, M)``: how far each layout's targets are from row (``axis`` 0) or column (1) ``at``."""
        key = (axis, at)
        out = self._axis.get(key)
        if out is None:
            out = np.abs(self._by_target[axis] - at).astype(np.float64)
            self._axis[key] = out
        return out

    def walk(self, start: IntArray, mask: IntArray) -> FloatArray:
        """``(M,)``: the shortest walk from ``start`` (``(2,)`` or ``(M, 2)``) through each layout's targets in
        ``mask`` (``(M,)`` bit masks over the ``k`` targets; 0 = nothing left, walk 0)."""
        m = int(self.targets.shape[0])
        mask = np.broadcast_to(np.asarray(mask, dtype=np.int64), (m,))
        if self.k == 0:
            return np.zeros(m, dtype=np.float64)
        s = np.asarray(start, dtype=np.int64)
        if s.shape == (2,):
            to = self.to((int(s[0]), int(s[1])))
        else:
            apart = manhattan(np.broadcast_to(s, (m, 2))[None, :, :], self._by_target.transpose(1, 2, 0))
            to = apart.astype(np.float64)  # (k, M)
        if self.exact:
            return self._exact_walks(to, mask)
        return np.array([_ordered_walk(self.targets[i], self.order[i], int(mask[i]), to[:, i]) for i in range(m)])

    def walks(self, starts: Sequence[tuple[int, int]], mask: IntArray) -> FloatArray:
        """``(len(starts), M)``: :meth:`walk` from each of ``starts`` through the same ``mask`` ``(M,)``."""
        m = int(self.targets.shape[0])
        if self.k == 0:
            return np.zeros((len(starts), m), dtype=np.float64)
        if self.exact:
            grid = self._grid_table()
            to = np.stack([self.to(c) for c in starts]) if grid is None else \
                grid[[r for r, _ in starts], [c for _, c in starts]]
            return self._exact_walks(to, np.asarray(mask, dtype=np.int64))
        return np.stack([self.walk(np.asarray(c, dtype=np.int64), mask) for c in starts])

    def _exact_walks(self, to: FloatArray, mask: IntArray) -> FloatArray:
        """``min_j to[..., j, m] + H[mask_m, j, m]`` over the targets ``j`` in the mask (the table is infinite
        elsewhere), 0 where the mask is empty; ``to`` ``(..., k, M)``."""
        rest = self._flat[mask * (self.k * mask.shape[0]) + self._within]  # (k, M)
        out = (to + rest).min(axis=-2)
        return np.where(mask == 0, 0.0, out)


def _ordered_walk(targets: IntArray, order: IntArray, mask: int, to: FloatArray) -> float:
    """The walk through the targets of ``mask`` in ``order``, entered from the nearer end."""
    members = [int(t) for t in order if (mask >> int(t)) & 1]
    if not members:
        return 0.0
    inner = 0.0
    for a, b in itertools.pairwise(members):
        inner += float(abs(targets[a, 0] - targets[b, 0]) + abs(targets[a, 1] - targets[b, 1]))
    return inner + min(float(to[members[0]]), float(to[members[-1]]))


def heuristic_order(targets: IntArray, start: IntArray) -> IntArray:
    """An order of ``targets`` ``(k, 2)`` for an open walk from ``start``: nearest neighbour, then 2-opt."""
    k = int(targets.shape[0])
    if k == 0:
        return np.zeros(0, dtype=np.int64)  # nothing to visit
    d = manhattan(targets[:, None, :], targets[None, :, :])
    left = set(range(k))
    here_d = manhattan(targets, np.asarray(start, dtype=np.int64)[None, :])
    order: list[int] = []
    cur = -1
    while left:
        dist = here_d if cur < 0 else d[cur]
        cur = min(left, key=lambda t: (int(dist[t]), t))
        order.append(cur)
        left.remove(cur)

    def length(seq: list[int]) -> int:
        total = int(here_d[seq[0]])
        return total + sum(int(d[a, b]) for a, b in itertools.pairwise(seq))

    best = length(order)
    improved = True
    while improved:
        improved = False
        for i in range(k - 1):
            for j in range(i + 1, k):
                cand = order[:i] + order[i:j + 1][::-1] + order[j + 1:]
                c = length(cand)
                if c < best:
                    order, best, improved = cand, c, True
    return np.array(order, dtype=np.int64)


__all__ = ["EXACT_TARGETS", "GRID_TABLE_BUDGET", "TourTable", "heuristic_order", "manhattan"]
