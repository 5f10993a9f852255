"""The grid MDP solvers against a plain-Python reference on small random games, and their documented edges."""

from __future__ import annotations

import numpy as np
import pytest

from planner.errors import ConfigError, PlanningError
from planner.mdp import (
    GridMDP,
    evaluate_policy,
    greedy_policy,
    move_table,
    policy_iteration,
    q_values,
    rollout,
    value_iteration,
)


def game(seed: int, shape: tuple[int, int] = (2, 3), gamma: float = 0.9, *, shifts: bool = True,
         walls: np.ndarray | None = None) -> GridMDP:
    """Four moves and a terminal act, random rewards: the person's MDP in miniature."""
    rng = np.random.default_rng(seed)
    n = shape[0] * shape[1]
    nxt, ok = move_table(shape, walls)
    next_state = np.vstack([nxt, np.arange(n)[None, :]])
    allowed = np.vstack([ok, np.ones((1, n), bool)])
    reward = rng.uniform(-1.0, 1.0, size=(5, n))
    return GridMDP(next_state, reward, allowed, (False, False, False, False, True), gamma,
                   grid_shape=shape if shifts else None, walls=walls)


def reference(mdp: GridMDP, sweeps: int = 4000) -> tuple[list[float], list[int]]:
    """Value iteration written out state by state, action by action (no vectorised code of the module)."""
    n, a_n = mdp.n_states, mdp.n_actions
    v = [0.0] * n
    for _ in range(sweeps):
        v = [max(float(mdp.reward[a, s]) + (0.0 if mdp.terminal[a] else mdp.gamma * v[int(mdp.next_state[a, s])])
                 for a in range(a_n) if mdp.allowed[a, s]) for s in range(n)]
    policy = []
    for s in range(n):
        q = {a: float(mdp.reward[a, s]) + (0.0 if mdp.terminal[a] else mdp.gamma * v[int(mdp.next_state[a, s])])
             for a in range(a_n) if mdp.allowed[a, s]}
        policy.append(max(q, key=lambda a: q[a]))
    return v, policy


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("shifts", [True, False], ids=["array-shifts", "gathers"])
def test_both_solvers_find_the_reference_values_and_policy(seed: int, shifts: bool) -> None:
    mdp = game(seed, shifts=shifts)
    v, pi = reference(mdp)
    exact = policy_iteration(mdp)
    assert exact.policy.tolist() == pi
    assert np.allclose(exact.values, v, atol=1e-6)
    assert exact.iterations == exact.sweeps >= 1
    approx = value_iteration(mdp, tol=1e-10)
    assert approx.policy.tolist() == pi
    assert np.allclose(approx.values, v, atol=1e-8)
    assert approx.sweeps == approx.iterations > 1


def test_q_values_are_reward_plus_discounted_successor_value_and_minus_infinity_where_not_allowed() -> None:
    for shifts in (True, False):
        mdp = game(3, shifts=shifts)
        values = np.arange(6, dtype=np.float64)
        q = q_values(mdp, values)
        for a in range(5):
            for s in range(6):
                if not mdp.allowed[a, s]:
                    assert q[a, s] == -np.inf
                elif a == 4:
                    assert q[a, s] == mdp.reward[a, s]  # the act ends the game: no continuation
                else:
                    assert q[a, s] == pytest.approx(mdp.reward[a, s] + 0.9 * values[mdp.next_state[a, s]])


def test_evaluating_a_policy_sums_its_discounted_rewards_to_the_tolerance() -> None:
    # a 1 x 3 line: from every cell walk east, and stay on the last cell
    nxt = np.array([[1, 2, 2], [0, 0, 1]])  # action 0: east (the last cell stays), action 1: west
    reward = np.array([[1.0, 2.0, 3.0], [0.0, 0.0, 0.0]])
    mdp = GridMDP(nxt, reward, np.ones((2, 3), bool), (False, False), 0.5)
    v = evaluate_policy(mdp, np.zeros(3, dtype=np.int64), tol=1e-12)
    # cell 2 loops: 3 / (1 - 0.5) = 6; cell 1: 2 + 0.5 * 6 = 5; cell 0: 1 + 0.5 * 5 = 3.5
    assert v.tolist() == pytest.approx([3.5, 5.0, 6.0], abs=1e-10)
    rough = evaluate_policy(mdp, np.zeros(3, dtype=np.int64), tol=0.1)
    assert np.all(np.abs(rough - [3.5, 5.0, 6.0]) <= 0.1) and not np.allclose(rough, [3.5, 5.0, 6.0], atol=1e-12)
    myopic = GridMDP(nxt, reward, np.ones((2, 3), bool), (False, False), 0.0)
    assert evaluate_policy(myopic, np.zeros(3, dtype=np.int64)).tolist() == [1.0, 2.0, 3.0]  # gamma 0: one reward
    terminal = GridMDP(nxt, reward, np.ones((2, 3), bool), (True, False), 0.5)
    assert evaluate_policy(terminal, np.zeros(3, dtype=np.int64)).tolist() == [1.0, 2.0, 3.0]  # acting ends it


