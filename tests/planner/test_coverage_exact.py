"""`mars plan`'s survey paths, exactly: each method's path against its building blocks (the lawnmower's sweep,
a random walk from the same seed, the robot MDP's legs on the PMF read negative cell by cell), the
cap on the cells flown, and every refusal word for word."""

from __future__ import annotations

import numpy as np
import pytest

from mission.sensor import SensorModel
from planner.baselines import lawnmower_path, random_leg
from planner.config import PlannerConfig
from planner.coverage import coverage_path
from planner.errors import PlanningError
from planner.reach import reachable, shortest_path, unreachable
from planner.robot import best_leg, cell_reward_mdp, information_gain, solve

Cell = tuple[int, int]


@pytest.mark.parametrize(("shape", "start", "kwargs", "message"), [
    ((0, 3), (0, 0), {}, "an empty grid (0, 3)"),
    ((3, 0), (0, 0), {}, "an empty grid (3, 0)"),
    ((2, 3), (2, 0), {}, "start (2, 0) is outside the 2x3 grid"),
    ((2, 3), (0, 3), {}, "start (0, 3) is outside the 2x3 grid"),
    ((2, 3), (-1, 0), {}, "start (-1, 0) is outside the 2x3 grid"),
    ((2, 3), (0, -1), {}, "start (0, -1) is outside the 2x3 grid"),
    ((2, 3), (0, 0), {"walls": np.zeros((3, 2), bool)}, "walls have shape (3, 2), expected (2, 3)"),
    ((2, 3), (0, 1), {"walls": np.array([[0, 1, 0], [0, 0, 0]])},
     "start (0, 1) is outside the search area or in a no-go zone"),
    ((2, 3), (0, 0), {"method": "spiral"}, "unknown coverage method 'spiral'; expected one of lawnmower, mars, random"),
    ((2, 3), (0, 0), {"method": "mars", "pmf": np.full((3, 2), 0.5)}, "pmf has shape (3, 2), expected (2, 3)"),
])
def test_a_bad_survey_is_refused_word_for_word(shape: tuple[int, int], start: Cell, kwargs: dict[str, object],
                                               message: str) -> None:
    with pytest.raises(PlanningError) as err:
        coverage_path(shape, start, **kwargs)  # type: ignore[arg-type]
    assert str(err.value) == message


def test_the_edges_of_the_grid_are_valid_starts() -> None:
    assert coverage_path((2, 3), (1, 2)) == [(1, 1), (1, 0), (0, 0), (0, 1), (0, 2)]
    assert coverage_path((1, 1), (0, 0)) == [] and coverage_path((1, 1), (0, 0), method="mars") == []


def test_the_lawnmower_survey_is_the_sweep_cut_at_the_cells_asked_for() -> None:
    walls = np.zeros((4, 5), dtype=bool)
    walls[1:3, 2] = True
    full = lawnmower_path((4, 5), (3, 4), walls=walls)
    assert coverage_path((4, 5), (3, 4), walls=walls) == full
    assert coverage_path((4, 5), (3, 4), walls=walls.astype(int), n_cells=7) == full[:7]
    assert coverage_path((4, 5), (3, 4), n_cells=0) == []
    assert coverage_path((4, 5), (3, 4), walls=np.zeros((4, 5), int)) == lawnmower_path((4, 5), (3, 4))


@pytest.mark.parametrize("rng", [0, 7])
def test_the_random_survey_is_a_random_walk_of_every_cell_or_as_many_as_asked(rng: int) -> None:
    walls = np.zeros((3, 4), dtype=bool)
    walls[1, 1:3] = True
    assert coverage_path((3, 4), (0, 0), method="random", rng=rng) == list(
        random_leg((3, 4), (0, 0), 12, np.random.default_rng(rng)))
    assert coverage_path((3, 4), (2, 3), method="random", rng=rng, walls=walls, n_cells=5) == list(
        random_leg((3, 4), (2, 3), 5, np.random.default_rng(rng), walls=walls))
    gen = np.random.default_rng(rng)
    assert coverage_path((3, 4), (0, 0), method="random", rng=gen, n_cells=3) == list(
        random_leg((3, 4), (0, 0), 3, np.random.default_rng(rng)))


def read_negative(p: float, sensor: SensorModel) -> float:
    """The probability after a negative reading, by Bayes' rule."""
    miss, clear = p * sensor.fn_rate, (1 - p) * (1 - sensor.fp_rate)
    return miss / (miss + clear) if miss + clear > 0 else p


