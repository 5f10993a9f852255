"""Eqs. 1, 3 and 5 on hand-computed cells; the rollout; joint versus decentralized robot plans."""

from __future__ import annotations

import numpy as np
import pytest

from planner.config import PlannerConfig
from planner.human import ACT_INDEX, human_mdp, human_rewards, rollout_route, solve_human
from planner.robot import (
    best_leg,
    information_gain,
    joint_legs,
    joint_value_of,
    paper_cell_reward,
    paper_legs,
)

PAPER = PlannerConfig(variant="mars-paper", human_alpha=0.1, human_beta=10.0, dtype="float64")


def test_eq1_on_hand_computed_cells() -> None:
    pmf = np.array([[0.2, 0.5, 0.9]])
    reward = paper_cell_reward(pmf, [(0, 0), (0, 2)], alpha=2.0, beta=0.1)
    # cell (0, 1): 2 * (0.5 - |0.5 - 0.5|) + 0.1 * (1 + 1) - 1 = 1.0 + 0.2 - 1
    assert reward[0, 1] == pytest.approx(0.2)
    # cell (0, 2): 2 * (0.5 - 0.4) + 0.1 * (2 + 0) - 1 = 0.2 + 0.2 - 1
    assert reward[0, 2] == pytest.approx(-0.6)


def test_eq3_and_eq5_on_hand_computed_cells() -> None:
    pmf = np.array([[0.3, 0.6]])
    move, act = human_rewards(pmf, config=PAPER, goals_left=2.0)
    pen = 1 - 0.1 * 2.0
    p, p2 = 0.3, 0.6
    # eq. 3, moving E from (0, 0) to (0, 1), exactly as the paper expands it
    expected_move = (1 - p) * (p2 - pen) + p * (p2 - pen - 10.0)
    assert move[2, 0] == pytest.approx(expected_move)
    # eq. 5, acting on (0, 1)
    assert act[1] == pytest.approx(p2 * (10.0 - pen) - (1 - p2) * pen)


def test_mars_separates_detonation_cost_from_act_reward() -> None:
    cfg = PlannerConfig(detonation_cost=30.0, act_reward=5.0, step_cost=1.0, explore_weight=0.0)
    move, act = human_rewards(np.array([[0.1, 0.5]]), config=cfg, goals_left=4.0)
    assert move[2, 0] == pytest.approx(-1.0 - 30.0 * 0.1)
    assert act[1] == pytest.approx(5.0 * 0.5 - 1.0)


def test_rollout_walks_to_the_likely_cell_and_stops_at_the_first_act() -> None:
    pmf = np.full((3, 5), 0.001)
    pmf[1, 3] = 0.95
    pmf[2, 4] = 0.95  # a second likely cell further on: the route must end at the first act
    cfg = PlannerConfig()
    mdp = human_mdp(pmf, np.zeros((3, 5), bool), config=cfg, goals_left=2.0)
    sol, mdp = solve_human(mdp, config=cfg)
    route = rollout_route(mdp, sol.policy, (1, 0), 5, 50)
    assert route.actions == ("E", "E", "E", "act")
    assert route.act_cell == (1, 3)
    assert route.path == ((1, 0), (1, 1), (1, 2), (1, 3))


def test_acting_on_a_resolved_cell_is_not_allowed() -> None:
    pmf = np.array([[0.0, 0.0, 0.9]])
    resolved = np.array([[True, False, False]])
    mdp = human_mdp(pmf, resolved, config=PAPER, goals_left=1.0)
    assert not mdp.allowed[ACT_INDEX, 0] and mdp.allowed[ACT_INDEX, 2]


def test_information_gain_closed_forms() -> None:
    assert information_gain(np.array([0.5]), 0.0, 0.0)[0] == pytest.approx(1.0)
    assert information_gain(np.array([0.0, 1.0]), 0.1, 0.01) == pytest.approx([0.0, 0.0])
    # a sensor no better than chance tells nothing
    assert information_gain(np.array([0.3]), 0.49, 0.51 - 1e-12)[0] == pytest.approx(0.0, abs=1e-6)


def test_best_leg_reaches_the_valuable_cell_and_counts_a_cell_once() -> None:
    value = np.zeros((3, 3))
    value[0, 2] = 1.0
    leg = best_leg(value, np.zeros((3, 3)), (0, 0), 3, 0.9)
    assert leg[:2] == ((0, 1), (0, 2))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_joint_and_decentralized_plans_agree_when_far_apart(seed: int) -> None:
    pmf = np.random.default_rng(seed).random((5, 9)) * 0.5
    drones = {1: (0, 0), 2: (4, 8)}
    kw = {"alpha": 5.0, "beta": -0.05, "gamma": 0.9}
    joint = joint_legs(pmf, drones, (2, 4), steps=3, **kw)  # type: ignore[arg-type]
    dec, _ = paper_legs(pmf, drones, (2, 4), steps=3, dtype="float64", **kw)  # type: ignore[arg-type]
    assert joint == dec
    best, achieved = joint_value_of(pmf, drones, (2, 4), dec, **kw)  # type: ignore[arg-type]
    assert achieved == pytest.approx(best, rel=1e-6)


def test_decentralized_plan_is_never_better_than_the_joint_optimum() -> None:
    pmf = np.random.default_rng(0).random((5, 9)) * 0.5
    drones = {1: (2, 3), 2: (2, 5)}  # close together: the plans may differ
    kw = {"alpha": 5.0, "beta": -0.05, "gamma": 0.9}
    dec, _ = paper_legs(pmf, drones, (0, 0), steps=3, dtype="float64", **kw)  # type: ignore[arg-type]
    best, achieved = joint_value_of(pmf, drones, (0, 0), dec, **kw)  # type: ignore[arg-type]
    assert achieved <= best + 1e-9
