"""The robots' MDP (paper eq. 1) against hand computation and brute force: the per-cell reward, the decentralized
legs drone by drone, and the exact joint MDP's rewards for every joint state and move."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from planner.mdp import MOVE_DELTAS, policy_iteration, value_iteration
from planner.robot import (
    cell_reward_mdp,
    joint_mdp,
    joint_value_of,
    paper_cell_reward,
    paper_legs,
    solve,
)

PMF = np.array([[0.1, 0.5, 0.8, 0.05], [0.3, 0.95, 0.2, 0.6]])


def eq1(pmf: np.ndarray, others: list[tuple[int, int]], alpha: float, beta: float) -> np.ndarray:
    """Eq. 1 cell by cell: alpha (0.5 - |0.5 - p|) + beta * (sum of Manhattan distances to the others) - 1."""
    rows, cols = pmf.shape
    out = np.empty((rows, cols))
    for r in range(rows):
        for c in range(cols):
            dist = sum(abs(r - orow) + abs(c - ocol) for orow, ocol in others)
            out[r, c] = alpha * (0.5 - abs(0.5 - float(pmf[r, c]))) + beta * dist - 1.0
    return out


@pytest.mark.parametrize("beta", [0.0, 1.0, -0.05, 2.5])
@pytest.mark.parametrize("others", [[], [(0, 0)], [(1, 3), (0, 1)]], ids=["alone", "one", "two"])
def test_eq1_cell_by_cell(beta: float, others: list[tuple[int, int]]) -> None:
    got = paper_cell_reward(PMF, others, alpha=5.0, beta=beta)
    assert got.shape == (2, 4) and got.dtype == np.float64
    assert np.allclose(got, eq1(PMF, others, 5.0, beta), rtol=0, atol=1e-12)


def walk(policy: np.ndarray, start: tuple[int, int], steps: int, cols: int) -> tuple[tuple[int, int], ...]:
    r, c = start
    out = []
    for _ in range(steps):
        dr, dc = MOVE_DELTAS[int(policy[r * cols + c])]
        r, c = r + dr, c + dc
        out.append((r, c))
    return tuple(out)


@pytest.mark.parametrize("solver", ["policy", "value"])
@pytest.mark.parametrize("dtype", ["float32", "float64"])
@pytest.mark.parametrize("tol", [1e-6, 0.5])
def test_each_drone_plans_in_id_order_around_the_legs_already_planned(solver: str, dtype: str, tol: float) -> None:
    # drones 7 and 2 (planned as 2, then 7) and the person: drone 2 sees drone 7 where it is now, drone 7 sees drone
    # 2 at the end of its new leg
    drones = {7: (1, 0), 2: (0, 3)}
    person = (1, 2)
    legs, sols = paper_legs(PMF, drones, person, alpha=5.0, beta=-0.4, gamma=0.9, steps=3, dtype=dtype,
                            solver=solver, tol=tol)
    assert list(sols) == [2, 7]
    planned: dict[int, tuple[tuple[int, int], ...]] = {}
    for sid in (2, 7):
        others = [(1, 0), person] if sid == 2 else [planned[2][-1], person]
        # eq. 1 itself is checked above; here the same function, to compare the solutions bit for bit
        mdp = cell_reward_mdp(paper_cell_reward(PMF, others, alpha=5.0, beta=-0.4), gamma=0.9, dtype=dtype)
        expected = solve(mdp, solver=solver, tol=tol)
        assert sols[sid].values.dtype == np.dtype(dtype)
        assert np.array_equal(sols[sid].values, expected.values)
        assert sols[sid].policy.tolist() == expected.policy.tolist()
        assert sols[sid].iterations == expected.iterations
        planned[sid] = walk(expected.policy, drones[sid], 3, 4)
        assert legs[sid] == planned[sid] and len(legs[sid]) == 3
    assert planned[2][-1] != planned[2][1]  # the leg's end, not its middle, is what drone 7 plans around


def test_paper_legs_defaults_are_policy_iteration_in_float32_to_1e_6() -> None:
    drones = {0: (0, 0)}
    legs, sols = paper_legs(PMF, drones, None, alpha=5.0, beta=-0.05, gamma=0.95, steps=2)
    mdp = cell_reward_mdp(paper_cell_reward(PMF, [], alpha=5.0, beta=-0.05), gamma=0.95, dtype="float32")
    exact = policy_iteration(mdp, tol=1e-6)
    assert sols[0].values.dtype == np.float32
    assert np.array_equal(sols[0].values, exact.values) and sols[0].iterations == exact.iterations
    assert legs[0] == walk(exact.policy, (0, 0), 2, 4)


def test_each_drone_warm_starts_from_its_own_solution_of_the_last_turn() -> None:
    drones = {0: (0, 0), 1: (1, 3)}
    for solver in ("policy", "value"):
        _, first = paper_legs(PMF, drones, (1, 1), alpha=5.0, beta=-0.05, gamma=0.95, steps=3, solver=solver)
        _, again = paper_legs(PMF, drones, (1, 1), alpha=5.0, beta=-0.05, gamma=0.95, steps=3, solver=solver,
                              warm=first)
        for sid in drones:
            assert again[sid].policy.tolist() == first[sid].policy.tolist()
            if solver == "policy":
                assert first[sid].iterations > 1 and again[sid].iterations == 1  # its own policy, confirmed at once
            else:
                assert again[sid].sweeps < first[sid].sweeps


def joint_reward_by_hand(pmf: np.ndarray, cells: list[tuple[int, int]], person: tuple[int, int] | None,
                         alpha: float, beta: float) -> float:
    """The sum over drones of eq. 1 at each drone's new cell, the others being the other drones' new cells and the
    person."""
    total = 0.0
    for i, (r, c) in enumerate(cells):
        others = [x for k, x in enumerate(cells) if k != i] + ([person] if person is not None else [])
        total += float(eq1(pmf[r:r + 1, c:c + 1], [(o[0] - r, o[1] - c) for o in others], alpha, beta)[0, 0])
    return total


@pytest.mark.parametrize("person", [None, (0, 1)])
@pytest.mark.parametrize("beta", [0.0, 1.0, -0.3])
def test_the_joint_mdp_rewards_every_joint_move_with_the_sum_of_eq1(person: tuple[int, int] | None,
                                                                      beta: float) -> None:
    pmf = np.array([[0.2, 0.7], [0.45, 0.9]])
    mdp = joint_mdp(pmf, 2, person, alpha=3.0, beta=beta, gamma=0.8)
    assert mdp.reward.shape == (16, 16) and mdp.reward.dtype == np.float64 and mdp.gamma == 0.8
    for j, (a0, a1) in enumerate(itertools.product(range(4), repeat=2)):
        for s0, s1 in itertools.product(range(4), repeat=2):
            s = s0 * 4 + s1  # drone 0 most significant
            cells = []
            inside = True
            for s_i, a in ((s0, a0), (s1, a1)):
                r, c = divmod(s_i, 2)
                nr, nc = r + MOVE_DELTAS[a][0], c + MOVE_DELTAS[a][1]
                if not (0 <= nr < 2 and 0 <= nc < 2):
                    inside, nr, nc = False, r, c
                cells.append((nr, nc))
            assert mdp.allowed[j, s] == inside
            assert mdp.next_state[j, s] == (cells[0][0] * 2 + cells[0][1]) * 4 + cells[1][0] * 2 + cells[1][1]
            assert mdp.reward[j, s] == pytest.approx(joint_reward_by_hand(pmf, cells, person, 3.0, beta), abs=1e-12)


def test_the_joint_mdp_is_built_in_the_dtype_asked_for() -> None:
    pmf = np.array([[0.2, 0.7], [0.45, 0.9]])
    f32 = joint_mdp(pmf, 2, (0, 0), alpha=3.0, beta=-0.3, gamma=0.8, dtype="float32")
    f64 = joint_mdp(pmf, 2, (0, 0), alpha=3.0, beta=-0.3, gamma=0.8)
    assert f32.reward.dtype == np.float32 and np.array_equal(f32.reward, f64.reward.astype(np.float32))


def test_the_joint_optimum_is_the_exact_value_of_the_best_joint_policy() -> None:
    pmf = np.array([[0.2, 0.7, 0.1], [0.45, 0.9, 0.3]])
    drones = {0: (0, 0), 1: (1, 2)}
    mdp = joint_mdp(pmf, 2, (1, 0), alpha=3.0, beta=-0.3, gamma=0.8)
    exact = value_iteration(mdp, tol=1e-13).values
    best, _ = joint_value_of(pmf, drones, (1, 0), {0: [(0, 1)], 1: [(1, 1)]}, alpha=3.0, beta=-0.3, gamma=0.8)
    assert best == pytest.approx(float(exact[0 * 6 + 5]), abs=1e-6)
