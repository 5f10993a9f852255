"""The baseline drones, exactly: the bands a grid is cut into, the lawnmower's sweep cell by cell from each
corner and on a band of rows, the random walk against a twin generator, and the greedy drone against a
brute-force search for the nearest most-uncertain cell."""

from __future__ import annotations

import numpy as np
import pytest

from planner.baselines import band, greedy_leg, lawnmower_path, random_leg, walk_to
from planner.reach import shortest_path, sweep_around
from tests.planner.test_reach_exact import flood

Cell = tuple[int, int]
STEPS = ((-1, 0), (1, 0), (0, 1), (0, -1))  # N, S, E, W


@pytest.mark.parametrize(("rows", "count", "bands"), [
    (5, 2, [(0, 2), (2, 5)]),  # edges 0, 2.5, 5: 2.5 rounds to the even 2
    (6, 3, [(0, 2), (2, 4), (4, 6)]),
    (7, 2, [(0, 4), (4, 7)]),  # 3.5 rounds to 4
    (2, 3, [(0, 1), (1, 2), (1, 2)]),  # more bands than rows: an empty band gets the row it starts at
    (4, 1, [(0, 4)]),
])
def test_a_grid_is_cut_into_near_equal_bands_of_rows(rows: int, count: int, bands: list[tuple[int, int]]) -> None:
    assert [band(rows, i, count) for i in range(count)] == bands
    assert all(type(x) is int for i in range(count) for x in band(rows, i, count))


def test_walking_to_a_cell_goes_rows_first_or_around_the_walls() -> None:
    assert walk_to((0, 0), (2, 1)) == [(1, 0), (2, 0), (2, 1)]
    walls = np.zeros((3, 2), dtype=bool)
    walls[1, 0] = True
    assert walk_to((0, 0), (2, 1), walls) == [(0, 1), (1, 1), (2, 1)]
    assert walk_to((0, 0), (2, 1), walls) == shortest_path(walls, (0, 0), (2, 1))


@pytest.mark.parametrize(("start", "path"), [
    ((0, 0), [(0, 1), (0, 2), (1, 2), (1, 1), (1, 0)]),
    ((1, 2), [(1, 1), (1, 0), (0, 0), (0, 1), (0, 2)]),  # its own corner: the bottom row westward first
    ((0, 2), [(0, 1), (0, 0), (1, 0), (1, 1), (1, 2)]),
    ((1, 0), [(1, 1), (1, 2), (0, 2), (0, 1), (0, 0)]),
    # (0, 1) is one step from (0, 0) and from (0, 2): the smaller corner; walked to, then the sweep passes back
    ((0, 1), [(0, 0), (0, 1), (0, 2), (1, 2), (1, 1), (1, 0)]),
])
def test_the_lawnmower_sweeps_every_row_from_the_nearest_corner(start: Cell, path: list[Cell]) -> None:
    assert lawnmower_path((2, 3), start) == path


def test_the_lawnmower_walks_to_its_corner_rows_first() -> None:
    # from (1, 1) of 3 x 4: (0, 0) and (2, 0) both 2 away, (0, 0) the smaller
    assert lawnmower_path((3, 4), (1, 1)) == [(0, 1), (0, 0), (0, 1), (0, 2), (0, 3), (1, 3), (1, 2), (1, 1),
                                              (1, 0), (2, 0), (2, 1), (2, 2), (2, 3)]
    # from (2, 2) of 4 x 5: (3, 0) is 3 away, (3, 4) is 3 away: (3, 0) the smaller, walked to down then west
    path = lawnmower_path((4, 5), (2, 2))
    assert path[:4] == [(3, 2), (3, 1), (3, 0), (3, 1)]
    assert path[-5:] == [(0, 4), (0, 3), (0, 2), (0, 1), (0, 0)]  # rows from the bottom up: row 0 westward last
    assert len(path) == 3 + 19


def test_the_lawnmower_on_a_band_sweeps_only_its_rows() -> None:
    # rows 1-2 of 4 x 3 from (3, 2): the band's nearest corner is (2, 2); up the band, west then east
    assert lawnmower_path((4, 3), (3, 2), rows=(1, 3)) == [(2, 2), (2, 1), (2, 0), (1, 0), (1, 1), (1, 2)]
    # from above, rows 2-3: from (0, 0) the corner (2, 0), walked to first
    assert lawnmower_path((4, 3), (0, 0), rows=(2, 4)) == [(1, 0), (2, 0), (2, 1), (2, 2), (3, 2), (3, 1), (3, 0)]
    assert lawnmower_path((4, 3), (1, 2), rows=(1, 2)) == [(1, 1), (1, 0)]


def test_the_lawnmower_of_one_cell_or_one_column() -> None:
    assert lawnmower_path((1, 1), (0, 0)) == []
    assert lawnmower_path((3, 1), (0, 0)) == [(1, 0), (2, 0)]
    assert lawnmower_path((3, 1), (1, 0)) == [(0, 0), (1, 0), (2, 0)]  # (0, 0) and (2, 0) tie: the smaller
    assert lawnmower_path((1, 3), (0, 2)) == [(0, 1), (0, 0)]


