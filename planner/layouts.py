"""The ``hindsight`` person planner's target layouts and what a route costs in each.

:meth:`Layouts.draw` samples a few hundred layouts from the belief (:mod:`planner.sampling`: exactly the targets
left when their number is known, else the count drawn too, on a window around the person on large grids). A
:class:`Walker` follows a route through all of them at once: which targets are left in each layout, how many the
person stepped off without acting; :meth:`Layouts.costs` is then each layout's cost of the rest of the round (one
action per step, one act per target left, the shortest walk through them from :mod:`planner.tour`, and the
detonation cost of every target left behind). :mod:`planner.hindsight` chooses the route with them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planner.sampling import sample_any_count, sample_exact
from planner.tour import EXACT_TARGETS, TourTable

Cell = tuple[int, int]
FloatArray = npt.NDArray[np.floating]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]
#: Held-Karp tables are capped at about this many entries (layouts x subsets x targets): fewer layouts for
#: many targets.
TABLE_BUDGET = 300_000


@dataclass(frozen=True, eq=False)
class Group:
    """Layouts with the same number of targets: their cells ``(M, k)`` (flat indices) and their walks."""

    cells: IntArray
    table: TourTable


@dataclass(eq=False)
class Walker:
    """The person part-way along a candidate route, in every layout at once: targets still to resolve (bit
    masks per group), detonations so far, actions so far."""

    cell: Cell
    masks: list[IntArray]
    detonated: list[IntArray]
    actions: int = 0
    extra: list[FloatArray] | None = None
    entered: bool = False


_POPCOUNT = np.array([i.bit_count() for i in range(1 << 12)], dtype=np.int64)


def _popcount(x: IntArray, k: int) -> IntArray:
    if k <= 12:
        small: IntArray = _POPCOUNT[x]
        return small
    out: IntArray = ((x[:, None] >> np.arange(k)[None, :]) & 1).sum(axis=1)
    return out


#: On grids of at most this many cells x layouts, each group's bits are tabled for every cell at once.
BIT_TABLE_BUDGET = 1 << 18


def _bit_table(cells: IntArray, n_cells: int) -> IntArray:
    """``(n_cells, M)``: for every cell, each layout's bit of the target there (0 if none) (``cells`` ``(M, k)``
    flat indices)."""
    m = int(cells.shape[0])
    table = np.zeros((n_cells, m), dtype=np.int64)
    rows = np.arange(m)
    for j in range(int(cells.shape[1])):
        table[cells[:, j], rows] = np.int64(1) << j  # a layout's cells are distinct
    table.setflags(write=False)
    return table


class Layouts:
    """Sampled target layouts and the hindsight cost of a route in each."""

    def __init__(self, groups: Sequence[Group], shape: tuple[int, int], *, detonation_cost: float,
                 pmf: FloatArray | None = None, enter_cost: float = 0.0, pass_risk: float = 0.0) -> None:
        self.groups = tuple(groups)
        self.shape = shape
        self.detonation_cost = detonation_cost
        self.size = sum(int(g.cells.shape[0]) for g in self.groups)
        # stepping onto a cell this likely commits the person to act there (leaving would cost more)
        self.commits = (np.asarray(pmf, dtype=np.float64) > 1.0 / (1.0 + detonation_cost)) if pmf is not None \
            else np.zeros(shape, dtype=np.bool_)
        self.enter_cost = enter_cost
        self.pass_risk = pass_risk
        self._bits: dict[tuple[int, int], IntArray] = {}
        self._bit_tables: dict[int, IntArray] = {}

    @classmethod
    def draw(cls, pmf: FloatArray, *, count: int | None, n_samples: int, rng: np.random.Generator,
             person: Cell, detonation_cost: float, enter_cost: float = 0.0, pass_risk: float = 0.0,
             whole_grid_cells: int = 128 * 128, window_targets: float = 6.0) -> Layouts:
        """Layouts on the live cells of ``pmf`` ``(rows, cols)`` with ``count`` targets left (None: unknown).

        With a known count on a grid of at most ``whole_grid_cells`` cells: exactly ``count`` targets on the
        whole grid. Otherwise (unknown count, or a large grid): layouts of a window around the person, the
        largest of radius 4, 8, ..., 64 expected to hold at most ``window_targets`` (radius 4 at least), the
        count in the window drawn too; targets beyond the window are left to later plans.
        """
        shape = (int(pmf.shape[0]), int(pmf.shape[1]))
        full = np.asarray(pmf, dtype=np.float64)
        r0, c0 = 0, 0
        if count is not None and full.size <= whole_grid_cells:
            flat = full.ravel()
            k = min(count, int(np.count_nonzero(flat > 0)))
            by_count = {k: sample_exact(flat, k, _budget(n_samples, k), rng)}
            sub_cols = shape[1]
        else:
            r0, r1, c0, c1 = _sampling_window(full, person, window_targets)
            sub = full[r0:r1, c0:c1]
            sub_cols = c1 - c0
            by_count = sample_any_count(sub.ravel(), n_samples, rng)
        groups = []
        for k, local in sorted(by_count.items()):
            local = local[:_budget(local.shape[0], k)]
            rc = np.stack([local // sub_cols + r0, local % sub_cols + c0], axis=-1)
            cells = rc[..., 0] * shape[1] + rc[..., 1]
            groups.append(Group(cells=cells, table=TourTable(rc, start=person, grid=shape)))
        return cls(groups, shape, detonation_cost=detonation_cost, pmf=np.asarray(pmf).reshape(shape),
                   enter_cost=enter_cost, pass_risk=pass_risk)

    # -- the walker -------------------------------------------------------------------------------------------
    def start(self, cell: Cell) -> Walker:
        return Walker(cell=cell, masks=[np.full(g.cells.shape[0], g.table.full, dtype=np.int64) for g in self.groups],
                       detonated=[np.zeros(g.cells.shape[0], dtype=np.int64) for g in self.groups])

    def _bit(self, g: Group, cell: Cell) -> IntArray:
        """``(M,)``: each layout's bit of the target on ``cell`` (0 if none there)."""
        flat = cell[0] * self.shape[1] + cell[1]
        key = (id(g), flat)
        out = self._bits.get(key)
        if out is None:
            table = self._bit_tables.get(id(g))
            if table is None and self.shape[0] * self.shape[1] * g.cells.shape[0] <= BIT_TABLE_BUDGET:
                table = self._bit_tables[id(g)] = _bit_table(g.cells, self.shape[0] * self.shape[1])
            if table is not None:
                out = table[flat]
            else:
                hit = g.cells == flat
                out = (hit.astype(np.int64) << np.arange(g.cells.shape[1], dtype=np.int64)[None, :]).sum(axis=1)
            self._bits[key] = out
        return out

    def _left(self, w: Walker) -> tuple[list[IntArray], list[IntArray]]:
        """Each group's masks and detonations once the person steps off ``w.cell``: a target left there unacted
        detonates."""
        masks, det = [], []
        for g, m, d in zip(self.groups, w.masks, w.detonated, strict=True):
            boom = self._bit(g, w.cell) & m
            masks.append(m & ~boom)
            det.append(d + _popcount(boom, g.table.k))
        return masks, det

    def _extra_on(self, w: Walker, to: Cell) -> list[FloatArray] | None:
        """The walker's extra charges after stepping onto ``to`` (None: none anywhere): where no target is there,
        the act a likely cell commits the person to is wasted."""
        if not (self.enter_cost > 0 and bool(self.commits[to])):
            return w.extra
        return [(w.extra[i] if w.extra is not None else 0.0) + self.enter_cost * ((self._bit(g, to) & m) == 0)
                for i, (g, m) in enumerate(zip(self.groups, w.masks, strict=True))]

    def moved(self, w: Walker, to: Cell) -> Walker:
        """Step from ``w.cell`` to ``to``: a target left behind unacted detonates."""
        return self.step(w, [to], act=False)[0]

    def acted(self, w: Walker) -> Walker:
        return self.step(w, [], act=True)[0]

    def step(self, w: Walker, dests: Sequence[Cell], *, act: bool) -> list[Walker]:
        """The walkers one action on from ``w``: acting on ``w.cell`` (first, if ``act``), then stepping onto each
        of ``dests``. Either way no target is left on ``w.cell`` (acted on, or gone off), so they share their
        masks (and the moves their detonations): :meth:`costs_of` prices them together."""
        masks, det = self._left(w)
        out = [Walker(cell=w.cell, masks=masks, detonated=list(w.detonated), actions=w.actions + 1,
                       extra=w.extra)] if act else []
        return out + [Walker(cell=to, masks=masks, detonated=det, actions=w.actions + 1, extra=self._extra_on(w, to),
                              entered=True) for to in dests]

    def costs(self, w: Walker) -> FloatArray:
        """``(layouts,)``: actions so far, detonation costs, one act per target left and the walk through them."""
        out: FloatArray = self.costs_of([w])[0]
        return out

    def costs_of(self, walkers: Sequence[Walker]) -> FloatArray:
        """``(len(walkers), layouts)``: :meth:`costs` of walkers with the same masks and actions (those of one
        :meth:`step`, or one walker), priced together."""
        if not self.size:
            return np.zeros((len(walkers), 0))
        first = walkers[0]
        cells = [w.cell for w in walkers]
        # per group, for each walker that may pass risky: the layouts with a target still on its cell
        rows = [row for row, w in enumerate(walkers) if self._may_pass(w)]
        here = [{row: (self._bit(g, cells[row]) & m) != 0 for row in rows}
                for g, m in zip(self.groups, first.masks, strict=True)]
        risky = {row for row in rows if self._passing(sum(int(np.count_nonzero(h[row])) for h in here))}
        parts = []
        for i, (g, m) in enumerate(zip(self.groups, first.masks, strict=True)):
            pop = _popcount(m, g.table.k)
            bases: dict[int, FloatArray] = {}
            for w in walkers:  # the detonations differ between acting and moving on
                d = w.detonated[i]
                if id(d) not in bases:
                    bases[id(d)] = first.actions + self.detonation_cost * d + pop
            base = bases[id(first.detonated[i])] if len(bases) == 1 else np.stack(
                [bases[id(w.detonated[i])] for w in walkers])
            cost = base + g.table.walks(cells, m)
            for row, w in enumerate(walkers):
                if row in risky:  # the person will walk on without acting: where a target is here, it goes off
                    cost[row] = cost[row] + self.pass_risk * self.detonation_cost * here[i][row]
                if w.extra is not None:
                    cost[row] = cost[row] + w.extra[i]
            parts.append(cost)
        return parts[0] if len(parts) == 1 else np.concatenate(parts, axis=1)

    def _may_pass(self, w: Walker) -> bool:
        """Whether a risky pass is priced at all for the walker: it just stepped onto its cell, and passing is
        charged (``pass_risk`` and the detonation cost above 0)."""
        return bool(self.pass_risk) and w.entered and self.detonation_cost > 0

    def _passing(self, hits: int) -> bool:
        """Whether a walker that just stepped onto a cell will leave it without acting (``hits``, the layouts
        with a target left there, fewer than ``1 / detonation_cost`` of them): the clairvoyant walk acts there
        only in the layouts with a target, the person cannot tell which."""
        return 0.0 < hits / self.size < 1.0 / self.detonation_cost

    def share(self, cell: Cell, w: Walker | None = None) -> float:
        """The share of the layouts with a target still on ``cell`` (given the walker's progress)."""
        if not self.size:
            return 0.0
        hits = 0
        for i, g in enumerate(self.groups):
            bit = self._bit(g, cell)
            if w is not None:
                bit = bit & w.masks[i]
            hits += int(np.count_nonzero(bit))
        return hits / self.size

    def shares(self) -> FloatArray:
        """``(rows, cols)``: the share of the layouts with a target on each cell."""
        counts = np.zeros(self.shape[0] * self.shape[1], dtype=np.float64)
        for g in self.groups:
            counts += np.bincount(g.cells.ravel(), minlength=counts.size)
        return (counts / max(self.size, 1)).reshape(self.shape)

    def anything_left(self, w: Walker) -> bool:
        return any(bool(np.any(m)) for m in w.masks)


