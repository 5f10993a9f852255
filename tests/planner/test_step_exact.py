"""``plan_step``'s own rules, exactly: the drones' per-cell value term by term, the baselines' legs as their
planners give them, the agents' bounds, a one-cell grid, the memory handed to the next turn, the count
conditioning and the layouts' seed."""

from __future__ import annotations

import dataclasses
import math
from itertools import pairwise

import numpy as np
import pytest

from mission import (
    STUDY_GRID,
    MissionConfig,
    MissionCreated,
    PersonActed,
    Reading,
    Scenario,
    apply,
    initial_state,
)
from mission.area import AreaSpec, SearchArea
from mission.state import MissionState
from planner import GuidanceMemory, PlannerConfig, plan_arrays, plan_step
from planner.baselines import band, greedy_leg, lawnmower_path, random_leg
from planner.count import condition_on_count
from planner.errors import PlanningError
from planner.hindsight import choose
from planner.human import Route
from planner.lookahead import lookahead_legs
from planner.mdp import Solution
from planner.robot import cell_reward_mdp, information_gain, paper_legs, solve
from planner.legs import mars_value
from planner.step import LAYOUT_SEED

Cell = tuple[int, int]
# every weight of the drones' value off: each test below turns one on
BARE = PlannerConfig(
    near_person_weight=0.0,
    route_weight=0.0,
    near_goal_weight=0.0,
    hole_weight=0.0,
    endgame_goals=0,
    endgame_far_weight=0.0,
)
ROW = np.array([[0.3, 0.5, 0.2, 0.4]])


def _weight(
    pmf: np.ndarray,
    person: Cell | None,
    route: Route | None,
    config: PlannerConfig,
    goals_left: float | None = None,
) -> np.ndarray:
    """The weight mars_value puts on each cell's information gain (fp 0.1, fn 0.05)."""
    value = mars_value(pmf, person, route, 0.1, 0.05, config, goals_left)
    return value / information_gain(pmf, 0.1, 0.05)


def test_with_every_weight_off_a_cell_is_worth_its_information_gain() -> None:
    np.testing.assert_allclose(
        mars_value(ROW, (0, 0), None, 0.1, 0.05, BARE), information_gain(ROW, 0.1, 0.05), rtol=1e-12
    )


def test_near_the_person_a_cell_weighs_one_plus_the_weight_times_exp_of_minus_distance_over_scale() -> None:
    cfg = BARE.with_(near_person_weight=16.0, near_person_scale=1.5)
    expect = [1 + 16 * math.exp(-d / 1.5) for d in (1, 0, 1, 2)]
    np.testing.assert_allclose(_weight(ROW, (0, 1), None, cfg)[0], expect, rtol=1e-12)
    # a scale of 0: only the person's own cell is weighted up
    np.testing.assert_allclose(
        _weight(ROW, (0, 1), None, cfg.with_(near_person_scale=0.0))[0], [1, 17, 1, 1], rtol=1e-12
    )
    # no person: no weight
    np.testing.assert_allclose(_weight(ROW, None, None, cfg)[0], [1, 1, 1, 1], rtol=1e-12)


def test_in_the_endgame_far_cells_weigh_more_in_proportion_to_their_distance() -> None:
    pmf = np.full((2, 3), 0.3)
    cfg = BARE.with_(endgame_goals=2, endgame_far_weight=3.0)
    # distance / (rows + cols - 2) = d / 3 from the person at (0, 0)
    expect = np.array([[0, 1, 2], [1, 2, 3]]) / 3 * 3.0 + 1
    np.testing.assert_allclose(_weight(pmf, (0, 0), None, cfg, goals_left=2.0), expect, rtol=1e-12)
    np.testing.assert_allclose(_weight(pmf, (0, 0), None, cfg, goals_left=1.0), expect, rtol=1e-12)
    for outside in (2.5, None):  # more targets left than the endgame's, or an unknown count: no weight
        np.testing.assert_allclose(_weight(pmf, (0, 0), None, cfg, goals_left=outside), np.ones((2, 3)))
    np.testing.assert_allclose(_weight(pmf, None, None, cfg, goals_left=1.0), np.ones((2, 3)))
    # a one-row, one-column grid: the divisor is at least 1
    one = np.full((1, 2), 0.3)
    np.testing.assert_allclose(_weight(one, (0, 0), None, cfg, goals_left=1.0)[0], [1, 4], rtol=1e-12)


def test_a_hole_among_read_cells_weighs_more_by_the_share_of_its_read_neighbours() -> None:
    pmf = np.full((3, 3), 0.02)  # read: worth little
    pmf[1, 1] = 0.5  # the unread hole
    pmf[0, 2] = 0.45  # unread too (gain above half the best)
    cfg = BARE.with_(hole_weight=2.0)
    w = _weight(pmf, None, None, cfg)
    # (1, 1): three of its four neighbours are read (not (0, 1)? it is read; (1, 2) read; all four read)
    assert w[1, 1] == pytest.approx(1 + 2.0 * 4 / 4)
    # (0, 1): neighbours (0, 0) read, (0, 2) unread, (1, 1) unread, off the grid counts as not read
    assert w[0, 1] == pytest.approx(1 + 2.0 * 1 / 4)
    # (0, 0): (0, 1) and (1, 0) read, two sides off the grid
    assert w[0, 0] == pytest.approx(1 + 2.0 * 2 / 4)
    assert w[0, 2] == pytest.approx(1 + 2.0 * 2 / 4)  # (0, 1) and (1, 2) read


def test_cells_near_the_end_of_the_persons_route_weigh_more() -> None:
    route = Route(start=(0, 0), actions=("E", "E"), path=((0, 0), (0, 1), (0, 2)))
    cfg = BARE.with_(near_goal_weight=4.0, near_person_scale=2.0)
    expect = [1 + 4 * math.exp(-d / 2.0) for d in (2, 1, 0, 1)]
    np.testing.assert_allclose(_weight(ROW, (0, 0), route, cfg)[0], expect, rtol=1e-12)
    empty = Route(start=(0, 0), actions=(), path=())
    np.testing.assert_allclose(_weight(ROW, (0, 0), empty, cfg)[0], [1, 1, 1, 1])


def test_the_cells_the_person_is_about_to_step_on_weigh_more_but_not_where_they_stand() -> None:
    route = Route(start=(0, 0), actions=("E", "E"), path=((0, 0), (0, 1), (0, 2)))
    cfg = BARE.with_(route_weight=0.5)
    np.testing.assert_allclose(_weight(ROW, (0, 0), route, cfg)[0], [1, 1.5, 1.5, 1], rtol=1e-12)
    np.testing.assert_allclose(_weight(ROW, (0, 0), None, cfg)[0], [1, 1, 1, 1])


def test_the_weights_add_up() -> None:
    route = Route(start=(0, 1), actions=("E",), path=((0, 1), (0, 2)))
    cfg = BARE.with_(near_person_weight=2.0, near_person_scale=1.0, route_weight=0.5, near_goal_weight=1.0)
    expect = [
        1 + 2 * math.exp(-d) + 1 * math.exp(-g) + r
        for d, g, r in ((1, 2, 0), (0, 1, 0), (1, 0, 0.5), (2, 1, 0))
    ]
    np.testing.assert_allclose(_weight(ROW, (0, 1), route, cfg)[0], expect, rtol=1e-12)


