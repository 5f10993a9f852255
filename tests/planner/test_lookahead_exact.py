"""The look-ahead drone's leg against brute force with everything the module text names: legs of 1 to 3 cells
(the exhaustive part), the tail's weight, walls (no leg enters one; the bound and the tail ignore them), a
precomputed tail, and legs longer than 3 extended greedily one best unread neighbour at a time."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from planner.lookahead import EXHAUSTIVE, best_two_leg, cone_max, lookahead_legs
from planner.mdp import MOVE_DELTAS

Cell = tuple[int, int]


def _legs(here: Cell, k: int, shape: tuple[int, int], walls: np.ndarray) -> list[tuple[Cell, ...]]:
    """Every k-cell leg from here in itertools.product order of N, S, E, W, on the grid and out of the walls."""
    out = []
    for seq in itertools.product(range(4), repeat=k):
        r, c = here
        leg = []
        for a in seq:
            r, c = r + MOVE_DELTAS[a][0], c + MOVE_DELTAS[a][1]
            leg.append((r, c))
        if all(0 <= x < shape[0] and 0 <= y < shape[1] and not walls[x, y] for x, y in leg):
            out.append(tuple(leg))
    return out


def _best(value: np.ndarray, here: Cell, k: int, g: float, tail_weight: float, walls: np.ndarray) -> set:
    """The first legs of the best score (the module text's formula), by brute force."""
    shape = value.shape
    val = np.where(walls, 0.0, value)
    cells = list(itertools.product(range(shape[0]), range(shape[1])))

    def tail(e: Cell) -> float:
        return max(float(val[c]) * (g ** (1.0 / k)) ** (abs(c[0] - e[0]) + abs(c[1] - e[1])) for c in cells)

    def bound(e: Cell) -> float:
        legs = _legs(e, k, shape, walls)
        return max((sum(float(val[c]) for c in set(leg)) for leg in legs), default=0.0)

    scores: dict[tuple[Cell, ...], float] = {}
    for l1 in _legs(here, k, shape, walls):
        v1 = sum(float(val[c]) for c in set(l1))
        best = -np.inf
        for l2 in _legs(l1[-1], k, shape, walls):
            v2 = sum(float(val[c]) for c in set(l2) - set(l1))
            s = v1 + g * v2 + g**2 * bound(l2[-1])
            if tail_weight:
                s += tail_weight * g**3 * tail(l2[-1])
            best = max(best, s)
        scores[l1] = best
    top = max(scores.values())
    return {leg for leg, s in scores.items() if s >= top - 1e-9}


CASES = [(0, (1, 2), 1), (1, (0, 0), 2), (2, (3, 4), 2), (3, (2, 1), 3)]


@pytest.mark.parametrize(("seed", "here", "k"), CASES)
@pytest.mark.parametrize("tail_weight", [0.0, 0.5, 1.0])
def test_the_leg_is_the_brute_force_best(seed: int, here: Cell, k: int, tail_weight: float) -> None:
    rng = np.random.default_rng(seed)
    value = rng.random((4, 5)) ** 3
    none = np.zeros((4, 5), bool)
    leg = best_two_leg(value, here, k, 0.7, tail_weight=tail_weight)
    assert leg in _best(value, here, k, 0.7, tail_weight, none)


@pytest.mark.parametrize(("seed", "here", "k"), [(4, (0, 0), 2), (5, (1, 1), 2), (6, (2, 3), 3)])
def test_with_walls_the_leg_is_the_brute_force_best_among_legs_that_stay_out(
    seed: int, here: Cell, k: int
) -> None:
    rng = np.random.default_rng(seed)
    value = rng.random((4, 5)) ** 2
    walls = np.zeros((4, 5), bool)
    walls[0, 2] = walls[1, 2] = walls[2, 0] = True
    value[0, 2] = 5.0  # valuable, but a wall: never read
    leg = best_two_leg(value, here, k, 0.7, walls=walls)
    assert leg in _best(value, here, k, 0.7, 1.0, walls)
    assert not any(walls[c] for c in leg)


def test_a_precomputed_tail_is_used_as_given() -> None:
    value = np.zeros((3, 7))
    value[1, 0] = 0.2  # the nearest value: west
    here = (1, 3)
    assert best_two_leg(value, here, 1, 0.7)[0] == (1, 2)
    # a tail that says the east is worth a lot sends the drone east
    tail = np.zeros((3, 7))
    tail[:, 5:] = 100.0
    assert best_two_leg(value, here, 1, 0.7, tail=tail) == ((1, 4),)
    np.testing.assert_allclose(cone_max(value, 0.7), [[0.2 * 0.7 ** (abs(r - 1) + c) for c in range(7)]
                                                      for r in range(3)])  # fmt: skip


def test_without_a_tail_weight_a_drone_with_nothing_near_does_not_head_for_the_far_value() -> None:
    value = np.zeros((1, 15))
    value[0, 0] = 1.0  # 10 cells west: outside the legs' window of 6
    assert best_two_leg(value, (0, 10), 2, 0.8) == ((0, 9), (0, 8))
    # with no tail, every leg scores 0: the first in N, S, E, W order that stays on the grid (E, E)
    assert best_two_leg(value, (0, 10), 2, 0.8, tail_weight=0.0) == ((0, 11), (0, 12))


def test_longer_legs_extend_greedily_with_the_best_unread_neighbour() -> None:
    assert EXHAUSTIVE == 3
    value = np.zeros((3, 9))
    value[0, 1:4] = 1.0  # the exhaustive part reads these three
    value[1, 4] = 0.5
    value[0, 4] = 0.4
    value[2, 3] = 0.3
    leg = best_two_leg(value, (0, 0), 5, 0.8)
    assert leg[:3] == ((0, 1), (0, 2), (0, 3))
    # then from (0, 3): (0, 4) 0.4 beats (1, 3) 0; from (0, 4): (1, 4) 0.5
    assert leg[3:] == ((0, 4), (1, 4))
    # cells read on the leg count as read: with nothing left, the first neighbour in N, S, E, W order (from
    # (1, 2): north, back onto (0, 2); from there south)
    flat = np.zeros((3, 3))
    flat[0, 1] = flat[0, 2] = flat[1, 2] = 1.0
    assert best_two_leg(flat, (0, 0), 5, 0.8, tail_weight=0.0) == ((0, 1), (0, 2), (1, 2), (0, 2), (1, 2))


def test_longer_legs_stay_out_of_walls_and_stop_where_walled_in() -> None:
    value = np.ones((3, 3))
    walls = np.zeros((3, 3), bool)
    walls[1, :] = True
    walls[0, 2] = True
    leg = best_two_leg(value, (0, 0), 5, 0.8, walls=walls)
    assert leg == ((0, 1), (0, 0), (0, 1), (0, 0), (0, 1))
    boxed = np.ones((3, 3), bool)
    boxed[0, 0] = False
    assert best_two_leg(value, (0, 0), 5, 0.8, walls=boxed) == ()


def test_several_drones_plan_in_id_order_and_leave_the_input_alone() -> None:
    value = np.zeros((1, 9))
    value[0, 3:6] = 1.0
    before = value.copy()
    legs = lookahead_legs(value, {2: (0, 4), 1: (0, 2)}, 1, 0.8)
    assert legs == {1: ((0, 3),), 2: ((0, 5),)}  # drone 1 reads (0, 3) first; drone 2 then takes (0, 5)
    assert np.array_equal(value, before)
    walls = np.zeros((1, 9), bool)
    walls[0, 3] = True
    assert lookahead_legs(value, {1: (0, 2)}, 1, 0.8, walls=walls) == {1: ((0, 1),)}
