"""The look-ahead drone: its leg against brute force over leg pairs, the cone tail, several drones."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.lookahead import best_two_leg, cone_max, lookahead_legs
from tests.planner.test_lookahead_exact import _legs

Cell = tuple[int, int]


def _legs_from(here: Cell, k: int, shape: tuple[int, int]) -> list[tuple[Cell, ...]]:
    return _legs(here, k, shape, np.zeros(shape, dtype=bool))


def _brute(value: np.ndarray, here: Cell, k: int, g: float) -> float:
    """The best score of the module text, one leg pair at a time, the tail by brute force."""
    shape = value.shape
    cells = list(itertools.product(range(shape[0]), range(shape[1])))

    def tail(e: Cell) -> float:
        return max(float(value[c]) * (g ** (1.0 / k)) ** (abs(c[0] - e[0]) + abs(c[1] - e[1])) for c in cells)

    def bound(e: Cell) -> float:
        return max(sum(float(value[c]) for c in set(leg)) for leg in _legs_from(e, k, shape))

    best = -np.inf
    for l1 in _legs_from(here, k, shape):
        v1 = sum(float(value[c]) for c in set(l1))
        for l2 in _legs_from(l1[-1], k, shape):
            v2 = sum(float(value[c]) for c in set(l2) - set(l1))
            best = max(best, v1 + g * v2 + g ** 2 * bound(l2[-1]) + g ** 3 * tail(l2[-1]))
    return best


def _score(value: np.ndarray, here: Cell, leg: tuple[Cell, ...], g: float) -> float:
    k = len(leg)
    shape = value.shape
    cells = list(itertools.product(range(shape[0]), range(shape[1])))
    v1 = sum(float(value[c]) for c in set(leg))
    out = -np.inf
    for l2 in _legs_from(leg[-1], k, shape):
        v2 = sum(float(value[c]) for c in set(l2) - set(leg))
        e = l2[-1]
        b = max(sum(float(value[c]) for c in set(x)) for x in _legs_from(e, k, shape))
        t = max(float(value[c]) * (g ** (1.0 / k)) ** (abs(c[0] - e[0]) + abs(c[1] - e[1])) for c in cells)
        out = max(out, v1 + g * v2 + g ** 2 * b + g ** 3 * t)
    return out


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**31), here=st.tuples(st.integers(0, 3), st.integers(0, 4)), k=st.integers(1, 2))
def test_leg_is_the_best_leg_pair_by_brute_force(seed: int, here: Cell, k: int) -> None:
    value = np.random.default_rng(seed).random((4, 5))
    leg = best_two_leg(value, here, k, 0.8)
    assert len(leg) == k
    assert abs(leg[0][0] - here[0]) + abs(leg[0][1] - here[1]) == 1
    assert abs(_score(value, here, leg, 0.8) - _brute(value, here, k, 0.8)) < 1e-9


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**31), decay=st.floats(0.3, 0.95))
def test_cone_max_equals_brute_force(seed: int, decay: float) -> None:
    rng = np.random.default_rng(seed)
    value = rng.random((5, 7)) * (rng.random((5, 7)) < 0.4)
    got = cone_max(value, decay)
    for r, c in itertools.product(range(5), range(7)):
        expect = max(float(value[x, y]) * decay ** (abs(x - r) + abs(y - c))
                     for x, y in itertools.product(range(5), range(7)))
        assert abs(got[r, c] - expect) < 1e-9


def test_a_drone_heads_for_the_only_valuable_cell_far_away() -> None:
    value = np.zeros((30, 30))
    value[25, 25] = 1.0
    leg = best_two_leg(value, (0, 0), 3, 0.8)
    assert leg[-1][0] + leg[-1][1] == 3  # three cells closer, by any shortest way


def test_a_second_drone_does_not_reread_the_first_drones_cells() -> None:
    value = np.zeros((5, 9))
    value[0, 1:4] = 1.0  # only three valuable cells, next to both drones
    legs = lookahead_legs(value, {1: (0, 0), 2: (1, 0)}, 3, 0.8)
    assert set(legs[1]) == {(0, 1), (0, 2), (0, 3)}
    assert not set(legs[2]) & set(legs[1])


def test_longer_legs_are_extended_greedily_and_stay_on_the_grid() -> None:
    value = np.random.default_rng(1).random((6, 6))
    leg = best_two_leg(value, (5, 5), 6, 0.8)
    assert len(leg) == 6
    for a, b in itertools.pairwise(((5, 5), *leg)):
        assert abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1
    assert all(0 <= r < 6 and 0 <= c < 6 for r, c in leg)


def test_legs_never_enter_walls() -> None:
    value = np.random.default_rng(2).random((5, 9))
    walls = np.zeros((5, 9), dtype=bool)
    walls[:, 4] = True  # a no-go column
    walls[2, 4] = False  # one gap
    value[:, 5:] += 5.0  # the valuable side is beyond the wall
    for here in [(0, 3), (2, 3), (4, 0)]:
        leg = best_two_leg(value, here, 3, 0.8, walls=walls)
        assert len(leg) == 3 and not any(walls[c] for c in leg)
    boxed = np.ones((5, 9), dtype=bool)
    boxed[0, 0] = False
    assert best_two_leg(value, (0, 0), 3, 0.8, walls=boxed) == ()