# -- plan_arrays ---------------------------------------------------------------------------------------------
def _arrays(
    pmf: np.ndarray,
    *,
    person: Cell | None,
    drones: dict[int, Cell],
    config: PlannerConfig,
    memory: GuidanceMemory | None = None,
    goals_left: float = 2.0,
    known: bool = False,
    resolved: np.ndarray | None = None,
    seed: tuple[int, ...] = (),
):
    return plan_arrays(
        pmf,
        np.zeros(pmf.shape, bool) if resolved is None else resolved,
        person=person,
        drones=drones,
        goals_left=goals_left,
        fp_rate=0.1,
        fn_rate=0.05,
        memory=memory,
        config=config,
        targets_known=known,
        sample_seed=seed,
    )


@pytest.mark.parametrize("cell", [(5, 0), (0, 9), (-1, 0), (0, -1), (5, 9)])
def test_an_agent_off_the_grid_is_refused_in_words(cell: Cell) -> None:
    pmf = np.full((5, 9), 0.1)
    with pytest.raises(PlanningError) as person:
        _arrays(pmf, person=cell, drones={}, config=PlannerConfig())
    assert str(person.value) == f"agent at {cell} is outside the 5x9 grid"
    with pytest.raises(PlanningError) as drone:
        _arrays(pmf, person=(0, 0), drones={1: (0, 0), 2: cell}, config=PlannerConfig())
    assert str(drone.value) == f"agent at {cell} is outside the 5x9 grid"


def test_agents_on_the_grids_last_row_and_column_are_accepted() -> None:
    plan = _arrays(np.full((5, 9), 0.1), person=(4, 8), drones={1: (4, 0), 2: (0, 8)}, config=PlannerConfig())
    assert set(plan.robot_legs) == {1, 2} and plan.guidance.path[0] == (4, 8)


def test_a_one_cell_grid() -> None:
    pmf = np.array([[0.3]])
    memory = GuidanceMemory(turn=4)
    plan = _arrays(pmf, person=(0, 0), drones={1: (0, 0), 7: (0, 0)}, config=PlannerConfig(), memory=memory)
    assert plan.robot_legs == {1: (), 7: ()}
    g = plan.guidance
    assert (g.path, g.actions, g.act_cell, g.explanation) == (
        ((0, 0),),
        ("act",),
        (0, 0),
        ("A one-cell grid.",),
    )
    assert plan.memory.turn == 5 and plan.memory.person == (0, 0)
    pmf[0, 0] = 0.9  # the memory keeps a copy of what the plan saw
    assert plan.memory.pmf is not None and plan.memory.pmf.tolist() == [[0.3]]
    resolved = _arrays(
        np.array([[0.0]]), person=(0, 0), drones={}, config=PlannerConfig(), resolved=np.ones((1, 1), bool)
    ).guidance
    assert (resolved.path, resolved.actions, resolved.act_cell) == (((0, 0),), (), None)
    nobody = _arrays(np.array([[0.3]]), person=None, drones={1: (0, 0)}, config=PlannerConfig())
    assert (nobody.guidance.path, nobody.guidance.actions, nobody.guidance.act_cell) == ((), (), None)
    assert nobody.memory.turn == 1 and nobody.memory.person is None


def test_without_a_person_there_is_no_route_but_the_drones_still_fly() -> None:
    plan = _arrays(np.full((3, 4), 0.3), person=None, drones={1: (0, 0)}, config=PlannerConfig())
    g = plan.guidance
    assert (g.path, g.actions, g.act_cell, g.explanation) == ((), (), None, ("No person on the grid.",))
    assert len(plan.robot_legs[1]) == 3
    assert plan.memory.route is None and plan.memory.turn == 1 and plan.memory.last_move is None


def test_the_memory_carries_the_turn_the_pmf_the_person_and_their_last_move() -> None:
    pmf = np.full((3, 5), 0.05)
    pmf[1, 4] = 0.9
    cfg = PlannerConfig(drone_planner="none")
    first = _arrays(pmf, person=(1, 1), drones={3: (0, 0)}, config=cfg)
    assert first.robot_legs == {3: ()}
    m = first.memory
    assert (m.turn, m.person, m.last_move, m.switchbacks) == (1, (1, 1), None, 0)
    assert isinstance(m.route, Route) and m.route.path == first.guidance.path
    pmf_seen = pmf.copy()
    pmf[0, 0] = 0.5
    assert m.pmf is not None and np.array_equal(m.pmf, pmf_seen)
    for to, move in (((1, 2), "E"), ((0, 2), "N"), ((1, 2), "S"), ((1, 1), "W")):
        m = _arrays(pmf, person=to, drones={}, config=cfg, memory=m).memory
        assert (m.person, m.last_move) == (to, move)
    turn = m.turn
    # a jump (not one step) keeps the last move; standing still too
    m = _arrays(pmf, person=(2, 3), drones={}, config=cfg, memory=m).memory
    assert (m.turn, m.last_move) == (turn + 1, "W")
    m = _arrays(pmf, person=(2, 3), drones={}, config=cfg, memory=m).memory
    assert m.last_move == "W"


def test_the_random_drones_walk_from_the_seed_the_turn_and_the_number_of_drones() -> None:
    pmf = np.full((5, 9), 0.2)
    cfg = PlannerConfig(drone_planner="random", seed=7)
    drones = {2: (0, 0), 1: (4, 8)}
    plan = _arrays(pmf, person=None, drones=drones, config=cfg, memory=GuidanceMemory(turn=3))
    rng = np.random.default_rng([7, 3, 2])
    expect = {sid: random_leg((5, 9), drones[sid], 3, rng) for sid in (1, 2)}
    assert plan.robot_legs == expect
    other = _arrays(pmf, person=None, drones=drones, config=cfg, memory=GuidanceMemory(turn=4))
    assert other.robot_legs != expect


def test_the_greedy_drones_claim_cells_in_id_order() -> None:
    pmf = np.full((5, 9), 0.05)
    pmf[0, 2] = pmf[0, 3] = pmf[1, 2] = 0.5
    drones = {2: (0, 0), 1: (0, 1)}
    plan = _arrays(pmf, person=None, drones=drones, config=PlannerConfig(drone_planner="greedy"))
    first = greedy_leg(pmf, (0, 1), 3)
    assert plan.robot_legs == {1: first, 2: greedy_leg(pmf, (0, 0), 3, avoid=list(first))}
    assert plan.robot_legs[2] != greedy_leg(pmf, (0, 0), 3)  # the claim mattered