def test_the_lawnmower_with_walls_sweeps_around_them_and_an_open_mask_is_no_walls() -> None:
    walls = np.zeros((4, 3), dtype=bool)
    walls[2, 1] = True
    assert lawnmower_path((4, 3), (0, 0), walls=walls) == sweep_around(walls, (0, 0))
    assert lawnmower_path((4, 3), (3, 2), rows=(2, 4), walls=walls) == sweep_around(walls, (3, 2), rows=(2, 4))
    assert lawnmower_path((4, 3), (3, 2), rows=(2, 4), walls=walls) != sweep_around(walls, (3, 2))
    assert lawnmower_path((4, 3), (3, 2), walls=np.zeros((4, 3), dtype=bool)) == lawnmower_path((4, 3), (3, 2))


def random_walk_by_hand(shape: tuple[int, int], start: Cell, steps: int, rng: np.random.Generator,
                        walls: np.ndarray | None) -> list[Cell]:
    rows, cols = shape
    here, out = start, []
    for _ in range(steps):
        options = [(here[0] + dr, here[1] + dc) for dr, dc in STEPS]
        options = [n for n in options if 0 <= n[0] < rows and 0 <= n[1] < cols
                   and (walls is None or not walls[n])]
        if not options:
            break
        here = options[int(rng.integers(len(options)))]
        out.append(here)
    return out


@pytest.mark.parametrize("seed", range(4))
def test_the_random_walk_takes_a_uniform_legal_step_each_time(seed: int) -> None:
    walls = np.random.default_rng(seed).uniform(size=(4, 5)) < 0.3
    walls[0, 0] = walls[0, 1] = False
    for w in (None, walls):
        got = random_leg((4, 5), (0, 0), 30, np.random.default_rng(seed), walls=w)
        assert isinstance(got, tuple)
        assert list(got) == random_walk_by_hand((4, 5), (0, 0), 30, np.random.default_rng(seed), w)
    assert random_leg((4, 5), (2, 2), 0, np.random.default_rng(seed)) == ()


def test_a_walled_in_random_walk_stays_put() -> None:
    walls = np.ones((3, 3), dtype=bool)
    walls[1, 1] = False
    assert random_leg((3, 3), (1, 1), 5, np.random.default_rng(0), walls=walls) == ()
    walls[1, 2] = False  # one way out and back
    assert random_leg((3, 3), (1, 1), 4, np.random.default_rng(0), walls=walls) == ((1, 2), (1, 1), (1, 2), (1, 1))


def greedy_by_hand(pmf: np.ndarray, start: Cell, steps: int, avoid: tuple[Cell, ...] = (),
                   walls: np.ndarray | None = None) -> list[Cell]:
    """Each step: the reachable cells whose uncertainty is within 0.01 of the largest left, the nearest of them
    (Manhattan, ties in reading order), one step of the walk there; the cell flown over counts as known."""
    rows, cols = pmf.shape
    unc = {(r, c): 0.5 - abs(0.5 - float(pmf[r, c])) for r in range(rows) for c in range(cols)}
    reach = {(r, c) for r in range(rows) for c in range(cols)} if walls is None else flood(walls, start)
    for cell in (*avoid, *(k for k in unc if k not in reach)):
        unc[cell] = 0.0
    here = start
    unc[here] = 0.0
    out: list[Cell] = []
    for _ in range(steps):
        top = max(unc.values())
        cands = [k for k in sorted(unc) if k in reach and k != here and unc[k] >= top - 0.01]
        if not cands:
            break
        goal = min(cands, key=lambda k: abs(k[0] - here[0]) + abs(k[1] - here[1]))
        here = shortest_path(walls, here, goal)[0]
        unc[here] = 0.0
        out.append(here)
    return out


@pytest.mark.parametrize("seed", range(8))
def test_the_greedy_drone_flies_to_the_nearest_most_uncertain_cell_and_retargets_each_step(seed: int) -> None:
    rng = np.random.default_rng(seed)
    pmf = rng.choice([0.05, 0.3, 0.45, 0.5, 0.505, 0.9], size=(4, 5))
    start = (int(rng.integers(4)), int(rng.integers(5)))
    avoid = ((int(rng.integers(4)), int(rng.integers(5))),)
    walls = rng.uniform(size=(4, 5)) < 0.25
    walls[start] = False
    for w in (None, walls):
        for a in ((), avoid):
            got = greedy_leg(pmf, start, 12, avoid=a, walls=w)
            assert isinstance(got, tuple)
            assert list(got) == greedy_by_hand(pmf, start, 12, a, w), (w, a)


