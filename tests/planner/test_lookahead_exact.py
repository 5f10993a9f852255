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


@pytest.mark.parametrize(("here", "k"), [((8, 1), 1), ((8, 1), 2), ((1, 7), 2), ((10, 0), 1), ((5, 4), 2)])
def test_away_from_the_top_left_corner_the_leg_is_still_the_brute_force_best(here: Cell, k: int) -> None:
    """The legs' window is cut where the grid ends on every side; on a 12 x 9 grid the drone's window reaches
    past the bottom or the right edge only here and there."""
    rng = np.random.default_rng(sum(here) + 7 * k)
    value = rng.random((12, 9)) ** 3
    leg = best_two_leg(value, here, k, 0.7)
    assert leg in _best(value, here, k, 0.7, 1.0, np.zeros((12, 9), bool))


def test_a_cell_two_rows_down_is_within_the_legs_reach() -> None:
    value = np.zeros((10, 4))
    value[6, 0] = 1.0  # two cells south of the drone
    value[4, 2] = 0.6  # two cells east
    walls = np.zeros((10, 4), bool)
    assert _best(value, (4, 0), 1, 0.9, 1.0, walls) == {((5, 0),)}
    assert best_two_leg(value, (4, 0), 1, 0.9) == ((5, 0),)


def test_walls_are_worth_nothing_to_the_tail_either() -> None:
    """A drone with nothing worth reading near heads for the nearest value, not for a no-go cell."""
    value = np.zeros((1, 15))
    value[0, 14] = 0.2  # 7 cells east
    walls = np.zeros((1, 15), bool)
    walls[0, 0] = True  # 7 cells west: worth nothing, like any wall
    assert _best(value, (0, 7), 1, 0.8, 1.0, walls) == {((0, 8),)}
    assert best_two_leg(value, (0, 7), 1, 0.8, walls=walls) == ((0, 8),)


def test_several_drones_weigh_the_tail_as_one_drone_does_by_default() -> None:
    """lookahead_legs' default is the module text's score (the tail at weight 1), as best_two_leg's is."""
    value = np.zeros((1, 15))
    value[0, 6] = 0.05  # next to the drone, west
    value[0, 14] = 1.0  # 7 cells east
    none = np.zeros((1, 15), bool)
    assert _best(value, (0, 7), 1, 0.8, 1.0, none) == {((0, 6),)}
    assert _best(value, (0, 7), 1, 0.8, 2.0, none) == {((0, 8),)}  # a heavier tail would go east
    assert lookahead_legs(value, {1: (0, 7)}, 1, 0.8) == {1: ((0, 6),)}


def test_the_tail_is_read_where_each_pair_of_legs_ends() -> None:
    value = np.zeros((15, 5))
    value[4, 2] = 0.2  # 6 rows north of the drone: outside the window, only the tail sees it
    none = np.zeros((15, 5), bool)
    assert _best(value, (10, 2), 1, 0.8, 1.0, none) == {((9, 2),)}
    assert best_two_leg(value, (10, 2), 1, 0.8) == ((9, 2),)


def test_the_tail_is_discounted_three_legs_on() -> None:
    """The tail counts g^3 (after the second leg and the bound): a little value next to the drone loses to a
    far one at that discount, and would win at g^4."""
    value = np.zeros((1, 15))
    value[0, 6] = 0.033  # next to the drone, west
    value[0, 14] = 1.0  # 7 cells east
    none = np.zeros((1, 15), bool)
    assert _best(value, (0, 7), 1, 0.8, 1.0, none) == {((0, 8),)}
    assert _best(value, (0, 7), 1, 0.8, 0.8, none) == {((0, 6),)}  # the tail at g^4
    assert best_two_leg(value, (0, 7), 1, 0.8) == ((0, 8),)


def test_the_greedy_part_does_not_step_back_onto_a_cell_the_leg_read() -> None:
    value = np.zeros((8, 2))
    value[1:4, 0] = 1.0  # the exhaustive part reads these three, going south
    value[4:6, 0] = 0.5  # then south twice (north of each is read: worth 0 now)
    value[3, 1] = 0.4
    value[6, 0] = 0.3  # and south again, not back north onto (4, 0)
    assert best_two_leg(value, (0, 0), 6, 0.8) == ((1, 0), (2, 0), (3, 0), (4, 0), (5, 0), (6, 0))


def test_longer_legs_along_the_bottom_row_stay_on_the_grid() -> None:
    value = np.zeros((3, 6))
    value[2, 1:] = 1.0
    assert best_two_leg(value, (2, 0), 5, 0.8) == ((2, 1), (2, 2), (2, 3), (2, 4), (2, 5))