def test_the_lawnmower_sweeps_its_band_and_goes_on_next_turn_where_it_stopped() -> None:
    pmf = np.full((4, 3), 0.2)
    cfg = PlannerConfig(drone_planner="lawnmower", cells_per_leg=4)
    drones = {1: (0, 0), 2: (3, 0)}
    plan = _arrays(pmf, person=None, drones=drones, config=cfg)
    one, two = band(4, 0, 2), band(4, 1, 2)
    assert (one, two) == ((0, 2), (2, 4))
    sweep1 = lawnmower_path((4, 3), (0, 0), rows=one)
    sweep2 = lawnmower_path((4, 3), (3, 0), rows=two)
    assert plan.robot_legs == {1: tuple(sweep1[:4]), 2: tuple(sweep2[:4])}
    assert plan.robot_legs[1] == ((0, 1), (0, 2), (1, 2), (1, 1))
    assert plan.memory.sweeps == {1: tuple(sweep1[4:]), 2: tuple(sweep2[4:])}
    # next turn from the leg's end: the rest of the sweep, then a new sweep from where it ended
    again = _arrays(pmf, person=None, drones={1: (1, 1), 2: (2, 1)}, config=cfg, memory=plan.memory)
    rest1 = [*sweep1[4:], *lawnmower_path((4, 3), sweep1[-1], rows=one)]
    assert again.robot_legs[1] == tuple(rest1[:4])
    assert again.robot_legs[1] == ((1, 0), (1, 1), (1, 2), (0, 2))
    # a drone that is not next to its sweep's next cell starts a new sweep from where it is
    moved = _arrays(
        pmf,
        person=None,
        drones={1: (1, 2), 2: (3, 0)},
        config=cfg,
        memory=GuidanceMemory(sweeps={1: ((1, 0),), 2: ((3, 1), (3, 2))}),
    )
    assert moved.robot_legs[1] == tuple(lawnmower_path((4, 3), (1, 2), rows=one)[:4])
    assert moved.robot_legs[2][:2] == ((3, 1), (3, 2))
    # a drone planned by another planner keeps its sweep memory untouched
    kept = _arrays(
        pmf,
        person=None,
        drones={1: (1, 1)},
        config=PlannerConfig(drone_planner="none"),
        memory=GuidanceMemory(sweeps={5: ((0, 0),)}),
    )
    assert kept.memory.sweeps == {5: ((0, 0),)}


def test_the_paper_drones_and_the_lookahead_drones_fly_their_planners_legs() -> None:
    pmf = np.random.default_rng(2).uniform(0.05, 0.6, size=(5, 9))
    drones = {1: (4, 8), 2: (0, 0)}
    cfg = PlannerConfig(variant="mars-paper")
    plan = _arrays(pmf, person=(2, 4), drones=drones, config=cfg)
    legs, _ = paper_legs(
        pmf,
        drones,
        (2, 4),
        alpha=cfg.robot_alpha,
        beta=cfg.robot_beta,
        gamma=cfg.gamma,
        steps=3,
        dtype=cfg.dtype,
        solver=cfg.solver,
        tol=cfg.tol,
    )
    assert plan.robot_legs == legs
    assert {"robot1", "robot2"} <= set(plan.memory.solutions)
    look = PlannerConfig(drone_planner="lookahead", lookahead_gamma=0.7, lookahead_tail=0.5)
    plan = _arrays(pmf, person=(2, 4), drones=drones, config=look)
    route = plan.memory.route
    assert isinstance(route, Route)
    value = mars_value(pmf, (2, 4), route, 0.1, 0.05, look, 2.0)
    assert plan.robot_legs == lookahead_legs(value, drones, 3, 0.7, tail_weight=0.5)


def test_robots_false_plans_the_guidance_only() -> None:
    pmf = np.full((3, 4), 0.3)
    plan = plan_arrays(
        pmf,
        np.zeros((3, 4), bool),
        person=(0, 0),
        drones={1: (2, 3)},
        goals_left=1.0,
        fp_rate=0.1,
        fn_rate=0.05,
        memory=None,
        config=PlannerConfig(),
        robots=False,
    )
    assert plan.robot_legs == {} and plan.guidance.actions


def test_the_hindsight_layouts_are_seeded_with_the_layout_seed_then_the_sample_seed_mod_2_to_the_32() -> None:
    assert LAYOUT_SEED == 0
    pmf = np.random.default_rng(5).uniform(0.02, 0.3, size=(5, 9))
    resolved = np.zeros((5, 9), bool)
    cfg = PlannerConfig(variant="hindsight", samples=32)
    for seed in ((), (3,), (1, 2)):
        plan = _arrays(pmf, person=(2, 2), drones={}, config=cfg, goals_left=3.0, known=True, seed=seed)
        direct = choose(
            pmf,
            resolved,
            (2, 2),
            count=3,
            old=None,
            config=cfg,
            rng=np.random.default_rng([LAYOUT_SEED, *seed]),
        )
        assert plan.guidance.explanation[0] == direct.headline
        assert plan.guidance.path == direct.route.path
    wrapped = _arrays(
        pmf, person=(2, 2), drones={}, config=cfg, goals_left=3.0, known=True, seed=(2**32 + 3,)
    )
    three = _arrays(pmf, person=(2, 2), drones={}, config=cfg, goals_left=3.0, known=True, seed=(3,))
    assert wrapped.guidance.explanation == three.guidance.explanation
    # an unknown count: the layouts draw the count too
    unknown = _arrays(pmf, person=(2, 2), drones={}, config=cfg, goals_left=3.0, known=False)
    direct = choose(pmf, resolved, (2, 2), count=None, old=None, config=cfg, rng=np.random.default_rng([0]))
    assert unknown.guidance.explanation[0] == direct.headline
    fractional = _arrays(pmf, person=(2, 2), drones={}, config=cfg, goals_left=2.5, known=True)
    assert fractional.guidance.explanation[0] == direct.headline


# -- large grids: the person's MDP and each drone's MDP on a window around them ------------------------------
WINDOWED = PlannerConfig(local_radius=2, local_above_cells=10)
WHOLE = PlannerConfig(local_radius=0)
FIELD = np.array(
    [
        [0.07, 0.16, 0.48, 0.36, 0.07, 0.27, 0.3, 0.11, 0.45],
        [0.09, 0.25, 0.32, 0.27, 0.36, 0.45, 0.57, 0.18, 0.4],
        [0.42, 0.19, 0.02, 0.58, 0.01, 0.2, 0.54, 0.36, 0.29],
        [0.47, 0.04, 0.43, 0.01, 0.01, 0.01, 0.56, 0.14, 0.39],
        [0.19, 0.45, 0.44, 0.15, 0.01, 0.4, 0.42, 0.5, 0.27],
        [0.46, 0.53, 0.08, 0.51, 0.25, 0.3, 0.1, 0.43, 0.19],
        [0.01, 0.18, 0.35, 0.25, 0.38, 0.13, 0.12, 0.45, 0.46],
    ]
)


def _shifted(cells: tuple[Cell, ...], r0: int, c0: int) -> tuple[Cell, ...]:
    return tuple((r + r0, c + c0) for r, c in cells)


