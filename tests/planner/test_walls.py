"""Planners on masked grids: no leg, route or survey path enters a wall (outside the area or a no-go zone), and
cells cut off by walls are reported, not looped on."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner import DRONE_PLANNERS, PlannerConfig, PlanningError, coverage_path, plan_arrays
from planner.oracle import oracle_moves
from planner.reach import reachable, shortest_path, sweep_around, unreachable
from planner.robot import best_leg

Cell = tuple[int, int]


@st.composite
def masked(draw: st.DrawFn, max_side: int = 9) -> tuple[np.ndarray, Cell, Cell]:
    """``(walls, person, drone)``: random walls (up to 40% of the cells), two open starts with an open
    neighbour each."""
    rows = draw(st.integers(3, max_side))
    cols = draw(st.integers(3, max_side))
    seed = draw(st.integers(0, 2**32 - 1))
    density = draw(st.floats(0.0, 0.4))
    walls = np.random.default_rng(seed).random((rows, cols)) < density
    open_cells = [(int(r), int(c)) for r, c in zip(*np.nonzero(~walls))
                  if any(0 <= r + dr < rows and 0 <= c + dc < cols and not walls[r + dr, c + dc]
                         for dr, dc in ((-1, 0), (1, 0), (0, 1), (0, -1)))]
    if len(open_cells) < 2:
        walls[:] = False
        open_cells = [(0, 0), (rows - 1, cols - 1)]
    person = open_cells[draw(st.integers(0, len(open_cells) - 1))]
    drone = open_cells[draw(st.integers(0, len(open_cells) - 1))]
    return walls, person, drone


def _steps_ok(start: Cell, cells: list[Cell] | tuple[Cell, ...], walls: np.ndarray) -> None:
    prev = start
    for cell in cells:
        assert abs(cell[0] - prev[0]) + abs(cell[1] - prev[1]) == 1, (prev, cell)
        assert not walls[cell], f"entered wall cell {cell}"
        prev = cell


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=masked(), planner=st.sampled_from(DRONE_PLANNERS), guidance=st.sampled_from(["mars", "mars-paper"]))
def test_no_leg_and_no_recommended_route_enters_a_wall(case: tuple[np.ndarray, Cell, Cell], planner: str,
                                                       guidance: str) -> None:
    walls, person, drone = case
    pmf = np.where(walls, 0.0, 0.2)
    cfg = PlannerConfig(drone_planner=planner, variant=guidance)
    memory = None
    here = drone
    for _ in range(3):  # a few turns, so lawnmower sweeps and warm starts are exercised
        plan = plan_arrays(pmf, walls.copy(), person=person, drones={1: here}, goals_left=2.0, fp_rate=0.1,
                           fn_rate=0.01, memory=memory, config=cfg, walls=walls)
        leg = plan.robot_legs[1]
        _steps_ok(here, leg, walls)
        _steps_ok(person, plan.guidance.path[1:], walls)
        memory = plan.memory
        here = leg[-1] if leg else here


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=masked(), method=st.sampled_from(["lawnmower", "mars", "random"]))
def test_survey_paths_go_around_walls_and_cover_what_they_can_reach(case: tuple[np.ndarray, Cell, Cell],
                                                                    method: str) -> None:
    walls, _, start = case
    path = coverage_path(walls.shape, start, method=method, walls=walls, rng=1,
                         config=PlannerConfig(cells_per_leg=3))
    _steps_ok(start, path, walls)
    reach = reachable(walls, start)
    visited = np.zeros(walls.shape, dtype=bool)
    visited[start] = True
    for cell in path:
        visited[cell] = True
    assert not (visited & ~reach).any()
    if method != "random":
        assert np.array_equal(visited, reach)  # every reachable cell, nothing else
        assert len(path) <= 4 * walls.size  # ended, did not loop
    assert np.array_equal(unreachable(walls, start), ~walls & ~reach)


def test_a_corridor_is_walked_around_a_no_go_strip_and_the_far_side_is_reported() -> None:
    walls = np.zeros((6, 9), dtype=bool)
    walls[0:5, 4] = True  # a no-go strip with a gap at the bottom row
    assert shortest_path(walls, (0, 3), (0, 5)) == [(1, 3), (2, 3), (3, 3), (4, 3), (5, 3), (5, 4), (5, 5),
                                                   (4, 5), (3, 5), (2, 5), (1, 5), (0, 5)]
    assert oracle_moves((0, 3), [(0, 5)], walls=walls) == 13 and oracle_moves((0, 3), [(0, 5)]) == 3
    walls[5, 4] = True  # now closed
    with pytest.raises(PlanningError, match="cannot be reached"):
        shortest_path(walls, (0, 3), (0, 5))
    cut = unreachable(walls, (0, 0))
    assert cut.sum() == 6 * 4 and cut[:, 5:].all()
    sweep = sweep_around(walls, (0, 0))
    assert {c for c in sweep} | {(0, 0)} == {(r, c) for r in range(6) for c in range(4)}
    leg = best_leg(np.ones((6, 9)), np.zeros((6, 9)), (0, 3), 3, 0.9, walls=walls)
    assert all(not walls[c] for c in leg) and len(leg) == 3


def test_a_walled_in_start_gets_an_empty_leg_not_a_step_into_the_wall() -> None:
    walls = np.ones((3, 3), dtype=bool)
    walls[1, 1] = False
    assert best_leg(np.ones((3, 3)), np.zeros((3, 3)), (1, 1), 3, 0.9, walls=walls) == ()
    assert coverage_path((3, 3), (1, 1), method="lawnmower", walls=walls) == []
    with pytest.raises(PlanningError, match="no-go"):
        coverage_path((3, 3), (0, 0), walls=walls)
