"""Moving around walls, exactly: the cells a start reaches against a flood fill by hand, every shortest walk
against the first-in-N/S/E/W one of a breadth-first search from the goal, the straight walk rows first, a sweep
of a walled band row by row, and the refusals word for word."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from planner.errors import PlanningError
from planner.reach import reachable, shortest_path, sweep_around, unreachable

Cell = tuple[int, int]
STEPS = ((-1, 0), (1, 0), (0, 1), (0, -1))  # N, S, E, W: the order ties go to


def flood(walls: np.ndarray, start: Cell) -> set[Cell]:
    rows, cols = walls.shape
    seen = {start}
    todo = [start]
    while todo:
        r, c = todo.pop()
        for dr, dc in STEPS:
            n = (r + dr, c + dc)
            if 0 <= n[0] < rows and 0 <= n[1] < cols and not walls[n] and n not in seen:
                seen.add(n)
                todo.append(n)
    return seen


def first_shortest_walk(walls: np.ndarray, start: Cell, goal: Cell) -> list[Cell]:
    """Distances to the goal, then from the start the first move (N, S, E, W) that gets one step nearer."""
    rows, cols = walls.shape
    dist = {goal: 0}
    queue = deque([goal])
    while queue:
        r, c = queue.popleft()
        for dr, dc in STEPS:
            n = (r + dr, c + dc)
            if 0 <= n[0] < rows and 0 <= n[1] < cols and not walls[n] and n not in dist:
                dist[n] = dist[(r, c)] + 1
                queue.append(n)
    out, here = [], start
    while here != goal:
        here = next((here[0] + dr, here[1] + dc) for dr, dc in STEPS
                    if dist.get((here[0] + dr, here[1] + dc), -1) == dist[here] - 1)
        out.append(here)
    return out


def random_walls(seed: int, shape: tuple[int, int] = (5, 6), density: float = 0.3) -> np.ndarray:
    return np.random.default_rng(seed).uniform(size=shape) < density


@pytest.mark.parametrize("seed", range(10))
def test_the_cells_a_start_reaches_are_its_flood_fill_and_the_rest_of_the_open_cells_are_cut_off(seed: int) -> None:
    walls = random_walls(seed, density=0.4)
    for start in [(r, c) for r in range(5) for c in range(6) if not walls[r, c]][:6]:
        mask = {(int(r), int(c)) for r, c in zip(*np.nonzero(reachable(walls, start)), strict=True)}
        assert mask == flood(walls, start)
        cut = {(int(r), int(c)) for r, c in zip(*np.nonzero(unreachable(walls, start)), strict=True)}
        assert cut == {(r, c) for r in range(5) for c in range(6) if not walls[r, c]} - flood(walls, start)
        # walls given as 0/1 integers (a mask read from a file) mean the same
        assert np.array_equal(reachable(walls.astype(int), start), reachable(walls, start))
        assert np.array_equal(unreachable(walls.astype(int), start), unreachable(walls, start))
        assert reachable(walls, start).dtype == np.bool_ and unreachable(walls, start).dtype == np.bool_


def test_diagonal_neighbours_do_not_connect() -> None:
    walls = np.array([[False, True], [True, False]])
    assert reachable(walls, (0, 0)).tolist() == [[True, False], [False, False]]
    assert unreachable(walls, (0, 0)).tolist() == [[False, False], [False, True]]


def test_a_start_on_a_wall_reaches_only_itself() -> None:
    walls = np.array([[True, False, False], [True, True, False]])
    got = reachable(walls, (0, 0))
    assert got.dtype == np.bool_ and got.tolist() == [[True, False, False], [False, False, False]]
    assert unreachable(walls, (0, 0)).tolist() == [[False, True, True], [False, False, True]]
    assert reachable(walls.astype(int), (1, 0)).tolist() == [[False, False, False], [True, False, False]]


@pytest.mark.parametrize("seed", range(12))
def test_a_shortest_walk_takes_the_first_move_in_n_s_e_w_order_that_stays_shortest(seed: int) -> None:
    walls = random_walls(seed)
    open_cells = [(r, c) for r in range(5) for c in range(6) if not walls[r, c]]
    rng = np.random.default_rng(100 + seed)
    for _ in range(8):
        start = open_cells[int(rng.integers(len(open_cells)))]
        goal = open_cells[int(rng.integers(len(open_cells)))]
        if goal not in flood(walls, start):
            continue
        assert shortest_path(walls, start, goal) == first_shortest_walk(walls, start, goal)
        assert shortest_path(walls.astype(int), start, goal) == first_shortest_walk(walls, start, goal)


def test_ties_go_north_then_south_then_east_then_west() -> None:
    open_ = np.zeros((3, 3), dtype=bool)
    assert shortest_path(open_, (2, 2), (0, 0)) == [(1, 2), (0, 2), (0, 1), (0, 0)]  # N first
    assert shortest_path(open_, (0, 0), (2, 2)) == [(1, 0), (2, 0), (2, 1), (2, 2)]  # S before E
    assert shortest_path(open_, (0, 2), (0, 0)) == [(0, 1), (0, 0)]
    assert shortest_path(open_, (1, 1), (1, 1)) == []
    assert shortest_path(open_, (1, 0), (1, 2)) == [(1, 1), (1, 2)]


def test_without_walls_the_walk_goes_rows_first_then_columns() -> None:
    assert shortest_path(None, (0, 0), (2, 3)) == [(1, 0), (2, 0), (2, 1), (2, 2), (2, 3)]
    assert shortest_path(None, (3, 4), (1, 2)) == [(2, 4), (1, 4), (1, 3), (1, 2)]
    assert shortest_path(None, (2, 2), (2, 0)) == [(2, 1), (2, 0)]
    assert shortest_path(None, (0, 1), (2, 1)) == [(1, 1), (2, 1)]
    assert shortest_path(None, (1, 1), (1, 1)) == []


def test_a_walk_to_a_wall_or_a_walled_off_cell_is_refused_word_for_word() -> None:
    walls = np.zeros((3, 4), dtype=bool)
    walls[:, 2] = True
    with pytest.raises(PlanningError) as err:
        shortest_path(walls, (0, 0), (1, 2))
    assert str(err.value) == "cell (1, 2) is outside the search area or in a no-go zone"
    with pytest.raises(PlanningError) as err:
        shortest_path(walls, (0, 0), (2, 3))
    assert str(err.value) == ("cell (2, 3) cannot be reached from (0, 0): no-go zones or the area's edge wall it "
                              "off")
    with pytest.raises(PlanningError) as err:  # the goal is the start itself, on a wall: still refused
        shortest_path(walls, (0, 2), (0, 2))
    assert str(err.value) == "cell (0, 2) is outside the search area or in a no-go zone"
    lone = np.ones((3, 3), dtype=bool)
    lone[1, 1] = lone[0, 0] = False
    with pytest.raises(PlanningError, match=r"^cell \(0, 0\) cannot be reached from \(1, 1\)"):
        shortest_path(lone, (1, 1), (0, 0))


def test_a_walk_can_end_at_the_last_cell_searched() -> None:
    # the goal is the cell breadth-first search finds last: the walk still ends there, not one short
    corridor = np.ones((3, 5), dtype=bool)
    corridor[1, :] = False
    assert shortest_path(corridor, (1, 0), (1, 4)) == [(1, 1), (1, 2), (1, 3), (1, 4)]
    assert shortest_path(corridor, (1, 4), (1, 0)) == [(1, 3), (1, 2), (1, 1), (1, 0)]
    column = np.zeros((4, 1), dtype=bool)
    assert shortest_path(column, (0, 0), (3, 0)) == [(1, 0), (2, 0), (3, 0)]
    assert shortest_path(column, (3, 0), (0, 0)) == [(2, 0), (1, 0), (0, 0)]


def check_sweep(walls: np.ndarray, start: Cell, path: list[Cell]) -> None:
    here = start
    for cell in path:
        assert abs(cell[0] - here[0]) + abs(cell[1] - here[1]) == 1 and not walls[cell]
        here = cell


def test_a_sweep_of_an_open_band_is_a_boustrophedon_from_the_nearest_corner() -> None:
    walls = np.zeros((3, 4), dtype=bool)
    walls[0, 0] = True  # a wall so that the band is walked around it
    # from (2, 3), the nearest corner of the open cells is (2, 3) itself: rows from the bottom, westward first
    assert sweep_around(walls, (2, 3)) == [(2, 2), (2, 1), (2, 0), (1, 0), (1, 1), (1, 2), (1, 3), (0, 3), (0, 2),
                                           (0, 1)]
    # from (1, 1): corners (0, 1) at 1, (0, 3) at 3, (2, 0) at 2, (2, 3) at 3: the top row's west end, eastward
    assert sweep_around(walls, (1, 1)) == [(0, 1), (0, 2), (0, 3), (1, 3), (1, 2), (1, 1), (1, 0), (2, 0), (2, 1),
                                           (2, 2), (2, 3)]
    # (0, 2): corners (0, 1) and (0, 3) both at 1: the smaller cell, (0, 1), wins the tie
    assert sweep_around(walls, (0, 2))[:3] == [(0, 1), (0, 2), (0, 3)]


def test_a_sweep_starting_at_a_rows_east_end_goes_west_and_turns_each_row() -> None:
    walls = np.zeros((2, 3), dtype=bool)
    walls[1, 0] = True
    assert sweep_around(walls, (0, 2)) == [(0, 1), (0, 0), (0, 1), (1, 1), (1, 2)]
    # the bottom row's ends are (1, 1) and (1, 2): from (1, 2) the sweep goes west along it, then east above
    assert sweep_around(walls, (1, 2)) == [(1, 1), (0, 1), (0, 0), (0, 1), (0, 2)]


def test_a_sweep_walks_between_row_ends_around_walls_and_leaves_out_what_it_cannot_reach() -> None:
    walls = np.array([
        [False, False, False, False, True],
        [True, True, True, False, False],
        [False, False, False, False, True],
        [True, True, True, True, False],  # (3, 4) is open but cut off
    ])
    path = sweep_around(walls, (0, 0))
    check_sweep(walls, (0, 0), path)
    # row 1's open cells are (1, 3) and (1, 4), swept westward; row 2 eastward, so walked to its west end first
    assert path == [(0, 1), (0, 2), (0, 3), (1, 3), (1, 4), (1, 3), (2, 3), (2, 2), (2, 1), (2, 0), (2, 1), (2, 2),
                    (2, 3)]
    assert (3, 4) not in path


def test_a_sweep_of_a_band_of_rows_covers_only_those_rows() -> None:
    walls = np.zeros((4, 3), dtype=bool)
    walls[3, 1] = True
    assert sweep_around(walls, (0, 0), rows=(1, 3)) == [(1, 0), (1, 1), (1, 2), (2, 2), (2, 1), (2, 0)]
    # from (3, 2), its own corner: row 3 westward (around the wall at (3, 1)), then row 2 eastward
    assert sweep_around(walls, (3, 2), rows=(2, 4)) == [(2, 2), (2, 1), (2, 0), (3, 0), (2, 0), (2, 1), (2, 2)]
    # a band whose open cells the start cannot reach gives nothing
    cut = np.zeros((3, 3), dtype=bool)
    cut[1, :] = True
    assert sweep_around(cut, (0, 0), rows=(2, 3)) == []
    assert sweep_around(cut, (0, 0), rows=(0, 3)) == [(0, 1), (0, 2)]


def test_walls_read_as_0_1_integers_give_a_true_or_false_mask_that_picks_the_cut_off_cells() -> None:
    # a mask read from a file holds 0/1 integers; the cells it cuts off must still select cells, not index rows
    walls = np.array([[0, 1, 0], [1, 1, 0], [0, 0, 0]])
    cut = unreachable(walls, (0, 0))
    assert cut.dtype == np.bool_
    names = np.array([["a", "b", "c"], ["d", "e", "f"], ["g", "h", "i"]])
    assert names[cut].tolist() == ["c", "f", "g", "h", "i"]
    assert names[reachable(walls, (0, 0))].tolist() == ["a"]
    assert names[reachable(walls, (2, 0))].tolist() == ["c", "f", "g", "h", "i"]


def test_a_sweep_of_a_band_away_from_the_start_walks_to_its_corner_a_step_at_a_time() -> None:
    # from (0, 1) the corners of row 2 are both 3 steps away: (2, 0), the smaller, reached down then west
    path = sweep_around(np.zeros((3, 3), dtype=bool), (0, 1), rows=(2, 3))
    assert path == [(1, 1), (2, 1), (2, 0), (2, 1), (2, 2)]
    check_sweep(np.zeros((3, 3), dtype=bool), (0, 1), path)
    walls = np.zeros((4, 4), dtype=bool)
    walls[3, 0] = True
    # rows 2-3 from (0, 3): row 3's east end (3, 3) is 3 away, its west end (3, 1) 5, row 2's (2, 3) 2
    path = sweep_around(walls, (0, 3), rows=(2, 4))
    check_sweep(walls, (0, 3), path)
    assert path == [(1, 3), (2, 3), (2, 2), (2, 1), (2, 0), (2, 1), (3, 1), (3, 2), (3, 3)]