@pytest.mark.parametrize(
    ("here", "window"), [((3, 4), (1, 6, 2, 7)), ((0, 8), (0, 3, 6, 9)), ((6, 0), (4, 7, 0, 3))]
)
def test_on_a_large_grid_a_drone_plans_on_the_window_around_it(
    here: Cell, window: tuple[int, int, int, int]
) -> None:
    r0, r1, c0, c1 = window
    plan = _arrays(FIELD, person=None, drones={1: here}, config=WINDOWED)
    alone = _arrays(
        FIELD[r0:r1, c0:c1].copy(), person=None, drones={1: (here[0] - r0, here[1] - c0)}, config=WHOLE
    )
    assert plan.robot_legs[1] == _shifted(alone.robot_legs[1], r0, c0)
    assert all(r0 <= r < r1 and c0 <= c < c1 for r, c in plan.robot_legs[1])


@pytest.mark.parametrize("transposed", [False, True])
def test_a_valuable_cell_outside_the_drones_window_is_not_seen(transposed: bool) -> None:
    def t(cell: Cell) -> Cell:
        return (cell[1], cell[0]) if transposed else cell

    pmf = np.full((3, 12), 0.01)
    pmf[:, 9:] = 0.5  # the best cells by far, from 3 columns east of the drone (or rows south)
    pmf[0, 5] = 0.1  # the best one within 2
    if transposed:
        pmf = pmf.T.copy()
    drone = {1: t((1, 6))}
    whole = _arrays(pmf, person=None, drones=drone, config=WHOLE).robot_legs[1]
    assert t(whole[-1])[1] == 9 and t((0, 5)) not in whole  # heads east
    windowed = _arrays(pmf, person=None, drones=drone, config=WINDOWED).robot_legs[1]
    assert t((0, 5)) in windowed
    # a grid of exactly local_above_cells cells is planned whole
    at_edge = _arrays(pmf, person=None, drones=drone, config=WINDOWED.with_(local_above_cells=36))
    assert at_edge.robot_legs[1] == whole


def test_windowed_drones_read_different_cells_and_warm_starts_change_no_leg() -> None:
    drones = {1: (3, 4), 2: (3, 4)}
    first = _arrays(FIELD, person=(0, 0), drones=drones, config=WINDOWED)
    assert not set(first.robot_legs[1]) & set(first.robot_legs[2])
    assert set(first.memory.solutions) >= {"robot1", "robot2", "human0"}
    moved = {1: first.robot_legs[1][-1], 2: first.robot_legs[2][-1]}
    warm = _arrays(FIELD, person=(0, 0), drones=moved, config=WINDOWED, memory=first.memory)
    cold = _arrays(FIELD, person=(0, 0), drones=moved, config=WINDOWED)
    assert warm.robot_legs == cold.robot_legs
    assert (warm.guidance.actions, warm.guidance.path) == (cold.guidance.actions, cold.guidance.path)


@pytest.mark.parametrize(
    ("person", "window"), [((3, 4), (1, 6, 2, 7)), ((6, 0), (4, 7, 0, 3)), ((1, 8), (0, 4, 6, 9))]
)
def test_on_a_large_grid_the_persons_route_is_planned_on_the_window_around_them(
    person: Cell, window: tuple[int, int, int, int]
) -> None:
    r0, r1, c0, c1 = window
    cfg = WINDOWED.with_(drone_planner="none")
    g = _arrays(FIELD, person=person, drones={}, config=cfg).guidance
    alone = _arrays(
        FIELD[r0:r1, c0:c1].copy(),
        person=(person[0] - r0, person[1] - c0),
        drones={},
        config=WHOLE.with_(drone_planner="none"),
    ).guidance
    assert g.actions == alone.actions and g.path == _shifted(alone.path, r0, c0)


def test_a_likely_cell_outside_the_persons_window_is_not_walked_to() -> None:
    pmf = np.full((3, 12), 0.02)
    pmf[1, 11] = 0.95
    cfg = PlannerConfig(drone_planner="none", local_radius=3, local_above_cells=10)
    whole = _arrays(pmf, person=(1, 3), drones={}, config=cfg.with_(local_radius=0)).guidance
    assert whole.act_cell == (1, 11)
    windowed = _arrays(pmf, person=(1, 3), drones={}, config=cfg).guidance
    assert windowed.act_cell != (1, 11) and all(c <= 6 for _, c in windowed.path)
    # the window follows the person: once it holds the cell, the route goes there, whatever the last route was
    later = _arrays(pmf, person=(1, 8), drones={}, config=cfg, memory=GuidanceMemory()).guidance
    assert later.act_cell == (1, 11)


# -- a known number of targets: the "mars" person and drones plan on the PMF held to it ---------------------
TWO_LEFT = np.array(
    [[0.01, 0.05, 0.01, 0.13, 0.03], [0.03, 0.03, 0.01, 0.2, 0.16], [0.14, 0.01, 0.07, 0.17, 0.01]]
)
PAPER_TWO_LEFT = np.array(
    [[0.06, 0.01, 0.01, 0.02, 0.06], [0.08, 0.28, 0.04, 0.01, 0.25], [0.01, 0.01, 0.33, 0.21, 0.04]]
)


def _turn(pmf: np.ndarray, config: PlannerConfig, *, known: bool, goals_left: float = 2.0):
    plan = _arrays(pmf, person=(0, 0), drones={1: (2, 3)}, config=config, goals_left=goals_left, known=known)
    return plan.guidance.actions, plan.guidance.path, plan.robot_legs


def test_with_a_known_count_the_mars_planner_plans_on_the_pmf_held_to_it() -> None:
    cfg = PlannerConfig()
    held = _turn(condition_on_count(TWO_LEFT, 2), cfg, known=False)
    free = _turn(TWO_LEFT, cfg, known=False)
    assert held[0] != free[0] and held[2] != free[2]  # both the route and the leg depend on it
    assert _turn(TWO_LEFT, cfg, known=True) == held
    assert _turn(TWO_LEFT, cfg, known=True, goals_left=2.0000001) == held  # rounding of a float count
    assert _turn(TWO_LEFT, cfg, known=True, goals_left=2.000001) == free  # not a whole number: not held
    assert _turn(TWO_LEFT, cfg, known=True, goals_left=1.5) == free
    assert _turn(TWO_LEFT, cfg.with_(count_conditioning=False), known=True) == free
    # resolved cells count as empty before holding the rest to the count
    resolved = np.zeros(TWO_LEFT.shape, bool)
    resolved[2, 0] = True
    plan = plan_arrays(
        TWO_LEFT,
        resolved,
        person=(0, 0),
        drones={1: (2, 3)},
        goals_left=2.0,
        fp_rate=0.1,
        fn_rate=0.05,
        memory=None,
        config=cfg,
        targets_known=True,
    )
    cleared = TWO_LEFT.copy()
    cleared[2, 0] = 0.0
    actions, _, legs = _turn(condition_on_count(cleared, 2), cfg, known=False)
    assert (plan.guidance.actions, plan.robot_legs) == (actions, legs)
    # the explanation quotes the belief's own probabilities, not the held ones
    line = _arrays(TWO_LEFT, person=(0, 0), drones={}, config=cfg, known=True).guidance.explanation[0]
    assert line == "Go to (0, 1) (1 step) and act there: p = 0.05."
    assert f"{condition_on_count(TWO_LEFT, 2)[0, 1]:.2f}" != "0.05"