def worth(p: np.ndarray, flown: np.ndarray, sensor: SensorModel, floor: float) -> np.ndarray:
    """A cell's value to the survey: its information gain, a tenth of it once flown over, at least ``floor``
    while not flown."""
    gain = information_gain(p, sensor.fp_rate, sensor.fn_rate)
    return np.where(flown, 0.1 * gain, np.maximum(gain, floor))


def fly(p: np.ndarray, flown: np.ndarray, cells: list[Cell], sensor: SensorModel) -> None:
    for cell in cells:
        flown[cell] = True
        p[cell] = read_negative(p[cell], sensor)


def window_by_hand(p: np.ndarray, flown: np.ndarray, here: Cell, cfg: PlannerConfig, sensor: SensorModel,
                   walls: np.ndarray | None) -> list[Cell]:
    """One solve on the 25 x 25 cells around ``here`` (cut at the grid's edges), solved cold, and up to four legs
    on it with the values read again after each; when every cell there is flown, a walk to the nearest cell not
    flown yet (ties in reading order), as many cells of it as a leg."""
    top, left = max(0, here[0] - 12), max(0, here[1] - 12)
    box = (slice(top, here[0] + 13), slice(left, here[1] + 13))
    if flown[box].all():
        todo = [(int(r), int(c)) for r, c in np.argwhere(~flown)]
        goal = min(todo, key=lambda k: abs(k[0] - here[0]) + abs(k[1] - here[1]))
        leg = shortest_path(walls, here, goal)[: cfg.cells_per_leg]
        fly(p, flown, leg, sensor)
        return leg
    local = None if walls is None else walls[box]
    value = worth(p[box], flown[box], sensor, 0.05)
    mdp = cell_reward_mdp(value, gamma=cfg.leg_gamma, dtype=cfg.dtype, walls=local)
    tail = solve(mdp, solver=cfg.solver, tol=cfg.tol).values.reshape(value.shape)
    out: list[Cell] = []
    at = (here[0] - top, here[1] - left)
    for _ in range(4):
        if flown[box].all():
            break
        value = worth(p[box], flown[box], sensor, 0.05)
        leg = [(r + top, c + left) for r, c in best_leg(value, tail, at, cfg.cells_per_leg, cfg.leg_gamma,
                                                        walls=local)]
        if not leg:
            break
        fly(p, flown, leg, sensor)
        out += leg
        at = (leg[-1][0] - top, leg[-1][1] - left)
    return out


def mars_by_hand(shape: tuple[int, int], start: Cell, pmf: np.ndarray, cfg: PlannerConfig, sensor: SensorModel,
                 walls: np.ndarray | None, limit: int | None) -> list[Cell]:
    """Leg after leg: the robot MDP on the cells' worth (value iteration from the previous leg's values; policy
    iteration's policy does not depend on where it starts), its best leg, every cell flown over read negative,
    until every reachable cell is flown or the cap; beyond 32 x 32 cells by :func:`window_by_hand`."""
    p = pmf.astype(float).copy()
    flown = np.zeros(shape, dtype=bool) if walls is None else walls | unreachable(walls, start)
    fly(p, flown, [start], sensor)
    here, out = start, list[Cell]()
    cap = limit if limit is not None else 4 * shape[0] * shape[1]
    last = None
    while len(out) < cap and not flown.all():
        if shape[0] * shape[1] > 1024:
            leg = window_by_hand(p, flown, here, cfg, sensor, walls)
            out += leg[: cap - len(out)]
            if not leg:
                break
            here = out[-1]
            continue
        value = worth(p, flown, sensor, 0.0)
        last = solve(cell_reward_mdp(value, gamma=cfg.leg_gamma, dtype=cfg.dtype, walls=walls), solver=cfg.solver,
                     tol=cfg.tol, warm=last)
        tail = last.values.reshape(shape)
        leg = list(best_leg(value, tail, here, cfg.cells_per_leg, cfg.leg_gamma, walls=walls))
        if not leg:
            break
        leg = leg[: cap - len(out)]
        fly(p, flown, leg, sensor)
        out += leg
        here = leg[-1]
    return out


CASES = [
    # shape, start, cfg, sensor, walls (None or a seed), cells
    ((4, 5), (0, 0), PlannerConfig(), SensorModel(), None, None),
    ((4, 5), (2, 3), PlannerConfig(cells_per_leg=2, leg_gamma=0.5), SensorModel(0.2, 0.1), None, None),
    ((3, 6), (1, 0), PlannerConfig(cells_per_leg=4, dtype="float64", solver="value", tol=1e-9),
     SensorModel(0.05, 0.3), 3, None),
    ((5, 4), (4, 3), PlannerConfig(leg_gamma=0.9), SensorModel(0.3, 0.0), 5, 11),
    ((4, 4), (1, 1), PlannerConfig(cells_per_leg=5), SensorModel(0.1, 0.05), None, 9),
    # value iteration stopped early, each leg's solve going on from the last one's values: the legs differ from
    # policy iteration's, and from a cold start's
    ((5, 6), (0, 0), PlannerConfig(solver="value", tol=0.2, dtype="float64"), SensorModel(0.1, 0.1), None, None),
    ((6, 5), (3, 2), PlannerConfig(solver="value", tol=0.5), SensorModel(0.05, 0.2), 7, None),
    # 32 x 32 cells, not more: planned on the whole grid
    ((32, 32), (16, 15), PlannerConfig(), SensorModel(0.15, 0.05), None, 40),
]