def test_policy_iteration_replaces_a_warm_start_that_names_an_action_no_longer_allowed() -> None:
    mdp = game(1)
    cold = policy_iteration(mdp)
    warm = policy_iteration(mdp, policy=np.zeros(6, dtype=np.int64))  # "N" from the top row is off the grid
    assert warm.policy.tolist() == cold.policy.tolist()
    assert policy_iteration(mdp, policy=cold.policy).iterations == 1  # already optimal: one check
    one = policy_iteration(mdp, max_iterations=1)
    assert one.iterations == 1 and one.sweeps == 1


def test_equal_actions_keep_the_current_one_and_a_preference_breaks_exact_ties() -> None:
    # two actions with the same reward and successor everywhere: nothing to choose between
    nxt = np.array([[0, 0], [0, 0]])
    reward = np.ones((2, 2))
    mdp = GridMDP(nxt, reward, np.ones((2, 2), bool), (True, True), 0.9)
    values = np.zeros(2)
    assert greedy_policy(mdp, values, current=np.array([1, 1])).tolist() == [1, 1]
    assert greedy_policy(mdp, values).tolist() == [0, 0]
    assert greedy_policy(mdp, values, preference=np.array([1, 0])).tolist() == [1, 1]
    # policy iteration keeps its (warm-start) policy on a tie, whatever the preference: no plan flips
    assert policy_iteration(mdp, policy=np.array([1, 1]), preference=np.array([0, 1])).policy.tolist() == [1, 1]
    assert policy_iteration(mdp, preference=np.array([1, 0])).policy.tolist() == [0, 0]
    assert value_iteration(mdp, preference=np.array([1, 0])).policy.tolist() == [1, 1]
    # a better action by less than tie_tol does not replace the current one; by more, it does
    reward[0] += 1e-12
    assert greedy_policy(mdp, values, current=np.array([1, 1])).tolist() == [1, 1]
    reward[0] += 1e-6
    assert greedy_policy(mdp, values, current=np.array([1, 1])).tolist() == [0, 0]
    # a current action that is no longer allowed is replaced whatever the margin
    allowed = np.array([[True, True], [False, True]])
    barred = GridMDP(nxt, np.ones((2, 2)), allowed, (True, True), 0.9)
    assert greedy_policy(barred, values, current=np.array([1, 1])).tolist() == [0, 1]


def test_value_iteration_stops_at_its_tolerance_its_sweep_limit_or_a_settled_policy() -> None:
    mdp = game(2, gamma=0.95)
    full = value_iteration(mdp, tol=1e-10)
    loose = value_iteration(mdp, tol=1e-2)
    assert loose.sweeps < full.sweeps
    assert value_iteration(mdp, tol=1e-10, max_sweeps=7).sweeps == 7
    settled = value_iteration(mdp, tol=1e-10, policy_stop=2, check_every=2)
    assert settled.sweeps < full.sweeps and settled.sweeps % 2 == 0
    assert settled.policy.tolist() == full.policy.tolist()
    warm = value_iteration(mdp, values=full.values, tol=1e-8)
    assert warm.sweeps == 1 and warm.policy.tolist() == full.policy.tolist()