def test_the_paper_planner_never_holds_the_pmf_to_the_count() -> None:
    paper = PlannerConfig(variant="mars-paper")
    assert (
        _turn(condition_on_count(PAPER_TWO_LEFT, 2), paper, known=False)[0]
        != _turn(PAPER_TWO_LEFT, paper, known=False)[0]
    )
    assert _turn(PAPER_TWO_LEFT, paper, known=True) == _turn(PAPER_TWO_LEFT, paper, known=False)


def test_on_a_large_grid_windows_keep_the_walls() -> None:
    walls = np.zeros(FIELD.shape, bool)
    walls[2:5, 5] = True  # a wall east of the drone and the person, inside their windows
    walls[3, 3] = True
    cfg = WINDOWED.with_(drone_planner="mars")
    plan = plan_arrays(
        FIELD,
        np.zeros(FIELD.shape, bool),
        person=(3, 4),
        drones={1: (3, 4)},
        goals_left=2.0,
        fp_rate=0.1,
        fn_rate=0.05,
        memory=None,
        config=cfg,
        walls=walls,
    )
    r0, r1, c0, c1 = 1, 6, 2, 7
    sub = FIELD[r0:r1, c0:c1].copy()
    alone = plan_arrays(
        sub,
        np.zeros(sub.shape, bool),
        person=(2, 2),
        drones={1: (2, 2)},
        goals_left=2.0,
        fp_rate=0.1,
        fn_rate=0.05,
        memory=None,
        config=WHOLE,
        walls=walls[r0:r1, c0:c1].copy(),
    )
    assert plan.robot_legs[1] == _shifted(alone.robot_legs[1], r0, c0)
    assert plan.guidance.path == _shifted(alone.guidance.path, r0, c0)
    assert not any(walls[c] for c in plan.robot_legs[1]) and not any(walls[c] for c in plan.guidance.path)
    free = _arrays(FIELD, person=(3, 4), drones={1: (3, 4)}, config=cfg)
    assert free.robot_legs[1] != plan.robot_legs[1]  # the wall was in the way


# -- plan_step hands the mission's walls and count to the planner -------------------------------------------
def _walled_state() -> MissionState:
    """Column 2 blocked in rows 0-3 (a no-go zone), the person's cell and its neighbours read empty, and two
    present readings behind the wall at (0, 3)."""
    spec = AreaSpec.parse(
        {"type": "Polygon", "coordinates": [[[8.0, 47.0], [8.1, 47.0], [8.1, 47.1], [8.0, 47.0]]]}
    )
    inside, blocked = np.ones(STUDY_GRID.shape, bool), np.zeros(STUDY_GRID.shape, bool)
    blocked[0:4, 2] = True
    area = SearchArea(spec, STUDY_GRID, inside, blocked)
    scenario = Scenario(
        grid=STUDY_GRID, targets=((2, 4), (3, 1), (0, 7), (4, 4)), drone_starts=((0, 1),), area=area
    )
    state = initial_state(MissionCreated(0.0, MissionConfig.for_scenario("w", scenario)))
    state = apply(state, PersonActed(t_s=0.5, row=0, col=0, outcome="empty"))
    for r, c, present in ((0, 1, False), (1, 0, False), (1, 1, False), (0, 3, True), (0, 3, True)):
        state = apply(state, Reading(t_s=0.6, row=r, col=c, present=present, source="sim", system_id=1))
    return state


def _from_state(state: MissionState, config: PlannerConfig, **changes: object):
    kw: dict[str, object] = {
        "person": state.person, "drones": dict(state.drones), "goals_left": state.goals_left,
        "fp_rate": state.sensor.fp_rate, "fn_rate": state.sensor.fn_rate, "memory": None, "config": config,
        "targets_known": state.config.targets_known, "walls": state.config.walls,
    }  # fmt: skip
    kw.update(changes)
    return plan_arrays(state.belief.pmf(), state.belief.resolved, **kw)  # type: ignore[arg-type]


def test_plan_step_plans_around_the_areas_walls() -> None:
    state = _walled_state()
    assert state.config.targets_known and state.config.area is not None
    plan = plan_step(state, None, PlannerConfig())
    expect = _from_state(state, PlannerConfig())
    assert (plan.robot_legs, plan.guidance.path) == (expect.robot_legs, expect.guidance.path)
    assert plan.guidance.path == ((0, 0), (1, 0), (2, 0))  # around the wall, not through (0, 2)
    assert _from_state(state, PlannerConfig(), walls=None).guidance.path == ((0, 0), (0, 1), (0, 2), (0, 3))


def test_plan_step_tells_the_planner_whether_the_count_is_known() -> None:
    state = _walled_state()
    cfg = PlannerConfig(variant="hindsight", samples=32)
    plan = plan_step(state, None, cfg)
    known = _from_state(state, cfg)
    unknown = _from_state(state, cfg, targets_known=False)
    assert known.guidance.explanation != unknown.guidance.explanation
    assert plan.guidance.explanation == known.guidance.explanation
    assert (
        plan_step(state, None, PlannerConfig()).guidance.path
        == _from_state(state, PlannerConfig()).guidance.path
    )


# -- the "mars" drones' MDP ----------------------------------------------------------------------------------
def test_the_drones_mdp_knows_the_walls_so_the_leg_heads_for_the_way_round() -> None:
    pmf = np.full((3, 9), 0.02)
    pmf[:, 4:] = 0.5  # everything worth reading is east, behind a wall in rows 0-1 of column 2
    walls = np.zeros((3, 9), bool)
    walls[0:2, 2] = True
    for cfg in (PlannerConfig(), WINDOWED.with_(local_radius=4)):
        plan = plan_arrays(pmf, np.zeros((3, 9), bool), person=None, drones={1: (0, 0)}, goals_left=2.0,
                           fp_rate=0.1, fn_rate=0.05, memory=None, config=cfg, walls=walls)  # fmt: skip
        # down to row 2 and east; a planner blind to the wall would wait at (0, 1) for a way through
        assert plan.robot_legs[1] == ((1, 0), (2, 0), (2, 1))


def test_in_the_endgame_the_drones_read_far_from_the_person() -> None:
    pmf = np.full((1, 9), 0.3)
    pmf[0, :4] = 0.5  # worth more near the person
    cfg = PlannerConfig(
        drone_planner="mars", endgame_goals=1, endgame_far_weight=40.0, near_person_weight=0.0
    )
    drones = {1: (0, 4)}
    for kind in ("mars", "lookahead"):
        c = cfg.with_(drone_planner=kind)
        end = _arrays(pmf, person=(0, 0), drones=drones, config=c, goals_left=1.0).robot_legs[1]
        before = _arrays(pmf, person=(0, 0), drones=drones, config=c, goals_left=2.0).robot_legs[1]
        assert before != end, kind
    # the "mars" drone turns from the cells near the person at (0, 0) to the far ones
    assert _arrays(pmf, person=(0, 0), drones=drones, config=cfg, goals_left=1.0).robot_legs[1] == (
        (0, 5), (0, 6), (0, 7))  # fmt: skip
    assert _arrays(pmf, person=(0, 0), drones=drones, config=cfg, goals_left=2.0).robot_legs[1] == (
        (0, 3), (0, 2), (0, 1))  # fmt: skip


