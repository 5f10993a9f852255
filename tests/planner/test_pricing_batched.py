"""The ``hindsight`` pricing's shortcuts give what the definitions give: a route step's actions priced together
equal each priced alone and a layout-by-layout reference, the cell tables (bits, distances) equal the direct
computation and belong to their own layouts, and the route equals the one picked option by option."""

from __future__ import annotations

import itertools
import tracemalloc

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner import layouts
from planner.hindsight import _moves_from, plan_route
from planner.layouts import Layouts, Walker
from planner.tour import TourTable, manhattan
from tests.planner.test_hindsight_exact import _layouts as hand_made
from tests.planner.test_tour import brute_walk

Cell = tuple[int, int]
SHAPE = (4, 5)


def _layouts(per_layout: list[list[Cell]], **kw: object) -> Layouts:
    """One group per number of targets, on a 4 x 5 grid."""
    return hand_made(per_layout, SHAPE, **kw)


def _in_group_order(per_layout: list[list[Cell]]) -> list[list[Cell]]:
    """The layouts in the order :class:`Layouts` prices them (by their number of targets)."""
    return sorted(per_layout, key=len)


def _reference(per_layout: list[list[Cell]], start: Cell, actions: list[str | Cell], *, detonation_cost: float,
               pass_risk: float, enter_cost: float, commits: np.ndarray) -> list[float]:
    """Each layout's cost after ``actions`` ("act" or the cell stepped onto), from the definitions."""
    left = [set(t) for t in per_layout]
    cell, det, extra, entered = start, [0] * len(left), [0.0] * len(left), False
    for a in actions:
        if a == "act":
            for s in left:
                s.discard(cell)
            entered = False
            continue
        assert isinstance(a, tuple)
        for i, s in enumerate(left):
            if cell in s:
                s.discard(cell)
                det[i] += 1
            if enter_cost > 0 and commits[a] and a not in s:
                extra[i] += enter_cost
        cell, entered = a, True
    share = sum(cell in s for s in left) / len(left)
    risky = bool(pass_risk) and entered and detonation_cost > 0 and 0.0 < share < 1.0 / detonation_cost
    return [len(actions) + detonation_cost * det[i] + len(s) + brute_walk(cell, sorted(s))
            + (pass_risk * detonation_cost if risky and cell in s else 0.0) + extra[i]
            for i, s in enumerate(left)]


cells = st.tuples(st.integers(0, SHAPE[0] - 1), st.integers(0, SHAPE[1] - 1))


@settings(max_examples=40, deadline=None)
@given(per_layout=st.lists(st.lists(cells, min_size=0, max_size=4, unique=True), min_size=1, max_size=7),
       start=cells, walk=st.lists(st.integers(0, 4), max_size=8), risk=st.sampled_from([0.0, 1.0, 0.5]),
       enter=st.sampled_from([0.0, 0.75]), data=st.data())
def test_a_step_priced_together_equals_each_action_alone_and_the_definition(
        per_layout: list[list[Cell]], start: Cell, walk: list[int], risk: float, enter: float,
        data: st.DataObject) -> None:
    pmf = np.array(data.draw(st.lists(st.sampled_from([0.0, 0.02, 0.3]), min_size=20, max_size=20))).reshape(SHAPE)
    kw = {"detonation_cost": 2.5, "pass_risk": risk, "enter_cost": enter, "pmf": pmf}
    lay = _layouts(per_layout, **kw)
    ordered = _in_group_order(per_layout)
    w = lay.start(start)
    done: list[str | Cell] = []
    for choice in walk:  # 0: act, else one of the moves
        dests = [to for _, to in _moves_from(SHAPE, w.cell, None)]
        together = lay.costs_of(lay.step(w, dests, act=True))
        alone = [lay.acted(w), *(lay.moved(w, to) for to in dests)]
        for row, nw in enumerate(alone):
            assert together[row].tolist() == lay.costs(nw).tolist()
            expected = _reference(ordered, start, [*done, "act" if row == 0 else nw.cell],
                                  detonation_cost=2.5, pass_risk=risk, enter_cost=enter, commits=lay.commits)
            assert lay.costs(nw).tolist() == expected  # quarters: exact in any order
        pick = min(choice, len(dests))
        w = alone[pick]
        done.append("act" if pick == 0 else w.cell)


def _route_one_by_one(lay: Layouts, start: Cell, open_cells: np.ndarray, max_steps: int) -> tuple[tuple[str, ...],
                                                                                                 tuple[Cell, ...]]:
    """The route picked option by option, each priced alone (exact ties: act, N, S, E, W)."""
    w: Walker = lay.start(start)
    actions: list[str] = []
    path = [start]
    if not lay.anything_left(w):
        return (), (start,)
    for _ in range(max_steps):
        options = []
        if open_cells[w.cell] and w.cell not in path[:-1] and lay.share(w.cell, w) > 0:
            options.append(("act", lay.acted(w)))
        options += [(name, lay.moved(w, to)) for name, to in _moves_from(SHAPE, w.cell, None) if to not in path]
        if not options:
            break
        scored = [float(np.mean(lay.costs(nw))) for _, nw in options]
        name, w = options[next(i for i, s in enumerate(scored) if s <= min(scored) + 1e-9)]
        actions.append(name)
        if name == "act":
            break
        path.append(w.cell)
    return tuple(actions), tuple(path)