@pytest.mark.parametrize(("shape", "start", "cfg", "sensor", "walls", "cells"), CASES)
def test_the_mars_survey_flies_the_robot_mdps_best_leg_on_the_pmf_read_negative(
        shape: tuple[int, int], start: Cell, cfg: PlannerConfig, sensor: SensorModel, walls: int | None,
        cells: int | None) -> None:
    rng = np.random.default_rng(len(shape) + start[0] * 7 + start[1])
    pmf = rng.choice([0.02, 0.1, 0.3, 0.5, 0.7, 0.95], size=shape)
    mask = None
    if walls is not None:
        mask = np.random.default_rng(walls).uniform(size=shape) < 0.25
        mask[start] = False
    got = coverage_path(shape, start, method="mars", pmf=pmf, config=cfg, sensor=sensor, walls=mask, n_cells=cells)
    assert got == mars_by_hand(shape, start, pmf, cfg, sensor, mask, cells)
    if cells is not None:
        assert len(got) == cells
    else:
        flown = {start, *got}
        assert flown == {(r, c) for r in range(shape[0]) for c in range(shape[1])
                         if mask is None or not (mask | unreachable(mask, start))[r, c]}


def test_the_mars_survey_defaults_to_an_even_pmf_the_planners_defaults_and_the_default_sensor() -> None:
    even = np.full((3, 4), 0.5)
    assert coverage_path((3, 4), (0, 1), method="mars") == mars_by_hand((3, 4), (0, 1), even, PlannerConfig(),
                                                                        SensorModel(), None, None)
    assert coverage_path((3, 4), (0, 1), method="mars", pmf=even.tolist()) == coverage_path((3, 4), (0, 1),
                                                                                            method="mars")


def test_the_mars_survey_leaves_the_callers_pmf_as_it_was() -> None:
    pmf = np.full((3, 3), 0.4)
    coverage_path((3, 3), (0, 0), method="mars", pmf=pmf)
    assert (pmf == 0.4).all()


def test_the_mars_survey_of_a_walled_in_start_is_empty() -> None:
    walls = np.ones((3, 3), dtype=bool)
    walls[1, 1] = False
    walls[2, 2] = False  # open, but cut off
    assert coverage_path((3, 3), (1, 1), method="mars", walls=walls) == []


def strip(shape: tuple[int, int], rows: int) -> np.ndarray:
    """Walls everywhere but the top ``rows`` rows."""
    walls = np.ones(shape, dtype=bool)
    walls[:rows] = False
    return walls


@pytest.mark.parametrize(("shape", "start", "walls", "cfg", "cells"), [
    ((33, 32), (16, 15), None, PlannerConfig(), 60),  # one cell over 32 x 32: windows
    ((32, 34), (0, 33), None, PlannerConfig(cells_per_leg=2, leg_gamma=0.6), 45),
    ((33, 33), (2, 16), strip((33, 33), 4), PlannerConfig(), None),  # the whole strip, walking across flown cells
    ((40, 30), (1, 2), strip((40, 30), 3), PlannerConfig(cells_per_leg=4, solver="value", dtype="float64"), None),
])
def test_a_large_mars_survey_plans_on_windows_and_walks_to_what_is_left(
        shape: tuple[int, int], start: Cell, walls: np.ndarray | None, cfg: PlannerConfig, cells: int | None) -> None:
    pmf = np.random.default_rng(shape[0] + start[1]).choice([0.01, 0.2, 0.5, 0.8], size=shape)
    sensor = SensorModel(0.15, 0.05)
    got = coverage_path(shape, start, method="mars", pmf=pmf, config=cfg, sensor=sensor, walls=walls, n_cells=cells)
    assert got == mars_by_hand(shape, start, pmf, cfg, sensor, walls, cells)
    if walls is not None:
        assert {start, *got} == {(r, c) for r in range(shape[0]) for c in range(shape[1]) if not walls[r, c]}