@pytest.mark.parametrize("solver", ["policy", "value"])
def test_the_drones_mdp_is_solved_as_configured(solver: str) -> None:
    pmf = np.random.default_rng(8).uniform(0.05, 0.6, size=(4, 6))
    for dtype in ("float32", "float64"):
        cfg = PlannerConfig(solver=solver, dtype=dtype, tol=1e-2, policy_stop=2 if solver == "value" else 0)
        plan = _arrays(pmf, person=(0, 0), drones={1: (3, 5), 2: (0, 5)}, config=cfg)
        sol = plan.memory.solutions["robot"]
        assert isinstance(sol, Solution) and sol.values.dtype == np.dtype(dtype)
        route = plan.memory.route
        assert isinstance(route, Route)
        value = mars_value(pmf, (0, 0), route, 0.1, 0.05, cfg, 2.0)
        direct = solve(cell_reward_mdp(value, gamma=cfg.leg_gamma, dtype=dtype), solver=solver, tol=1e-2,
                       policy_stop=cfg.policy_stop)  # fmt: skip
        np.testing.assert_array_equal(sol.values, direct.values)  # the first drone's, as the warm start
        assert sol.iterations == direct.iterations
        windowed = _arrays(pmf, person=(0, 0), drones={1: (3, 5)}, config=WINDOWED.with_(
            solver=solver, dtype=dtype, tol=1e-2, policy_stop=cfg.policy_stop))  # fmt: skip
        local = windowed.memory.solutions["robot1"]
        assert local.values is not None and np.asarray(local.values).dtype == np.dtype(dtype)
        wroute = windowed.memory.route
        assert isinstance(wroute, Route)
        wcfg = WINDOWED.with_(solver=solver, dtype=dtype, tol=1e-2, policy_stop=cfg.policy_stop)
        sub = mars_value(pmf, (0, 0), wroute, 0.1, 0.05, wcfg, 2.0)[1:4, 3:6]  # radius 2 around (3, 5)
        direct = solve(cell_reward_mdp(sub, gamma=cfg.leg_gamma, dtype=dtype), solver=solver, tol=1e-2,
                       policy_stop=cfg.policy_stop)  # fmt: skip
        np.testing.assert_array_equal(local.values, direct.values)
        assert local.origin == (1, 3) and local.policy.shape == (3, 3)


# -- the person's route: hysteresis on a window, a resolved goal, an exact tie --------------------------------
def _person(pmf: np.ndarray, person: Cell, config: PlannerConfig, memory: GuidanceMemory | None = None,
            resolved: np.ndarray | None = None):  # fmt: skip
    return plan_arrays(pmf, np.zeros(pmf.shape, bool) if resolved is None else resolved, person=person, drones={},
                       goals_left=1.0, fp_rate=0.1, fn_rate=0.05, memory=memory, config=config).guidance  # fmt: skip


def _turn_with_memory(pmf: np.ndarray, person: Cell, config: PlannerConfig):
    return plan_arrays(pmf, np.zeros(pmf.shape, bool), person=person, drones={}, goals_left=1.0, fp_rate=0.1,
                       fn_rate=0.05, memory=None, config=config)  # fmt: skip


def test_on_a_window_the_route_is_kept_on_a_near_tie_and_switched_on_a_clear_gain() -> None:
    # a window of radius 3 around (4, 4) on a 9x9 grid: rows and columns 1..7
    cfg = PlannerConfig(drone_planner="none", local_radius=3, local_above_cells=10, hysteresis_margin=0.5,
                        human_stages=1)  # fmt: skip
    pmf = np.full((9, 9), 0.001)
    pmf[4, 1] = pmf[4, 7] = 0.9
    first = _turn_with_memory(pmf, (4, 4), cfg)
    assert first.guidance.act_cell == (4, 7)
    assert first.guidance.explanation == (
        "Go to (4, 7) (3 steps) and act there: p = 0.90.", "Unscanned or uncertain on the way: (4, 7).")  # fmt: skip
    nudged = pmf.copy()
    nudged[4, 1] = 0.91
    kept = _person(nudged, (4, 4), cfg, first.memory)
    assert kept.act_cell == (4, 7) and not kept.changed
    assert kept.explanation[1] == "Route kept: the alternative was not better by the margin."
    dropped = pmf.copy()
    dropped[4, 7] = 0.2
    moved = _person(dropped, (4, 4), cfg, first.memory)
    assert moved.act_cell == (4, 1) and moved.changed
    assert moved.explanation[1] == "Changed from (4, 7) (now p = 0.20)."
    # its goal resolved: the old route is gone, the explanation names no old goal
    resolved = np.zeros((9, 9), bool)
    resolved[4, 7] = True
    cleared = pmf.copy()
    cleared[4, 7] = 0.0
    gone = _person(cleared, (4, 4), cfg, first.memory, resolved)
    assert gone.act_cell == (4, 1) and gone.changed
    assert gone.explanation == ("Go to (4, 1) (3 steps) and act there: p = 0.90.",
                                "(4, 7) 0.90 -> 0.00: belief update.",
                                "Unscanned or uncertain on the way: (4, 1).")  # fmt: skip


def test_the_same_route_again_is_neither_changed_nor_kept() -> None:
    cfg = PlannerConfig(drone_planner="none")
    pmf = np.full((3, 5), 0.001)
    pmf[2, 4] = 0.9
    first = _turn_with_memory(pmf, (0, 0), cfg)
    again = _person(pmf, (0, 0), cfg, first.memory)
    assert again.actions == first.guidance.actions and not again.changed
    assert not any(
        line.startswith("Route kept") for line in (*first.guidance.explanation, *again.explanation)
    )


@pytest.mark.parametrize("config", [PlannerConfig(variant="mars-paper", drone_planner="none"),
                                    PlannerConfig(drone_planner="none", hysteresis_margin=0.0)])  # fmt: skip
def test_on_an_exact_tie_the_old_route_is_kept(config: PlannerConfig) -> None:
    pmf = np.full((3, 3), 0.01)
    pmf[2, 2] = 0.9
    fresh = _person(pmf, (0, 0), config)
    assert fresh.actions == ("S", "S", "E", "E", "act")
    # the other way round the square: the same value to the last bit
    old = Route(
        start=(0, 0), actions=("E", "E", "S", "S", "act"), path=((0, 0), (0, 1), (0, 2), (1, 2), (2, 2))
    )
    kept = _person(pmf, (0, 0), config, GuidanceMemory(route=old, pmf=pmf, person=(0, 0)))
    assert kept.actions == old.actions and not kept.changed and kept.path == old.path


