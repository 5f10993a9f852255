"""The ``lookahead`` drone planner: the next leg chosen together with the best leg after it.

Each cell is worth the expected entropy reduction of one reading, weighted up near the person and on their
route (:func:`planner.step.mars_value`). A drone's next leg of ``k`` cells is the one that is best together
with the best second leg from its end:

    score(L1, L2) = v(L1) + g v(L2 minus the cells of L1) + g^2 B(end of L2) + g^3 T(end of L2)

where ``v`` sums the cells of a leg once each, ``B(e)`` is the best single leg from ``e`` on the same values
(a bound for a third leg, overlaps ignored) and ``T(e) = max_c value(c) * g^(d(e, c) / k)`` the discounted best
cell anywhere (so a drone with nothing worth reading nearby heads for the nearest cell that is). Exhaustive over
the ``4^k x 4^k`` pairs for ``k <= 3``; longer legs take the first 3 cells this way and the rest greedily. All
of it is computed on a window of ``3 k`` cells around the drone (``T`` on the whole grid by two passes of an L1
max-plus transform), so the cost does not grow with the grid.

Several drones plan in id order; each counts the cells earlier drones read this turn as read (value 0).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from planner.robot import _sequences

Cell = tuple[int, int]
FloatArray = npt.NDArray[np.floating]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]
EXHAUSTIVE = 3


def cone_max(value: FloatArray, decay: float) -> FloatArray:
    """``T[e] = max_c value[c] * decay^(d(e, c))`` (Manhattan ``d``, ``0 < decay < 1``), exactly, in
    ``O(cells)``: a max-plus transform in log space, one forward and one backward pass per axis."""
    with np.errstate(divide="ignore"):
        f = np.log(np.maximum(np.asarray(value, dtype=np.float64), 0.0))
    lam = -float(np.log(decay))
    for axis in (1, 0):
        g = np.moveaxis(f, axis, 0).copy()
        for i in range(1, g.shape[0]):
            np.maximum(g[i], g[i - 1] - lam, out=g[i])
        for i in range(g.shape[0] - 2, -1, -1):
            np.maximum(g[i], g[i + 1] - lam, out=g[i])
        f = np.moveaxis(g, 0, axis)
    out: FloatArray = np.exp(f)
    return out


def _leg_values(value: FloatArray, starts: IntArray, offsets: IntArray, first: npt.NDArray[np.bool_],
                walls: BoolArray | None = None) -> tuple[FloatArray, IntArray, npt.NDArray[np.bool_]]:
    """For each start ``(..., 2)`` and sequence: the leg's cells ``(..., S, k, 2)``, its value (cells once,
    ``-inf`` off the grid or through a wall) ``(..., S)`` and its validity."""
    rows, cols = value.shape
    cells = starts[..., None, None, :] + offsets
    ok = (cells[..., 0] >= 0) & (cells[..., 0] < rows) & (cells[..., 1] >= 0) & (cells[..., 1] < cols)
    r = np.clip(cells[..., 0], 0, rows - 1)
    c = np.clip(cells[..., 1], 0, cols - 1)
    if walls is not None:
        ok = ok & ~walls[r, c]
    valid = ok.all(axis=-1)
    v = np.where(first, value[r, c], 0.0).sum(axis=-1)
    return np.where(valid, v, -np.inf), cells, valid


def best_two_leg(value: FloatArray, here: Cell, steps: int, gamma: float, *, tail_weight: float = 1.0,
                 tail: FloatArray | None = None, walls: BoolArray | None = None) -> tuple[Cell, ...]:
    """The drone's next ``steps`` cells from ``here`` (see the module text); ``tail`` is ``T`` when already
    computed for ``value``. No leg enters ``walls`` ``(rows, cols)`` (outside the area, no-go); from a cell with
    no open neighbour the leg is empty."""
    rows, cols = int(value.shape[0]), int(value.shape[1])
    k = min(steps, EXHAUSTIVE)
    reach = 3 * k
    r0, r1 = max(0, here[0] - reach), min(rows, here[0] + reach + 1)
    c0, c1 = max(0, here[1] - reach), min(cols, here[1] + reach + 1)
    wall = np.asarray(walls, dtype=np.bool_) if walls is not None else None
    value = np.where(wall, 0.0, value) if wall is not None else value
    sub = np.asarray(value, dtype=np.float64)[r0:r1, c0:c1]
    sub_walls = wall[r0:r1, c0:c1] if wall is not None else None
    start = np.array([here[0] - r0, here[1] - c0], dtype=np.int64)
    offsets, first = _sequences(k)
    v1, cells1, valid1 = _leg_values(sub, start, offsets, first, sub_walls)  # (S,), (S, k, 2)
    if not valid1.any():
        return ()
    end1 = cells1[:, -1, :]
    v2_raw, cells2, valid2 = _leg_values(np.zeros_like(sub), end1, offsets, first, sub_walls)  # validity only
    del v2_raw
    # second-leg cells count once, and only if the first leg did not read them
    seen = (cells2[:, :, :, None, :] == cells1[:, None, None, :, :]).all(axis=-1).any(axis=-1)  # (S, S, k)
    r2 = np.clip(cells2[..., 0], 0, sub.shape[0] - 1)
    c2 = np.clip(cells2[..., 1], 0, sub.shape[1] - 1)
    v2 = np.where(first[None] & ~seen, sub[r2, c2], 0.0).sum(axis=-1)
    # B: the best single leg from every window cell (a bound for a third leg)
    rr, cc = np.indices(sub.shape)
    grid_cells = np.stack([rr, cc], axis=-1).astype(np.int64)
    bound = _leg_values(sub, grid_cells, offsets, first, sub_walls)[0].max(axis=-1)
    bound = np.where(np.isfinite(bound), bound, 0.0)
    score = v1[:, None] + gamma * v2 + gamma ** 2 * bound[r2[..., -1], c2[..., -1]]
    if tail_weight:
        t = tail if tail is not None else cone_max(value, gamma ** (1.0 / k))
        score = score + tail_weight * gamma ** 3 * t[r0:r1, c0:c1][r2[..., -1], c2[..., -1]]
    score = np.where(valid1[:, None] & valid2, score, -np.inf)
    pick = int(np.argmax(score.max(axis=1)))
    leg = [(int(r) + r0, int(c) + c0) for r, c in cells1[pick]]
    # legs longer than the exhaustive part: the rest greedily, each next cell the best unread neighbour
    val = np.asarray(value, dtype=np.float64).copy()
    for cell in leg:
        val[cell] = 0.0
    while len(leg) < steps:
        r, c = leg[-1]
        near = [(r + dr, c + dc) for dr, dc in ((-1, 0), (1, 0), (0, 1), (0, -1))
                if 0 <= r + dr < rows and 0 <= c + dc < cols and (wall is None or not wall[r + dr, c + dc])]
        if not near:
            break
        nxt = max(near, key=lambda x: float(val[x]))
        val[nxt] = 0.0
        leg.append(nxt)
    return tuple(leg)


def lookahead_legs(value: FloatArray, drones: dict[int, Cell], steps: int, gamma: float, *,
                   tail_weight: float = 1.0, walls: BoolArray | None = None) -> dict[int, tuple[Cell, ...]]:
    """Every drone's next leg, in id order; a drone does not count the cells earlier drones read this turn."""
    val = np.asarray(value, dtype=np.float64).copy()
    legs: dict[int, tuple[Cell, ...]] = {}
    for sid in sorted(drones):
        legs[sid] = best_two_leg(val, drones[sid], steps, gamma, tail_weight=tail_weight, walls=walls)
        for cell in legs[sid]:
            val[cell] = 0.0
    return legs


__all__ = ["best_two_leg", "cone_max", "lookahead_legs"]
