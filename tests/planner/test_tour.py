"""Walks through sampled target sets: Held-Karp against brute force, the heuristic beyond."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.tour import EXACT_TARGETS, TourTable

Cell = tuple[int, int]


def brute_walk(start: Cell, targets: list[Cell]) -> int:
    """The shortest open walk from ``start`` through ``targets``, trying every order."""
    best = None
    for perm in itertools.permutations(targets):
        here, total = start, 0
        for t in perm:
            total += abs(here[0] - t[0]) + abs(here[1] - t[1])
            here = t
        best = total if best is None or total < best else best
    return best or 0


cells = st.tuples(st.integers(0, 6), st.integers(0, 8))


@settings(max_examples=40, deadline=None)
@given(layouts=st.lists(st.lists(cells, min_size=1, max_size=6, unique=True), min_size=1, max_size=4),
       start=cells, data=st.data())
def test_held_karp_walks_equal_brute_force_for_every_subset(layouts: list[list[Cell]], start: Cell,
                                                           data: st.DataObject) -> None:
    k = min(len(t) for t in layouts)
    layouts = [t[:k] for t in layouts]
    table = TourTable(np.array(layouts, dtype=np.int64))
    mask = data.draw(st.integers(0, (1 << k) - 1))
    got = table.walk(np.array(start), np.full(len(layouts), mask))
    for i, t in enumerate(layouts):
        chosen = [c for b, c in enumerate(t) if (mask >> b) & 1]
        assert got[i] == brute_walk(start, chosen)


def test_walk_from_a_different_start_per_layout() -> None:
    table = TourTable(np.array([[(0, 0), (0, 4)], [(4, 4), (2, 2)]]))
    got = table.walk(np.array([(0, 2), (4, 0)]), np.array([3, 3]))
    assert got.tolist() == [6.0, 8.0]


@settings(max_examples=15, deadline=None)
@given(targets=st.lists(cells, min_size=2, max_size=7, unique=True), start=cells)
def test_heuristic_is_a_real_walk_and_close_to_the_optimum(targets: list[Cell], start: Cell) -> None:
    exact = brute_walk(start, targets)
    table = TourTable(np.array([targets]), start=start, exact=False)
    got = float(table.walk(np.array(start), np.array([table.full]))[0])
    assert exact <= got <= 1.5 * exact + 2


def test_many_targets_use_the_heuristic_and_stay_near_the_exact_tour() -> None:
    rng = np.random.default_rng(5)
    ratios = []
    for _ in range(5):
        flat = rng.choice(20 * 20, size=EXACT_TARGETS + 1, replace=False)
        t = np.stack([flat // 20, flat % 20], axis=-1)
        heur = TourTable(t[None], start=(0, 0))
        assert not heur.exact
        h = float(heur.walk(np.array([0, 0]), np.array([heur.full]))[0])
        exact = TourTable(t[None], exact=True)
        e = float(exact.walk(np.array([0, 0]), np.array([exact.full]))[0])
        assert h >= e
        ratios.append(h / e)
    assert np.mean(ratios) < 1.1