def test_the_greedy_drone_counts_cells_within_0_01_of_the_most_uncertain_as_its_equals() -> None:
    pmf = np.array([[0.0, 0.489, 0.0, 0.0, 0.5]])  # uncertainty 0.489: 0.011 below the top, not an equal
    assert greedy_leg(pmf, (0, 0), 1) == ((0, 1),)  # stepping east either way
    assert greedy_leg(pmf, (0, 2), 1) == ((0, 3),)  # the 0.5 at 2 steps, not the 0.489 at 1
    pmf[0, 1] = 0.491  # 0.009 below: an equal, and nearer
    assert greedy_leg(pmf, (0, 2), 1) == ((0, 1),)
    pmf[0, 1] = 0.51  # uncertainty 0.49, exactly 0.01 below: an equal
    assert greedy_leg(pmf, (0, 2), 1) == ((0, 1),)


def test_the_greedy_drone_leaves_claimed_and_cut_off_cells_and_stops_when_nothing_is_left() -> None:
    pmf = np.array([[0.1, 0.5, 0.1], [0.1, 0.1, 0.5]])
    assert greedy_leg(pmf, (0, 0), 1) == ((0, 1),)
    assert greedy_leg(pmf, (0, 0), 1, avoid=[(0, 1)]) == ((1, 0),)  # to (1, 2), rows first
    walls = np.array([[False, False, True], [False, True, False]])  # (1, 2) cut off
    assert greedy_leg(pmf, (0, 0), 3, walls=walls) == ((0, 1), (0, 0), (1, 0))
    lone = np.ones((2, 3), dtype=bool)
    lone[0, 0] = False
    assert greedy_leg(pmf, (0, 0), 3, walls=lone) == ()
    assert greedy_leg(np.array([[0.5]]), (0, 0), 3) == ()
    assert greedy_leg(pmf, (0, 0), 0) == ()


@pytest.mark.parametrize("shape", [(1, 2), (2, 1), (2, 2), (3, 3), (4, 4), (3, 5)])
@pytest.mark.parametrize("seed", range(3))
def test_the_greedy_drone_on_any_grid_shape_and_with_certain_cells_matches_the_brute_force(
        shape: tuple[int, int], seed: int) -> None:
    # cells the PMF is sure about (p = 0 or 1) are as known as the cells already read: once nothing uncertain
    # is left, the drone goes on to the nearest cell, read or not
    rng = np.random.default_rng(50 + seed)
    pmf = rng.choice([0.0, 1.0, 0.0, 0.5, 0.3, 0.97], size=shape)
    start = (int(rng.integers(shape[0])), int(rng.integers(shape[1])))
    walls = rng.uniform(size=shape) < 0.2
    walls[start] = False
    for w in (None, walls):
        got = greedy_leg(pmf, start, 2 * shape[0] * shape[1], walls=w)
        assert list(got) == greedy_by_hand(pmf, start, 2 * shape[0] * shape[1], (), w), w
        if w is None:  # never stuck on a grid of two cells or more
            assert len(got) == 2 * shape[0] * shape[1]


def test_the_greedy_drone_over_known_cells_takes_the_nearest_in_reading_order_not_the_first_move() -> None:
    # all known: every other cell is an equal; from (0, 1), (0, 0) comes first in reading order (N is off the grid,
    # and S would be the first legal move)
    assert greedy_leg(np.zeros((2, 3)), (0, 1), 4) == ((0, 0), (0, 1), (0, 0), (0, 1))
    # (0, 2) and (0, 4) are certain: from (0, 3) west to the two uncertain cells, over (0, 2); then, all known,
    # back to the nearest
    assert greedy_leg(np.array([[0.5, 0.5, 1.0, 0.5, 0.0]]), (0, 3), 4) == ((0, 2), (0, 1), (0, 0), (0, 1))
    assert greedy_leg(np.array([[0.0, 0.0, 0.0, 0.0]]), (0, 0), 3) == ((0, 1), (0, 0), (0, 1))
    assert greedy_leg(np.full((2, 2), 0.5), (0, 0), 3) == ((0, 1), (1, 1), (1, 0))
    assert greedy_leg(np.array([[0.2, 0.5]]), (0, 0), 3) == ((0, 1), (0, 0), (0, 1))
    assert greedy_leg(np.array([[0.2], [0.5]]), (0, 0), 3) == ((1, 0), (0, 0), (1, 0))


def test_a_walled_in_greedy_drone_away_from_the_corner_stays_put() -> None:
    walls = np.ones((3, 3), dtype=bool)
    walls[1, 2] = False  # the only open cell, not (0, 0)
    assert greedy_leg(np.full((3, 3), 0.5), (1, 2), 3, walls=walls) == ()


def test_a_float32_pmf_is_weighed_at_its_own_values() -> None:
    # float32 0.113 lies 1.0000000536e-2 below float32 0.123 (in float64): just outside the 0.01 of an equal, so
    # the drone heads east for 0.123 rather than west for the nearer 0.113, whatever the PMF's dtype
    wide = np.array([[0.113, 0.0, 0.0, 0.123]])
    for pmf in (wide, wide.astype(np.float32)):
        assert greedy_leg(pmf, (0, 1), 2) == ((0, 2), (0, 3)), pmf.dtype