def test_a_large_grid_of_exactly_the_window_threshold_is_planned_whole() -> None:
    pmf = np.full((3, 12), 0.02)
    pmf[1, 11] = 0.95
    cfg = PlannerConfig(drone_planner="none", local_radius=3, local_above_cells=36)
    assert _person(pmf, (1, 3), cfg).act_cell == (1, 11)
    assert _person(pmf, (1, 3), cfg.with_(local_above_cells=35)).act_cell != (1, 11)


# -- switchbacks and the changes explained -------------------------------------------------------------------
def _row_plan(pmf: np.ndarray, person: Cell, memory: GuidanceMemory | None):
    return plan_arrays(pmf, np.zeros(pmf.shape, bool), person=person, drones={}, goals_left=1.0, fp_rate=0.1,
                       fn_rate=0.05, memory=memory, config=PlannerConfig(hysteresis_margin=0.0))  # fmt: skip


def test_each_turn_back_of_a_changed_route_is_counted_once_more() -> None:
    east = np.full((1, 9), 0.001)
    east[0, 8] = 0.9
    a = _row_plan(east, (0, 4), None)
    assert a.guidance.actions[0] == "E" and a.guidance.switchbacks == 0
    b = _row_plan(east, (0, 5), a.memory)  # followed it east
    assert b.memory.last_move == "E" and b.guidance.switchbacks == 0
    west = np.full((1, 9), 0.001)
    west[0, 4] = 0.95  # right behind: the new route is W, act (its second action is not W)
    c = _row_plan(west, (0, 5), b.memory)
    assert c.guidance.actions == ("W", "act") and c.guidance.changed and c.guidance.switchbacks == 1
    d = _row_plan(east, (0, 5), dataclasses.replace(c.memory, last_move="W"))  # and back east again
    assert d.guidance.actions[0] == "E" and d.guidance.switchbacks == 2 and d.memory.switchbacks == 2


def test_a_route_without_a_previous_one_is_no_switchback() -> None:
    west = np.full((1, 9), 0.001)
    west[0, 1] = 0.95
    # the person moved east since the last plan, which had no route: nothing was turned back
    plan = _row_plan(west, (0, 5), GuidanceMemory(person=(0, 4)))
    assert plan.memory.last_move == "E" and plan.guidance.actions[0] == "W"
    assert plan.guidance.switchbacks == 0 and plan.memory.switchbacks == 0
    nobody = _arrays(
        west, person=None, drones={}, config=PlannerConfig(), memory=GuidanceMemory(switchbacks=3)
    )
    assert nobody.memory.switchbacks == 0 and nobody.guidance.switchbacks == 0


def test_the_explained_changes_are_capped_at_the_configured_number() -> None:
    before = np.full((3, 4), 0.2)
    after = before.copy()
    after[0, :] = [0.9, 0.8, 0.7, 0.6]
    after[1, :] = [0.01, 0.02, 0.03, 0.04]
    first = _arrays(before, person=(2, 0), drones={}, config=PlannerConfig(drone_planner="none"))
    for limit in (5, 3):
        cfg = PlannerConfig(drone_planner="none", max_explained_changes=limit)
        plan = _arrays(after, person=(2, 0), drones={}, config=cfg, memory=first.memory)
        assert len(plan.guidance.changes) == limit


# -- the baselines and the other drone planners, continued -------------------------------------------------
def test_a_single_lawnmower_drone_goes_on_with_its_sweep_turn_after_turn() -> None:
    pmf = np.full((4, 3), 0.2)
    cfg = PlannerConfig(drone_planner="lawnmower")
    # the sweep from (0, 0): (0, 1) (0, 2) (1, 2) (1, 1) (1, 0) (2, 0) (2, 1) (2, 2) (3, 2) (3, 1) (3, 0)
    expect = [((0, 1), (0, 2), (1, 2)), ((1, 1), (1, 0), (2, 0)), ((2, 1), (2, 2), (3, 2)),
              ((3, 1), (3, 0), (3, 1))]  # fmt: skip
    here, memory = (0, 0), None
    for leg in expect:  # the last one: the sweep ends at (3, 0), a new one starts there
        plan = _arrays(pmf, person=None, drones={1: here}, config=cfg, memory=memory)
        assert plan.robot_legs[1] == leg
        here, memory = leg[-1], plan.memory
    # a restart from (1, 1) instead would have walked to the corner (0, 0) first
    assert _arrays(pmf, person=None, drones={1: (1, 1)}, config=cfg).robot_legs[1] == ((0, 1), (0, 0), (0, 1))


def test_a_lawnmower_sweep_that_starts_over_inside_a_leg_still_flies_around_walls() -> None:
    # 3 x 3 with the centre walled: a sweep is the 8 cells around it, so most turns' legs end one sweep and
    # start the next; no leg of ten turns enters the wall, and every step is to a neighbouring cell
    pmf = np.full((3, 3), 0.2)
    walls = np.zeros((3, 3), bool)
    walls[1, 1] = True
    cfg = PlannerConfig(drone_planner="lawnmower")
    here, memory, flown = (0, 0), None, [(0, 0)]
    for _ in range(10):
        plan = plan_arrays(pmf, np.zeros((3, 3), bool), person=None, drones={1: here}, goals_left=2.0, fp_rate=0.1,
                           fn_rate=0.05, memory=memory, config=cfg, walls=walls)  # fmt: skip
        leg = plan.robot_legs[1]
        assert len(leg) == 3
        flown += leg
        here, memory = leg[-1], plan.memory
    assert not any(walls[c] for c in flown)
    assert all(abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1 for a, b in pairwise(flown))


def test_lawnmower_drones_on_one_cell_bands_have_nowhere_to_go() -> None:
    plan = _arrays(np.full((2, 1), 0.2), person=None, drones={1: (0, 0), 2: (1, 0)},
                   config=PlannerConfig(drone_planner="lawnmower"))  # fmt: skip
    assert plan.robot_legs == {1: (), 2: ()}


@pytest.mark.parametrize("planner", ["greedy", "lookahead", "mars-paper", "lawnmower", "random"])
def test_every_drone_planner_flies_around_walls(planner: str) -> None:
    pmf = np.full((3, 5), 0.02)
    pmf[0, 2:] = 0.5  # worth reading, behind the wall at (0, 1) and (1, 1)
    walls = np.zeros((3, 5), bool)
    walls[0, 1] = walls[1, 1] = True
    cfg = PlannerConfig(drone_planner=planner)
    plan = plan_arrays(pmf, np.zeros((3, 5), bool), person=None, drones={1: (0, 0)}, goals_left=2.0, fp_rate=0.1,
                       fn_rate=0.05, memory=None, config=cfg, walls=walls)  # fmt: skip
    leg = plan.robot_legs[1]
    assert len(leg) == 3 and not any(walls[c] for c in leg), leg
    assert leg[:2] == ((1, 0), (2, 0))  # the only way out
    if planner == "greedy":
        assert leg == greedy_leg(pmf, (0, 0), 3, walls=walls)