def along(shape: tuple[int, int], width: int, *, down: bool) -> np.ndarray:
    """Walls everywhere but a strip ``width`` cells wide down the grid's first columns (``down``) or along its
    first rows, with a short wall across it in the middle, open at one side."""
    walls = np.ones(shape, dtype=bool)
    if down:
        walls[:, :width] = False
        walls[shape[0] // 2 + 3, 1:width] = True
    else:
        walls[:width] = False
        walls[1:width, shape[1] // 2 + 3] = True
    return walls


@pytest.mark.parametrize(("shape", "start", "down", "cfg"), [
    ((60, 20), (30, 1), True, PlannerConfig()),
    ((70, 16), (20, 2), True, PlannerConfig(cells_per_leg=2)),
    ((50, 22), (45, 0), True, PlannerConfig(cells_per_leg=4, leg_gamma=0.6)),
    ((20, 60), (1, 30), False, PlannerConfig()),
    ((16, 70), (2, 50), False, PlannerConfig(cells_per_leg=2)),
    # value iteration stopped early (a coarse tol): its legs differ from policy iteration's, so the window's
    # solve must use the solver, tolerance and dtype asked for
    ((60, 20), (30, 1), True, PlannerConfig(solver="value", tol=0.3, dtype="float64")),
    ((20, 60), (1, 30), False, PlannerConfig(solver="value", tol=0.5)),
])
def test_a_long_large_survey_windows_both_ways_and_walks_around_walls_to_what_is_left(
        shape: tuple[int, int], start: Cell, down: bool, cfg: PlannerConfig) -> None:
    # a strip down or along the grid: each window is 25 cells of it; once a window is all flown the drone walks
    # to the nearest cell not flown yet, on either side, around the wall across the strip
    walls = along(shape, 3, down=down)
    pmf = np.random.default_rng(shape[1]).choice([0.01, 0.2, 0.5, 0.8], size=shape)
    sensor = SensorModel(0.1, 0.1)
    got = coverage_path(shape, start, method="mars", pmf=pmf, config=cfg, sensor=sensor, walls=walls)
    assert got == mars_by_hand(shape, start, pmf, cfg, sensor, walls, None)
    assert {start, *got} == {(r, c) for r in range(shape[0]) for c in range(shape[1]) if not walls[r, c]}
    here = start
    for cell in got:
        assert abs(cell[0] - here[0]) + abs(cell[1] - here[1]) == 1 and not walls[cell]
        here = cell


def test_a_large_survey_of_a_maze_walks_to_the_nearest_cell_left_on_either_side() -> None:
    # 461 open cells of 33 x 32 cut up by walls: windows all flown are left for the nearest cell not flown, to the
    # west as well as to the east of the drone
    rng = np.random.default_rng(10)
    walls = rng.uniform(size=(33, 32)) < 0.42
    walls[16, 30] = False
    pmf = rng.choice([0.01, 0.2, 0.5, 0.8], size=(33, 32))
    sensor = SensorModel(0.1, 0.1)
    got = coverage_path((33, 32), (16, 30), method="mars", pmf=pmf, sensor=sensor, walls=walls)
    assert got == mars_by_hand((33, 32), (16, 30), pmf, PlannerConfig(), sensor, walls, None)
    assert {(16, 30), *got} == {(int(r), int(c)) for r, c in np.argwhere(reachable(walls, (16, 30)))}


def test_walls_given_as_0_1_integers_survey_as_true_and_false() -> None:
    walls = np.zeros((4, 5), dtype=int)
    walls[1:3, 2] = 1
    walls[0, 4] = 1
    pmf = np.random.default_rng(4).choice([0.1, 0.5, 0.7], size=(4, 5))
    got = coverage_path((4, 5), (3, 0), method="mars", pmf=pmf, walls=walls)
    assert got == coverage_path((4, 5), (3, 0), method="mars", pmf=pmf, walls=walls.astype(bool))
    assert got == mars_by_hand((4, 5), (3, 0), pmf, PlannerConfig(), SensorModel(), walls.astype(bool), None)
    assert {(3, 0), *got} == {(r, c) for r in range(4) for c in range(5) if not walls[r, c]}


def test_a_survey_that_values_a_cell_at_nothing_stops_after_four_times_the_cells() -> None:
    # (0, 1) is certain to be empty: no reading there is worth anything, so it is never flown and the survey
    # never ends by itself; it stops at 4 x 6 cells
    pmf = np.array([[0.5, 0.0, 0.5], [0.5, 0.5, 0.5]])
    got = coverage_path((2, 3), (0, 0), method="mars", pmf=pmf)
    assert len(got) == 24 and (0, 1) not in got
    assert got == mars_by_hand((2, 3), (0, 0), pmf, PlannerConfig(), SensorModel(), None, None)

