"""The ``lookahead`` drone planner: the next leg chosen together with the best leg after it.

Each cell is worth the expected entropy reduction of one reading, weighted up near the person and on their
route (:func:`planner.legs.mars_value`). A drone's next leg of ``k`` cells is the one that is best together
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

import functools
from dataclasses import dataclass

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


@dataclass(frozen=True, eq=False)
class _Pairs:
    """For legs of ``k`` cells, on a ``(6k + 1)``-square window centred on the drone (none of it depends on where
    the drone is), flat window indices of the cells that count, one array per position ``j`` along a leg (a cell
    that does not count is the extra zero entry after the window, :func:`_zero_padded`): of the first legs
    ``first (S,)`` (first visits), of every pair's second leg ``second (S, S)`` (first visits not read on the
    first leg) and of the single legs from each cell within ``2k`` of the centre ``third (D, S)`` (first
    visits); the offsets of the first legs ``offsets (S, k, 2)``, of the pairs' ends ``ends (S, S, 2)`` and
    where each end is among the ``D`` cells ``end_at (S, S)``."""

    offsets: IntArray
    first: tuple[IntArray, ...]
    second: tuple[IntArray, ...]
    third: tuple[IntArray, ...]
    ends: IntArray
    end_at: IntArray


@functools.lru_cache(maxsize=8)
def _pairs(k: int) -> _Pairs:
    offsets, first = _sequences(k)
    second = offsets[:, None, -1:, :] + offsets[None, :, :, :]
    seen = (second[:, :, :, None, :] == offsets[:, None, None, :, :]).all(axis=-1).any(axis=-1)
    size, centre = 6 * k + 1, 3 * k
    span = np.arange(-2 * k, 2 * k + 1)
    er, ec = np.meshgrid(span, span, indexing="ij")
    near = np.abs(er) + np.abs(ec) <= 2 * k  # the cells a pair of legs can end on
    third = np.stack([er[near][:, None, None] + offsets[..., 0], ec[near][:, None, None] + offsets[..., 1]], axis=-1)
    at = np.full(near.shape, -1, dtype=np.int64)
    at[near] = np.arange(int(near.sum()))
    ends = second[:, :, -1, :]

    def flat(rel: IntArray, counts: npt.NDArray[np.bool_]) -> tuple[IntArray, ...]:
        index = np.where(counts, (centre + rel[..., 0]) * size + centre + rel[..., 1], size * size)
        return tuple(np.ascontiguousarray(index[..., j]) for j in range(k))

    return _Pairs(offsets=offsets, first=flat(offsets, first), second=flat(second, first[None, :, :] & ~seen),
                  third=flat(third, np.broadcast_to(first, third.shape[:-1])), ends=ends,
                  end_at=at[ends[..., 0] + 2 * k, ends[..., 1] + 2 * k])


def _zero_padded(win: FloatArray) -> FloatArray:
    """The window's cells, flat, then a 0 (where a leg's cell does not count)."""
    return np.append(win.ravel(), 0.0)


def _leg_sums(flat_win: FloatArray, cells: tuple[IntArray, ...]) -> FloatArray:
    """The legs' values: their counted cells summed in order along the leg."""
    out = flat_win[cells[0]]
    for at in cells[1:]:
        out = out + flat_win[at]
    return out


def best_two_leg(value: FloatArray, here: Cell, steps: int, gamma: float, *, tail_weight: float = 1.0,
                 tail: FloatArray | None = None, walls: BoolArray | None = None) -> tuple[Cell, ...]:
    """The drone's next ``steps`` cells from ``here`` (see the module text); ``tail`` is ``T`` when already
    computed for ``value``. No leg enters ``walls`` ``(rows, cols)`` (outside the area, no-go); from a cell with
    no open neighbour the leg is empty."""
    rows, cols = int(value.shape[0]), int(value.shape[1])
    k = min(steps, EXHAUSTIVE)
    reach = 3 * k
    wall = np.asarray(walls, dtype=np.bool_) if walls is not None else None
    val = np.asarray(value, dtype=np.float64)
    if wall is not None:
        val = np.where(wall, 0.0, val)
    # the cells within ``reach`` of the drone, centred; off the grid and walls are -inf (no leg goes there)
    size = 2 * reach + 1
    win = np.full((size, size), -np.inf)
    r0, r1 = max(0, here[0] - reach), min(rows, here[0] + reach + 1)
    c0, c1 = max(0, here[1] - reach), min(cols, here[1] + reach + 1)
    wr, wc = r0 - here[0] + reach, c0 - here[1] + reach
    inner = val[r0:r1, c0:c1]
    if wall is not None:
        inner = np.where(wall[r0:r1, c0:c1], -np.inf, inner)
    win[wr:wr + r1 - r0, wc:wc + c1 - c0] = inner
    pr = _pairs(k)
    # a leg is valid when every cell it enters first is (a revisit is of a cell already entered): the sums over
    # first visits are -inf exactly for the legs that leave the grid or enter a wall
    flat_win = _zero_padded(win)
    v1 = _leg_sums(flat_win, pr.first)
    if not np.isfinite(v1).any():
        return ()
    v2 = _leg_sums(flat_win, pr.second)  # cells also on the first leg are valid with it
    # B: the best single leg from every cell within 2k of the drone (a bound for a third leg)
    legs3 = _leg_sums(flat_win, pr.third).max(axis=-1)
    bound = np.where(np.isfinite(legs3), legs3, 0.0)
    score = v1[:, None] + gamma * v2 + gamma ** 2 * bound[pr.end_at]
    if tail_weight:
        t = tail if tail is not None else cone_max(val, gamma ** (1.0 / k))
        gr = np.clip(here[0] + pr.ends[..., 0], 0, rows - 1)
        gc = np.clip(here[1] + pr.ends[..., 1], 0, cols - 1)
        score = score + tail_weight * gamma ** 3 * t[gr, gc]
    pick = int(np.argmax(score.max(axis=1)))
    leg = [(here[0] + int(dr), here[1] + int(dc)) for dr, dc in pr.offsets[pick]]
    # legs longer than the exhaustive part: the rest greedily, each next cell the best unread neighbour
    rest = val.copy()
    for cell in leg:
        rest[cell] = 0.0
    while len(leg) < steps:
        r, c = leg[-1]
        near = [(r + dr, c + dc) for dr, dc in ((-1, 0), (1, 0), (0, 1), (0, -1))
                if 0 <= r + dr < rows and 0 <= c + dc < cols and (wall is None or not wall[r + dr, c + dc])]
        if not near:
            break
        nxt = max(near, key=lambda x: float(rest[x]))
        rest[nxt] = 0.0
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