@settings(max_examples=30, deadline=None)
@given(per_layout=st.lists(st.lists(cells, min_size=1, max_size=4, unique=True), min_size=1, max_size=8),
       start=cells, risk=st.sampled_from([0.0, 1.0]), closed=st.lists(cells, max_size=6))
def test_the_route_is_the_one_picked_option_by_option(per_layout: list[list[Cell]], start: Cell, risk: float,
                                                       closed: list[Cell]) -> None:
    lay = _layouts(per_layout, detonation_cost=20.0, pass_risk=risk)
    open_cells = np.ones(SHAPE, bool)
    for c in closed:
        open_cells[c] = False
    route, _ = plan_route(lay, start, open_cells, max_steps=12)
    assert (route.actions, route.path) == _route_one_by_one(lay, start, open_cells, 12)


def test_the_bit_table_equals_the_cell_by_cell_bits_and_belongs_to_its_layouts(
        monkeypatch: pytest.MonkeyPatch) -> None:
    per = [[(0, 0), (3, 4)], [(1, 2), (0, 0)], [(2, 2), (2, 3)]]
    every = list(itertools.product(range(SHAPE[0]), range(SHAPE[1])))
    tabled = _layouts(per, detonation_cost=20.0)
    other = _layouts([[(3, 4), (1, 1)], [(0, 1), (2, 0)], [(2, 3), (0, 0)]], detonation_cost=20.0)
    got = [tabled._bit(tabled.groups[0], c).tolist() for c in every]
    got_other = [other._bit(other.groups[0], c).tolist() for c in every]
    assert tabled._bit_tables
    monkeypatch.setattr(layouts, "BIT_TABLE_BUDGET", 0)  # cell by cell
    direct = _layouts(per, detonation_cost=20.0)
    for i, (r, c) in enumerate(every):
        flat = r * SHAPE[1] + c
        expected = ((direct.groups[0].cells == flat) * (1 << np.arange(2))).sum(axis=1).tolist()
        assert direct._bit(direct.groups[0], (r, c)).tolist() == expected == got[i]
        assert got_other[i] == ((other.groups[0].cells == flat) * (1 << np.arange(2))).sum(axis=1).tolist()
    assert not direct._bit_tables


def test_distances_and_walks_from_several_starts_equal_the_walk_from_each() -> None:
    rng = np.random.default_rng(3)
    tables = [TourTable(rng.integers(0, 6, (5, k, 2))) for k in (1, 3, 5)]
    tables.append(TourTable(rng.integers(0, 6, (4, 14, 2)), start=(0, 0)))  # the heuristic
    starts = [(0, 0), (5, 5), (2, 3), (0, 0)]
    for table in tables:
        for cell in starts:
            assert table.to(cell).tolist() == manhattan(np.array(cell), table.targets).T.tolist()
        mask = rng.integers(0, 1 << table.k, 5 if table.exact else 4)
        got = table.walks(starts, mask)
        assert got.shape == (len(starts), table.targets.shape[0])
        for row, cell in enumerate(starts):
            assert got[row].tolist() == table.walk(np.array(cell), mask).tolist()
            per_layout = table.walk(np.broadcast_to(np.array(cell), (mask.size, 2)), mask)
            assert per_layout.tolist() == got[row].tolist()


def test_the_grid_table_of_distances_equals_the_cell_by_cell_ones() -> None:
    rng = np.random.default_rng(8)
    targets = rng.integers(0, 5, (6, 3, 2))
    tabled, alone = TourTable(targets, grid=(5, 7)), TourTable(targets)
    starts = [(r, c) for r in range(5) for c in range(7)]
    mask = rng.integers(0, 8, 6)
    assert tabled.walks(starts, mask).tolist() == alone.walks(starts, mask).tolist()
    for cell in starts:
        assert tabled.to(cell).tolist() == alone.to(cell).tolist()
    assert tabled._grid_to is not None and alone._grid_to is None
    assert TourTable(targets, grid=(600, 600))._grid is None  # too large: cell by cell


@pytest.mark.parametrize("shape", [(512, 512), (65536, 4), (4, 65536)])
def test_pricing_on_a_grid_too_large_to_table_stays_small_in_memory(shape: tuple[int, int]) -> None:
    """A 512 x 512 grid (or a long strip of as many cells) has too many cells x layouts for the bit table: its
    steps are priced cell by cell, in memory of the order of one table at the budget, not of the whole grid x the
    layouts (64 of one target here: 128 MiB as a table)."""
    rng = np.random.default_rng(5)
    pmf = np.full(shape, 1.0 / (shape[0] * shape[1]))
    person = (shape[0] // 2, shape[1] // 2)
    lay = Layouts.draw(pmf, count=1, n_samples=64, rng=rng, person=person, detonation_cost=20.0,
                       whole_grid_cells=1 << 20)
    assert [g.cells.shape for g in lay.groups] == [(64, 1)]
    assert person not in {divmod(int(c), shape[1]) for c in lay.groups[0].cells[:, 0]}  # stepping off is free
    w = lay.start(person)
    dests = [to for _, to in _moves_from(shape, person, None)]
    tracemalloc.start()
    try:
        costs = lay.costs_of(lay.step(w, dests, act=True))
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 8 << 20  # 8 MiB: four tables at the budget (2 MiB each)
    cells = lay.groups[0].cells[:, 0]
    rc = np.stack([cells // shape[1], cells % shape[1]], axis=-1)
    for row, cell in enumerate([person, *dests]):  # one action, one act left and the walk there
        expected = 1 + 1 + manhattan(np.array(cell), rc)
        assert costs[row].tolist() == expected.astype(float).tolist()
