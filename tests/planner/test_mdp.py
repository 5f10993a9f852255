"""Solvers against hand-solved MDPs and against each other."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.mdp import GridMDP, evaluate_policy, move_table, policy_iteration, value_iteration
from planner.robot import cell_reward_mdp


def test_move_table_forbids_leaving_the_grid() -> None:
    nxt, ok = move_table((2, 3))
    # cell 0 = (0, 0): N and W leave the grid; S reaches (1, 0) = 3, E reaches (0, 1) = 1
    assert ok[:, 0].tolist() == [False, True, True, False]
    assert nxt[1, 0] == 3 and nxt[2, 0] == 1


@pytest.mark.parametrize("solver", ["policy", "value"])
def test_hand_solved_corridor(solver: str) -> None:
    # 1x3 corridor, entering cell 2 pays 1, gamma 0.5: the best policy shuttles 1 <-> 2.
    # V1 = 1 + g V2, V2 = g V1  =>  V1 = 1 / (1 - g^2) = 4/3, V2 = 2/3, V0 = g V1 = 2/3.
    mdp = cell_reward_mdp(np.array([[0.0, 0.0, 1.0]]), gamma=0.5, dtype="float64")
    sol = policy_iteration(mdp) if solver == "policy" else value_iteration(mdp, tol=1e-12)
    assert sol.values == pytest.approx([2 / 3, 4 / 3, 2 / 3], abs=1e-9)
    assert sol.policy.tolist() == [2, 2, 3]  # E, E, W


def test_terminal_action_ends_the_episode() -> None:
    # one state, two actions: "stay" pays 1 forever (1 / (1 - g) = 2), "stop" pays 1.5 once.
    mdp = GridMDP(next_state=np.zeros((2, 1), dtype=np.int64), reward=np.array([[1.0], [1.5]]),
                  allowed=np.ones((2, 1), dtype=bool), terminal=(False, True), gamma=0.5)
    sol = policy_iteration(mdp)
    assert sol.values[0] == pytest.approx(2.0) and sol.policy[0] == 0
    mdp2 = GridMDP(next_state=mdp.next_state, reward=np.array([[1.0], [2.5]]), allowed=mdp.allowed,
                   terminal=(False, True), gamma=0.5)
    assert policy_iteration(mdp2).policy[0] == 1


def test_doubling_evaluation_equals_a_linear_solve() -> None:
    rng = np.random.default_rng(3)
    mdp = cell_reward_mdp(rng.random((4, 5)), gamma=0.9, dtype="float64")
    n = mdp.n_states
    policy = np.argmax(mdp.allowed * rng.random(mdp.allowed.shape), axis=0)
    p = np.zeros((n, n))
    p[np.arange(n), mdp.next_state[policy, np.arange(n)]] = 1.0
    r = mdp.reward[policy, np.arange(n)]
    exact = np.linalg.solve(np.eye(n) - 0.9 * p, r)
    assert evaluate_policy(mdp, policy, tol=1e-10) == pytest.approx(exact, abs=1e-8)


@settings(max_examples=25, deadline=None)
@given(rows=st.integers(1, 6), cols=st.integers(2, 7), gamma=st.floats(0.0, 0.95), seed=st.integers(0, 10_000))
def test_policy_iteration_equals_value_iteration(rows: int, cols: int, gamma: float, seed: int) -> None:
    rng = np.random.default_rng(seed)
    mdp = cell_reward_mdp(rng.random((rows, cols)) * 3 - 1, gamma=gamma, dtype="float64")
    pi = policy_iteration(mdp, tol=1e-10)
    vi = value_iteration(mdp, tol=1e-11)
    assert pi.values == pytest.approx(vi.values, abs=1e-6)
    # the policy iteration policy is greedy on its own values (optimality)
    q = pi.q_values(mdp)
    assert np.all(q[pi.policy, np.arange(mdp.n_states)] >= q.max(axis=0) - 1e-8)


def test_warm_start_from_the_solution_takes_one_iteration() -> None:
    rng = np.random.default_rng(0)
    mdp = cell_reward_mdp(rng.random((6, 6)), gamma=0.95)
    cold = policy_iteration(mdp)
    warm = policy_iteration(mdp, policy=cold.policy)
    assert cold.iterations > 1 and warm.iterations == 1
    assert np.array_equal(warm.policy, cold.policy)


def test_float32_and_float64_agree() -> None:
    rng = np.random.default_rng(1)
    pmf = rng.random((8, 8))
    a = policy_iteration(cell_reward_mdp(pmf, gamma=0.9, dtype="float32"))
    b = policy_iteration(cell_reward_mdp(pmf, gamma=0.9, dtype="float64"))
    assert a.values == pytest.approx(b.values, rel=1e-4)


def test_value_iteration_stopped_on_a_stable_policy_finds_the_optimal_policy() -> None:
    rng = np.random.default_rng(7)
    mdp = cell_reward_mdp(rng.random((12, 12)), gamma=0.9, dtype="float64")
    exact = policy_iteration(mdp, tol=1e-10)
    quick = value_iteration(mdp, tol=1e-12, policy_stop=3)
    full = value_iteration(mdp, tol=1e-12)
    assert quick.sweeps < full.sweeps
    q = exact.q_values(mdp)
    # the early-stopped policy is greedy-optimal on the exact values
    assert np.all(q[quick.policy, np.arange(mdp.n_states)] >= q.max(axis=0) - 1e-6)