#: Layouts of more than EXACT_TARGETS targets (heuristic walks, one order per layout) are capped at this many.
HEURISTIC_LAYOUTS = 48


def _budget(n: int, k: int) -> int:
    if k > EXACT_TARGETS:
        return min(n, HEURISTIC_LAYOUTS)
    return min(n, max(16, TABLE_BUDGET // ((1 << k) * k))) if k else n


def _sampling_window(pmf: FloatArray, person: Cell, targets: float) -> tuple[int, int, int, int]:
    """The largest window of radius 4, 8, ..., 64 around the person expected to hold at most ``targets``
    (radius 4 at least): few enough targets that the layouts' walks stay exact."""
    rows, cols = pmf.shape
    best: tuple[int, int, int, int] | None = None
    for radius in (4, 8, 16, 32, 64):
        r0, r1 = max(0, person[0] - radius), min(rows, person[0] + radius + 1)
        c0, c1 = max(0, person[1] - radius), min(cols, person[1] + radius + 1)
        if best is not None and float(pmf[r0:r1, c0:c1].sum()) > targets:
            break
        best = (r0, r1, c0, c1)
        if r1 - r0 == rows and c1 - c0 == cols:
            break
    assert best is not None
    return best


__all__ = ["BIT_TABLE_BUDGET", "HEURISTIC_LAYOUTS", "TABLE_BUDGET", "Group", "Layouts", "Walker"]
