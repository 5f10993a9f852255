"""The layouts' walks, exactly: Held-Karp against brute force for every subset and every start (up to the exact
limit of 12 targets), the heuristic's order and walk on hand-made layouts, and the edges (no target, nothing
left, a malformed layout)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from planner.tour import EXACT_TARGETS, TourTable, heuristic_order, manhattan
from tests.planner.test_tour import brute_walk

Cell = tuple[int, int]


def test_every_subset_from_every_start_is_the_brute_force_walk() -> None:
    layouts = [[(0, 0), (2, 3), (4, 1), (1, 4)], [(3, 3), (0, 2), (2, 0), (4, 4)]]
    table = TourTable(np.array(layouts))
    assert table.exact and table.k == 4 and table.full == 15
    for start in itertools.product(range(5), range(5)):
        for mask in range(16):
            got = table.walk(np.array(start), np.array([mask, mask]))
            for i, t in enumerate(layouts):
                chosen = [c for b, c in enumerate(t) if (mask >> b) & 1]
                assert got[i] == brute_walk(start, chosen), (start, mask, i)


def test_twelve_targets_are_still_walked_exactly() -> None:
    assert EXACT_TARGETS == 12
    cells = [(0, 0), (0, 9), (9, 0), (9, 9), (5, 5), (2, 7), (7, 2), (3, 3), (6, 6), (1, 5), (8, 4), (4, 8)]
    table = TourTable(np.array([cells]))
    assert table.exact
    # a snake through the 4 corners and the centre only, checked by brute force
    mask = 0b11111
    assert table.walk(np.array([0, 0]), np.array([mask]))[0] == brute_walk((0, 0), cells[:5])
    assert table.walk(np.array([5, 5]), np.array([1 << 4]))[0] == 0.0
    one_more = TourTable(np.array([[*cells, (0, 5)]]), start=(0, 0))
    assert not one_more.exact


def test_nothing_left_or_no_target_is_a_walk_of_zero() -> None:
    table = TourTable(np.array([[(3, 3), (0, 0)], [(1, 1), (2, 2)]]))
    assert table.walk(np.array([4, 4]), np.array([0, 0])).tolist() == [0.0, 0.0]
    assert table.walk(np.array([4, 4]), np.array([0, 3])).tolist() == [0.0, 6.0]
    empty = TourTable(np.zeros((3, 0, 2), dtype=np.int64))
    assert empty.k == 0 and empty.full == 0
    assert empty.walk(np.array([1, 1]), np.array([0, 0, 0])).tolist() == [0.0, 0.0, 0.0]
    heuristic = TourTable(np.zeros((2, 0, 2), dtype=np.int64), exact=False)  # (d545668)
    assert heuristic.walk(np.array([1, 1]), np.array([0, 0])).tolist() == [0.0, 0.0]


@pytest.mark.parametrize("shape", [(2, 3), (2, 3, 3), (2, 3, 1), (1, 2, 2, 2)])
def test_a_malformed_layout_is_refused_in_words(shape: tuple[int, ...]) -> None:
    with pytest.raises(ValueError) as err:
        TourTable(np.zeros(shape, dtype=np.int64))
    assert str(err.value) == f"targets must be (layouts, k, 2), got shape {shape}"


def test_manhattan_broadcasts() -> None:
    a = np.array([[0, 0], [3, 4]])
    assert manhattan(a, np.array([1, -2])).tolist() == [3, 8]
    assert manhattan(a[:, None], a[None, :]).tolist() == [[0, 7], [7, 0]]


def test_the_heuristic_order_is_nearest_neighbour_then_two_opt() -> None:
    # nearest neighbour from (0, 0): (0, 1), then (0, 3) (distance 2) ... a straight row needs no 2-opt
    row = np.array([(0, 5), (0, 1), (0, 3), (0, 8)])
    assert heuristic_order(row, np.array([0, 0])).tolist() == [1, 2, 0, 3]
    # ties go to the lower index
    tie = np.array([(0, 2), (2, 0), (4, 4)])
    assert heuristic_order(tie, np.array([0, 0])).tolist()[0] == 0
    # nearest neighbour: targets 0, 1 (ties to the lower index), 3, 2, a walk of 1 + 2 + 2 + 6 = 11; 2-opt then
    # reverses the first three: 3, 1, 0, 2 walks 3 + 2 + 2 + 2 = 9, the optimum
    zigzag = np.array([(0, 1), (0, -1), (0, 3), (0, -3)])
    order = heuristic_order(zigzag, np.array([0, 0])).tolist()
    walk = sum(abs(zigzag[a][1] - zigzag[b][1]) for a, b in itertools.pairwise(order)) + abs(
        zigzag[order[0]][1]
    )
    assert walk == brute_walk((0, 0), [tuple(c) for c in zigzag.tolist()]) == 9
    assert order == [3, 1, 0, 2]


def test_no_targets_have_the_empty_order() -> None:
    none = np.zeros((0, 2), dtype=np.int64)
    order = heuristic_order(none, np.array([2, 3]))
    assert order.tolist() == []
    assert none[order].shape == (0, 2)  # an order indexes the targets it orders (a float array could not)


def test_the_heuristic_walk_follows_its_order_from_the_nearer_end() -> None:
    targets = np.array([[(0, 0), (0, 4), (0, 8), (4, 8)]])
    table = TourTable(targets, start=(0, 0), exact=False)
    assert table.order.tolist() == [[0, 1, 2, 3]]
    # from (0, 0) through all: 0 + 4 + 4 + 4
    assert table.walk(np.array([0, 0]), np.array([15]))[0] == 12.0
    # from (4, 8), nearer the last target: enters there and walks the order backwards
    assert table.walk(np.array([4, 8]), np.array([15]))[0] == 12.0
    # a subset keeps the order: targets 0 and 2 from (0, 9): enter at 2 (1 away), then 8 to target 0
    assert table.walk(np.array([0, 9]), np.array([0b0101]))[0] == 9.0
    assert table.walk(np.array([0, 9]), np.array([0b0001]))[0] == 9.0
    assert table.walk(np.array([0, 9]), np.array([0]))[0] == 0.0


def test_the_heuristic_is_used_beyond_twelve_targets_and_walks_every_target() -> None:
    rng = np.random.default_rng(11)
    flat = rng.choice(15 * 15, size=14, replace=False)
    cells = np.stack([flat // 15, flat % 15], axis=-1)
    table = TourTable(cells[None], start=(7, 7))
    assert not table.exact and sorted(table.order[0].tolist()) == list(range(14))
    order = table.order[0]
    inner = sum(int(manhattan(cells[a], cells[b])) for a, b in itertools.pairwise(order))
    ends = min(
        int(manhattan(cells[order[0]], np.array([7, 7]))), int(manhattan(cells[order[-1]], np.array([7, 7])))
    )
    assert table.walk(np.array([7, 7]), np.array([table.full]))[0] == inner + ends

    # 2-opt leaves no reversal of a stretch that would shorten the walk from the start
    def length(seq: list[int]) -> int:
        total = int(manhattan(cells[seq[0]], np.array([7, 7])))
        return total + sum(int(manhattan(cells[a], cells[b])) for a, b in itertools.pairwise(seq))

    seq = order.tolist()
    best = length(seq)
    for i in range(13):
        for j in range(i + 1, 14):
            assert length(seq[:i] + seq[i : j + 1][::-1] + seq[j + 1 :]) >= best


# the heuristic's orders on five layouts, pinned (this code's own outputs, checked below to be 2-opt optima):
# each one comes out different if the nearest-neighbour pass starts from the wrong cell or ignores distances,
# the length measured from the wrong target, or 2-opt skips the last pair, adjacent pairs or a second pass
PINNED = [
    ([(4, 4), (2, 0), (0, 1), (0, 4), (2, 2), (0, 2), (3, 6)], (7, 5), [0, 6, 3, 5, 2, 1, 4]),
    ([(5, 2), (4, 5), (6, 1), (5, 1), (6, 7), (1, 0), (3, 0)], (3, 3), [5, 6, 2, 3, 0, 1, 4]),
    ([(2, 4), (6, 6), (1, 7), (3, 1), (6, 2), (1, 2)], (7, 2), [4, 3, 5, 0, 2, 1]),
    ([(4, 6), (1, 7), (3, 0), (6, 0), (7, 5)], (3, 5), [1, 0, 4, 3, 2]),
    ([(3, 2), (4, 0), (6, 1), (4, 6), (7, 0), (0, 2), (3, 4)], (5, 2), [2, 4, 1, 3, 6, 0, 5]),
]


@pytest.mark.parametrize(("targets", "start", "order"), PINNED)
def test_pinned_heuristic_orders_are_two_opt_optima(
    targets: list[Cell], start: Cell, order: list[int]
) -> None:
    t = np.array(targets, dtype=np.int64)
    got = heuristic_order(t, np.array(start)).tolist()
    assert got == order

    def length(seq: list[int]) -> int:
        return (
            abs(targets[seq[0]][0] - start[0])
            + abs(targets[seq[0]][1] - start[1])
            + sum(
                abs(targets[a][0] - targets[b][0]) + abs(targets[a][1] - targets[b][1])
                for a, b in itertools.pairwise(seq)
            )
        )

    k = len(order)
    assert all(
        length(order[:i] + order[i : j + 1][::-1] + order[j + 1 :]) >= length(order)
        for i in range(k)
        for j in range(i + 1, k)
    )
    assert heuristic_order(t, np.array(start)).dtype == np.int64


def test_without_a_start_the_heuristic_orders_from_the_corner() -> None:
    cells = [
        (0, 1),
        (1, 1),
        (3, 2),
        (2, 1),
        (3, 0),
        (2, 3),
        (4, 2),
        (3, 4),
        (1, 2),
        (0, 2),
        (0, 5),
        (5, 1),
        (0, 0),
    ]
    t = np.array([cells], dtype=np.int64)
    table = TourTable(t)
    assert not table.exact
    corner = heuristic_order(t[0], np.array([0, 0])).tolist()
    assert table.order[0].tolist() == corner
    assert corner != heuristic_order(t[0], np.array([1, 0])).tolist()
    assert corner != heuristic_order(t[0], np.array([0, 1])).tolist()
