"""The exact oracle on hand-made maps; survey paths."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner import coverage_path
from planner.oracle import oracle_moves


def test_oracle_on_hand_made_maps() -> None:
    assert oracle_moves((0, 0), []) == 0
    assert oracle_moves((0, 0), [(0, 2)]) == 2 + 1
    assert oracle_moves((0, 0), [(0, 2), (0, 1)]) == 2 + 2
    # start between two targets: the nearer side first, then across: 2 + 4 steps + 2 acts
    assert oracle_moves((0, 2), [(0, 0), (0, 4)]) == 8
    assert oracle_moves((0, 3), [(0, 0), (0, 5)]) == 2 + 5 + 2  # east first (2), then west (5)
    # the four corners of a 5x9 grid from one of them: down 4, across 8, up 4, and 4 acts
    assert oracle_moves((0, 0), [(0, 0), (0, 8), (4, 8), (4, 0)]) == 4 + 8 + 4 + 4


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 4), st.integers(0, 8)), min_size=1, max_size=5, unique=True),
       st.tuples(st.integers(0, 4), st.integers(0, 8)))
def test_oracle_equals_brute_force_over_orders(targets: list[tuple[int, int]], start: tuple[int, int]) -> None:
    def d(a: tuple[int, int], b: tuple[int, int]) -> int:
        return abs(a[0] - b[0]) + abs(a[1] - b[1])

    best = min(sum(d(a, b) for a, b in zip((start, *order), order)) for order in itertools.permutations(targets))
    assert oracle_moves(start, targets) == best + len(targets)


def _check_walk(path: list[tuple[int, int]], start: tuple[int, int], shape: tuple[int, int]) -> None:
    prev = start
    for cell in path:
        assert abs(cell[0] - prev[0]) + abs(cell[1] - prev[1]) == 1
        assert 0 <= cell[0] < shape[0] and 0 <= cell[1] < shape[1]
        prev = cell


@pytest.mark.parametrize("start", [(0, 0), (4, 8), (2, 3)])
def test_lawnmower_covers_every_cell(start: tuple[int, int]) -> None:
    path = coverage_path((5, 9), start, method="lawnmower")
    _check_walk(path, start, (5, 9))
    assert {start, *path} == {(r, c) for r in range(5) for c in range(9)}


def test_lawnmower_from_a_corner_visits_each_cell_once() -> None:
    path = coverage_path((5, 9), (0, 0), method="lawnmower")
    assert len(path) == 44 and len(set(path)) == 44


def test_mars_coverage_covers_every_cell_and_follows_the_pmf() -> None:
    pmf = np.full((5, 9), 0.05)
    pmf[0, 1:4] = 0.5  # an uncertain strip next to the start is flown first
    path = coverage_path((5, 9), (0, 0), method="mars", pmf=pmf)
    _check_walk(path, (0, 0), (5, 9))
    assert {(0, 0), *path} == {(r, c) for r in range(5) for c in range(9)}
    assert path[:3] == [(0, 1), (0, 2), (0, 3)]
    assert len(path) < 2 * 45


def test_n_cells_limits_the_path_and_random_is_seeded() -> None:
    assert len(coverage_path((5, 9), (0, 0), method="mars", n_cells=7)) == 7
    a = coverage_path((5, 9), (0, 0), method="random", n_cells=20, rng=3)
    assert a == coverage_path((5, 9), (0, 0), method="random", n_cells=20, rng=3)
    _check_walk(a, (0, 0), (5, 9))


def test_large_mars_survey_covers_cells_the_prior_calls_nearly_empty() -> None:
    # beyond 32 x 32 the survey plans on windows and follows each solve for several legs; cells whose prior is
    # near 0 carry almost no information, yet a survey must still fly over them (it used to wander until the cap)
    pmf = np.random.default_rng(5).beta(0.5, 3, size=(40, 40))
    path = coverage_path((40, 40), (3, 5), method="mars", pmf=pmf)
    _check_walk(path, (3, 5), (40, 40))
    assert {(3, 5), *path} == {(r, c) for r in range(40) for c in range(40)}
    assert len(path) < 2 * 40 * 40
    uniform = coverage_path((40, 40), (0, 0), method="mars")
    assert len(uniform) < 1.1 * 40 * 40 and len(set(uniform)) == 40 * 40 - 1