def test_the_lookahead_drones_use_the_tail_weight_and_the_persons_route() -> None:
    pmf = np.zeros((1, 15))
    pmf[0, 0] = 0.5  # ten cells west of the drone: beyond its legs' window, seen only through the tail
    cfg = PlannerConfig(drone_planner="lookahead")
    assert _arrays(pmf, person=None, drones={1: (0, 10)}, config=cfg).robot_legs[1] == (
        (0, 9),
        (0, 8),
        (0, 7),
    )
    flat = _arrays(pmf, person=None, drones={1: (0, 10)}, config=cfg.with_(lookahead_tail=0.0))
    assert flat.robot_legs[1] == ((0, 11), (0, 12), (0, 13))
    # the route's cells weigh more: with a heavy route weight the drone reads where the person will walk
    field = np.full((3, 6), 0.3)
    field[0, 0] = field[0, 1] = field[1, 0] = 0.01
    field[2, 2] = 0.9
    heavy = PlannerConfig(drone_planner="lookahead", route_weight=50.0, near_person_weight=0.0)
    plan = _arrays(field, person=(0, 0), drones={1: (2, 5)}, config=heavy)
    route = plan.memory.route
    assert isinstance(route, Route) and len(route.path) > 1
    value = mars_value(field, (0, 0), route, 0.1, 0.05, heavy, 2.0)
    assert plan.robot_legs == lookahead_legs(value, {1: (2, 5)}, 3, heavy.lookahead_gamma)
    assert plan.robot_legs != lookahead_legs(mars_value(field, (0, 0), None, 0.1, 0.05, heavy, 2.0), {1: (2, 5)}, 3,
                                             heavy.lookahead_gamma)  # fmt: skip


def test_the_paper_drones_are_solved_as_configured_and_keep_away_from_the_person() -> None:
    pmf = np.random.default_rng(3).uniform(0.05, 0.6, size=(4, 6))
    cfg = PlannerConfig(variant="mars-paper", robot_beta=-2.0, solver="value", dtype="float64", tol=1e-2)
    drones = {1: (1, 2), 2: (3, 5)}
    plan = _arrays(pmf, person=(1, 3), drones=drones, config=cfg)
    kw = {"alpha": cfg.robot_alpha, "beta": -2.0, "gamma": cfg.gamma, "steps": 3, "dtype": "float64",
          "solver": "value", "tol": 1e-2}  # fmt: skip
    legs, sols = paper_legs(pmf, drones, (1, 3), **kw)  # type: ignore[arg-type]
    assert plan.robot_legs == legs
    for sid in drones:
        got = plan.memory.solutions[f"robot{sid}"]
        assert isinstance(got, Solution)
        np.testing.assert_array_equal(got.values, sols[sid].values)
        assert got.values.dtype == np.float64 and got.iterations == sols[sid].iterations
    assert paper_legs(pmf, drones, None, **kw)[0] != legs  # type: ignore[arg-type]  # the person counts
    walls = np.zeros((4, 6), bool)
    walls[0:3, 3] = True
    walled = plan_arrays(pmf, np.zeros((4, 6), bool), person=(1, 4), drones=drones, goals_left=2.0, fp_rate=0.1,
                         fn_rate=0.05, memory=None, config=cfg, walls=walls)  # fmt: skip
    assert walled.robot_legs == paper_legs(pmf, drones, (1, 4), walls=walls, **kw)[0]  # type: ignore[arg-type]
    assert not any(walls[c] for leg in walled.robot_legs.values() for c in leg)


def test_a_float32_or_integer_pmf_plans_as_float64() -> None:
    pmf = np.full((3, 4), 0.25)
    pmf[2, 3] = 0.75
    ref = _arrays(pmf, person=(0, 0), drones={1: (2, 0)}, config=PlannerConfig())
    low = _arrays(pmf.astype(np.float32), person=(0, 0), drones={1: (2, 0)}, config=PlannerConfig())
    assert (low.robot_legs, low.guidance.explanation) == (ref.robot_legs, ref.guidance.explanation)
    assert low.memory.pmf is not None and low.memory.pmf.dtype == np.float64
    ints = _arrays(np.zeros((3, 4), dtype=np.int64), person=(0, 0), drones={}, config=PlannerConfig())
    assert ints.memory.pmf is not None and ints.memory.pmf.dtype == np.float64


def test_a_count_of_zero_left_known_to_within_a_millionth() -> None:
    pmf = np.random.default_rng(5).uniform(0.02, 0.3, size=(5, 9))
    cfg = PlannerConfig(variant="hindsight", samples=32)
    none = _arrays(pmf, person=(2, 2), drones={}, config=cfg, goals_left=1e-7, known=True).guidance
    assert none.explanation[0] == "Nothing left to do: no target in the likely layouts."
    edge = _arrays(pmf, person=(2, 2), drones={}, config=cfg, goals_left=1e-6, known=True).guidance
    assert edge.explanation[0] != none.explanation[0]  # not a whole number: the count is drawn


def test_changes_are_explained_when_the_route_changed_and_not_when_it_stayed() -> None:
    cfg = PlannerConfig(drone_planner="none", hysteresis_margin=0.0)
    pmf = np.full((1, 9), 0.01)
    pmf[0, 8] = 0.6
    first = _turn_with_memory(pmf, (0, 4), cfg)
    assert first.guidance.actions[0] == "E"
    small = pmf.copy()
    small[0, 0] = 0.2  # a change above the threshold, far behind: the route stays, no alert
    same = _person(small, (0, 4), cfg, first.memory)
    assert not same.changed and not same.alerts and same.changes
    assert not any("belief update" in line for line in same.explanation)
    turned = pmf.copy()
    turned[0, 3] = 0.55  # right behind: the route turns, no alert (below the likely-target 0.8)
    moved = _person(turned, (0, 4), cfg, first.memory)
    assert moved.changed and not moved.alerts
    assert "(0, 3) 0.01 -> 0.55: belief update." in moved.explanation


@pytest.mark.parametrize("config", [PlannerConfig(), WINDOWED], ids=["whole", "windowed"])
def test_a_cell_read_by_one_drone_is_worth_nothing_to_the_next(config: PlannerConfig) -> None:
    # every cell worth well under one bit: a read cell must count as 0, not as something worth having
    pmf = np.full((5, 5), 0.05)
    plan = _arrays(pmf, person=None, drones={1: (2, 2), 2: (2, 2)}, config=config)
    assert len(plan.robot_legs[1]) == len(plan.robot_legs[2]) == 3
    assert not set(plan.robot_legs[1]) & set(plan.robot_legs[2])


def test_the_paper_drones_solve_in_float32_unless_told() -> None:
    pmf = np.random.default_rng(3).uniform(0.05, 0.6, size=(3, 4))
    for dtype in ("float32", "float64"):
        plan = _arrays(
            pmf, person=(0, 0), drones={1: (2, 3)}, config=PlannerConfig(variant="mars-paper", dtype=dtype)
        )
        sol = plan.memory.solutions["robot1"]
        assert isinstance(sol, Solution) and sol.values.dtype == np.dtype(dtype)