def test_rollout_follows_the_policy_to_the_first_act_or_its_step_limit() -> None:
    nxt, ok = move_table((1, 4))
    n = 4
    mdp = GridMDP(np.vstack([nxt, np.arange(n)[None]]), np.zeros((5, n)), np.vstack([ok, np.ones((1, n), bool)]),
                  (False, False, False, False, True), 0.9)
    east_then_act = np.array([2, 2, 2, 4])  # E, E, E, act at the end
    assert rollout(mdp, east_then_act, 0, max_steps=10) == ([2, 2, 2, 4], [0, 1, 2, 3])
    assert rollout(mdp, east_then_act, 1, max_steps=2) == ([2, 2], [1, 2])
    assert rollout(mdp, east_then_act, 3, max_steps=10) == ([4], [3])


def test_walls_are_never_entered_and_a_wall_or_a_walled_in_cell_keeps_its_moves() -> None:
    walls = np.array([[False, True, False], [False, False, False]])
    nxt, ok = move_table((2, 3), walls)
    assert not ok[2, 0] and not ok[0, 4]  # E from (0, 0) and N from (1, 1) would enter the wall (0, 1)
    assert ok[1, 0] and ok[2, 3]  # S from (0, 0), E from (1, 0): open
    assert ok[:, 1].tolist() == [False, True, True, True]  # the wall cell keeps its on-grid moves
    assert nxt[0, 0] == 0 and not ok[0, 0]  # off the grid: the cell itself, not allowed
    boxed = np.array([[False, True], [True, False]])
    _, ok2 = move_table((2, 2), boxed)
    assert ok2[:, 0].tolist() == [False, True, True, False]  # (0, 0) has no open neighbour: keeps S and E
    with pytest.raises(PlanningError, match="do not fit"):
        move_table((2, 3), np.zeros((3, 3), bool))
    mdp = game(4, walls=walls)
    _, pi = reference(mdp)
    assert policy_iteration(mdp).policy.tolist() == pi


def test_an_mdp_with_inconsistent_arrays_or_a_discount_out_of_range_is_refused() -> None:
    nxt, ok = move_table((2, 2))
    with pytest.raises(PlanningError, match="inconsistent"):
        GridMDP(nxt, np.zeros((4, 3)), ok, (False,) * 4, 0.9)
    with pytest.raises(PlanningError, match="inconsistent"):
        GridMDP(nxt, np.zeros((4, 4)), ok[:, :3], (False,) * 4, 0.9)
    with pytest.raises(PlanningError, match="inconsistent"):
        GridMDP(nxt, np.zeros((4, 4)), ok, (False,) * 3, 0.9)
    for gamma in (1.0, -0.1, 1.5):
        with pytest.raises(ConfigError):
            GridMDP(nxt, np.zeros((4, 4)), ok, (False,) * 4, gamma)
    assert GridMDP(nxt, np.zeros((4, 4)), ok, (False,) * 4, 0.0).n_actions == 4
    stuck = GridMDP(nxt, np.zeros((4, 4)), np.zeros((4, 4), bool), (False,) * 4, 0.5)
    with pytest.raises(PlanningError, match="no allowed action"):
        policy_iteration(stuck)


def test_the_solvers_defaults_reach_their_documented_precision() -> None:
    mdp = game(5, gamma=0.95)
    v, pi = reference(mdp, sweeps=6000)
    assert np.max(np.abs(evaluate_policy(mdp, np.asarray(pi)) - v)) <= 1e-6  # default tol 1e-6
    vi = value_iteration(mdp)  # default tol 1e-4 on the last sweep's change: within tol * gamma / (1 - gamma)
    assert np.max(np.abs(vi.values - v)) <= 1e-4 * 0.95 / 0.05 and vi.policy.tolist() == pi
    checked = value_iteration(mdp, tol=1e-12, policy_stop=1)  # the policy is looked at every 4th sweep
    assert checked.sweeps % 4 == 0 and checked.sweeps < value_iteration(mdp, tol=1e-12).sweeps


def test_a_preference_never_picks_an_action_that_is_clearly_worse() -> None:
    nxt = np.array([[0, 1], [0, 1]])
    reward = np.array([[2.0, 1.0], [1.0, 1.0]])  # action 0 better on state 0, a tie on state 1
    mdp = GridMDP(nxt, reward, np.ones((2, 2), bool), (True, True), 0.9)
    assert greedy_policy(mdp, np.zeros(2), preference=np.array([1, 0])).tolist() == [0, 1]
