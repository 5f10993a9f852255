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


# --- session 6: the survivors of the first mutation runs, pinned ---------------------------------------------------


def test_with_no_tie_tolerance_an_exactly_equal_action_still_keeps_the_current_one() -> None:
    mdp = GridMDP(np.array([[0, 0], [0, 0]]), np.ones((2, 2)), np.ones((2, 2), bool), (True, True), 0.9)
    assert greedy_policy(mdp, np.zeros(2), current=np.array([1, 1]), tie_tol=0.0).tolist() == [1, 1]


def loop(reward: float, gamma: float) -> GridMDP:
    """One cell whose only action stays there: its value is reward / (1 - gamma), one reward per step."""
    return GridMDP(np.array([[0]]), np.array([[reward]]), np.ones((1, 1), bool), (False,), gamma)


@pytest.mark.parametrize("gamma", [0.3, 0.5, 0.9, 0.99, 0.999])
@pytest.mark.parametrize("tol", [1e-1, 1e-3, 1e-6, 1e-9])
@pytest.mark.parametrize("reward", [0.001, 1.0, 50.0])
def test_policy_evaluation_sums_the_fewest_power_of_two_rewards_whose_tail_is_below_the_tolerance(
        gamma: float, tol: float, reward: float) -> None:
    # the documented horizon: H = 2^k terms (k doubling steps), the smallest with gamma^H * reward / (1 - gamma) <= tol
    horizon = 1
    while gamma**horizon * reward / (1 - gamma) > tol:
        horizon *= 2
    expected = sum(reward * gamma**t for t in range(horizon))
    got = float(evaluate_policy(loop(reward, gamma), np.zeros(1, dtype=np.int64), tol=tol)[0])
    assert got == pytest.approx(expected, rel=1e-12)
    assert abs(got - reward / (1 - gamma)) <= tol


def test_a_tolerance_finer_than_the_discount_can_reach_still_gives_the_values() -> None:
    # gamma^(2^10) = 0.5^1024 is below 1e-300: the doubling stops there, one step short of the 11 the tolerance asks
    v = evaluate_policy(loop(1e9, 0.5), np.zeros(1, dtype=np.int64), tol=1e-300)
    assert v.tolist() == pytest.approx([2e9], rel=1e-15)


def test_an_mdp_without_states_is_solved_at_once_to_no_values() -> None:
    mdp = GridMDP(np.zeros((5, 0), dtype=np.int64), np.zeros((5, 0)), np.zeros((5, 0), bool),
                  (False, False, False, False, True), 0.9)
    assert evaluate_policy(mdp, np.zeros(0, dtype=np.int64)).tolist() == []
    vi = value_iteration(mdp)
    assert (vi.values.tolist(), vi.policy.tolist(), vi.sweeps) == ([], [], 1)
    pi = policy_iteration(mdp)
    assert (pi.values.tolist(), pi.policy.tolist(), pi.iterations) == ([], [], 1)


def test_a_single_state_without_an_allowed_action_is_refused_word_for_word() -> None:
    nxt, ok = move_table((1, 2))
    ok[:, 1] = False  # the second cell may do nothing; the first may move east
    mdp = GridMDP(nxt, np.zeros((4, 2)), ok, (False,) * 4, 0.5)
    with pytest.raises(PlanningError, match=r"^a state has no allowed action$"):
        policy_iteration(mdp)


@pytest.mark.parametrize("gamma", [1.0, -0.5])
def test_a_discount_out_of_range_names_the_field_and_the_value(gamma: float) -> None:
    nxt, ok = move_table((1, 2))
    with pytest.raises(ConfigError) as err:
        GridMDP(nxt, np.zeros((4, 2)), ok, (False,) * 4, gamma)
    assert err.value.field == "gamma"
    assert str(err.value) == f"gamma: must be in [0, 1), got {gamma}"


@pytest.mark.parametrize("shape", [(3, 1), (1, 3), (4, 1)], ids=["column", "row", "long-column"])
def test_one_row_or_one_column_grids_solve_the_same_with_array_shifts(shape: tuple[int, int]) -> None:
    for seed in range(3):
        mdp = game(seed, shape=shape)
        v, pi = reference(mdp)
        assert policy_iteration(mdp).policy.tolist() == pi
        assert np.allclose(value_iteration(mdp, tol=1e-10).values, v, atol=1e-8)
        values = np.arange(shape[0] * shape[1], dtype=np.float64)
        assert np.array_equal(q_values(mdp, values), q_values(game(seed, shape=shape, shifts=False), values))


def test_a_move_off_the_grid_leads_to_the_cell_itself_on_every_edge() -> None:
    rows, cols = 3, 4
    nxt, ok = move_table((rows, cols))
    for i, (dr, dc) in enumerate(((-1, 0), (1, 0), (0, 1), (0, -1))):
        for r in range(rows):
            for c in range(cols):
                inside = 0 <= r + dr < rows and 0 <= c + dc < cols
                assert ok[i, r * cols + c] == inside
                assert nxt[i, r * cols + c] == ((r + dr) * cols + c + dc if inside else r * cols + c)


def test_walls_given_as_zeros_and_ones_mean_what_booleans_do() -> None:
    walls = np.array([[0, 1, 0], [0, 0, 0]])
    nxt, ok = move_table((2, 3), walls)
    nxt_b, ok_b = move_table((2, 3), walls.astype(bool))
    assert ok.dtype == np.bool_ and ok.tolist() == ok_b.tolist() and nxt.tolist() == nxt_b.tolist()


def test_policy_iteration_returns_an_int64_policy_whatever_integers_the_warm_start_had() -> None:
    mdp = game(1)
    best = policy_iteration(mdp).policy
    warm = policy_iteration(mdp, policy=best.astype(np.int32))
    assert warm.iterations == 1 and warm.policy.dtype == np.int64 and warm.policy.tolist() == best.tolist()


def stay_or_stop(gamma: float, *, stay_first: bool) -> GridMDP:
    """One cell: stay for 1 a step (worth 1 / (1 - gamma)) or stop for nothing; the first action is the initial one."""
    reward = np.array([[1.0], [0.0]]) if stay_first else np.array([[0.0], [1.0]])
    terminal = (False, True) if stay_first else (True, False)
    return GridMDP(np.zeros((2, 1), dtype=np.int64), reward, np.ones((2, 1), bool), terminal, gamma)


def test_policy_iteration_evaluates_every_policy_to_its_own_tolerance() -> None:
    # gamma 0.9909: the default tol 1e-6 stops the doubling at 2^11 steps, with ~8e-7 of the value still missing
    gamma = 0.9909
    exact = 1 / (1 - gamma)
    right_away = policy_iteration(stay_or_stop(gamma, stay_first=True), tol=1e-12)  # the first policy is the best
    assert right_away.iterations == 1 and right_away.values[0] == pytest.approx(exact, abs=1e-9)
    improved = policy_iteration(stay_or_stop(gamma, stay_first=False), tol=1e-12)  # stop first, then stay
    assert improved.policy.tolist() == [1] and improved.values[0] == pytest.approx(exact, abs=1e-9)
    assert abs(policy_iteration(stay_or_stop(gamma, stay_first=True)).values[0] - exact) > 1e-7  # default: coarser


def test_policy_iteration_breaks_a_tie_by_preference_when_the_current_action_must_go() -> None:
    # three final actions; the warm start's (0) is clearly worse, 1 and 2 tie: the preference picks 2
    mdp = GridMDP(np.zeros((3, 1), dtype=np.int64), np.array([[0.0], [1.0], [1.0]]), np.ones((3, 1), bool),
                  (True, True, True), 0.9)
    assert policy_iteration(mdp, policy=np.array([0]), preference=np.array([2, 1, 0])).policy.tolist() == [2]
    assert policy_iteration(mdp, policy=np.array([0])).policy.tolist() == [1]


def test_policy_iteration_keeps_a_warm_start_worse_by_less_than_its_tie_tolerance() -> None:
    mdp = GridMDP(np.zeros((2, 1), dtype=np.int64), np.array([[0.9], [1.0]]), np.ones((2, 1), bool),
                  (True, True), 0.9)
    assert policy_iteration(mdp, policy=np.array([0]), tie_tol=0.5).policy.tolist() == [0]
    assert policy_iteration(mdp, policy=np.array([0])).policy.tolist() == [1]


def corridor(n: int) -> GridMDP:
    """n cells in a line: act (0, the initial policy) for nothing, or step east (1); acting on the last cell pays 1.

    Each improvement of policy iteration turns exactly one more cell, the one west of the last turned, to "east"
    (everywhere else east and act tie at 0 and the current action stays): it needs n improvements and a last check.
    """
    nxt = np.vstack([np.arange(n), np.minimum(np.arange(n) + 1, n - 1)])
    reward = np.zeros((2, n))
    reward[0, -1] = 1.0
    allowed = np.ones((2, n), bool)
    allowed[1, -1] = False
    return GridMDP(nxt, reward, allowed, (True, False), 0.99)


def test_policy_iteration_stops_after_max_iterations_improvements_1000_by_default() -> None:
    mdp = corridor(1003)
    for cap in (1, 2, 5):
        sol = policy_iteration(mdp, max_iterations=cap)
        assert sol.iterations == sol.sweeps == cap
        assert sol.policy.tolist() == [0] * (1002 - cap) + [1] * cap + [0]
        assert np.allclose(sol.values, evaluate_policy(mdp, sol.policy))
    capped = policy_iteration(mdp)
    assert capped.iterations == 1000 and capped.policy.tolist() == [0, 0] + [1] * 1000 + [0]
    assert capped.values[2] == pytest.approx(0.99**1000) and capped.values[1] == 0.0
    done = policy_iteration(mdp, max_iterations=2000)
    assert done.iterations == 1003 and done.policy.tolist() == [1] * 1002 + [0]


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_value_iteration_without_a_sweep_returns_its_start_in_the_mdps_dtype(dtype: type) -> None:
    mdp = game(2)
    mdp = GridMDP(mdp.next_state, mdp.reward.astype(dtype), mdp.allowed, mdp.terminal, mdp.gamma,
                  grid_shape=mdp.grid_shape)
    cold = value_iteration(mdp, max_sweeps=0)
    assert (cold.sweeps, cold.iterations, cold.values.dtype, cold.values.tolist()) == (0, 0, dtype, [0.0] * 6)
    assert cold.policy.tolist() == greedy_policy(mdp, np.zeros(6, dtype=dtype)).tolist()
    start = np.linspace(-1.0, 1.0, 6)  # float64
    warm = value_iteration(mdp, values=start, max_sweeps=0)
    assert warm.sweeps == 0 and warm.values.dtype == dtype and warm.values.tolist() == start.astype(dtype).tolist()


def test_value_iteration_stops_only_on_a_change_below_its_tolerance() -> None:
    one = GridMDP(np.zeros((1, 1), dtype=np.int64), np.ones((1, 1)), np.ones((1, 1), bool), (True,), 0.9)
    assert value_iteration(one, tol=1.0).sweeps == 2  # the first sweep changes the value by exactly 1.0
    assert value_iteration(one, tol=1.0 + 1e-9).sweeps == 1


def test_value_iteration_gives_up_after_100000_sweeps_by_default() -> None:
    slow = loop(1.0, 0.9999)  # the change shrinks by 0.9999 a sweep: below 1e-15 only after ~345,000
    assert value_iteration(slow, tol=1e-15).sweeps == 100_000


def reference_policy_stop(mdp: GridMDP, *, policy_stop: int, check_every: int, tol: float) -> int:
    """The sweep value iteration stops at, written out: the greedy policy on each checked sweep's Q values."""
    n, a_n = mdp.n_states, mdp.n_actions
    v = [0.0] * n
    last: list[int] | None = None
    stable = 0
    for sweep in range(1, 100_000):
        q = [[float(mdp.reward[a, s]) + (0.0 if mdp.terminal[a] else mdp.gamma * v[int(mdp.next_state[a, s])])
              if mdp.allowed[a, s] else -np.inf for s in range(n)] for a in range(a_n)]
        new = [max(q[a][s] for a in range(a_n)) for s in range(n)]
        delta = max(abs(x - y) for x, y in zip(new, v, strict=True))
        v = new
        if delta < tol:
            return sweep
        if sweep % check_every == 0:
            pol = [max(range(a_n), key=lambda a, s=s: q[a][s]) for s in range(n)]
            stable = stable + 1 if pol == last else 0
            last = pol
            if stable >= policy_stop:
                return sweep
    raise AssertionError("no stop")


@pytest.mark.parametrize("policy_stop", [1, 2, 3])
@pytest.mark.parametrize("check_every", [1, 2, 3])
def test_value_iteration_stops_once_the_policy_came_out_the_same_policy_stop_checks_in_a_row(
        policy_stop: int, check_every: int) -> None:
    for seed in range(3):
        mdp = game(seed, shape=(3, 3), gamma=0.95)
        expected = reference_policy_stop(mdp, policy_stop=policy_stop, check_every=check_every, tol=1e-14)
        got = value_iteration(mdp, tol=1e-14, policy_stop=policy_stop, check_every=check_every)
        assert got.sweeps == expected
        assert got.policy.tolist() == value_iteration(mdp, tol=1e-12).policy.tolist()


def act_or_step(gap: float, scale: float = 1.0, gamma: float = 0.9) -> GridMDP:
    """Two cells: on the first, act now for ``scale`` (action 0) or step to the second (1) and act there, worth
    ``scale + gap`` from the first; the second can only act."""
    reward = np.array([[scale, (scale + gap) / gamma], [0.0, 0.0]])
    allowed = np.array([[True, True], [True, False]])
    return GridMDP(np.array([[0, 1], [1, 1]]), reward, allowed, (True, False), gamma)


def test_a_checked_policy_is_kept_against_a_gain_below_a_millionth_of_the_values() -> None:
    # values ~1111: a gain of 1e-5 by stepping is within 1e-6 x 1111 and does not replace the checked "act"
    near = act_or_step(1e-5, scale=1000.0)
    kept = value_iteration(near, tol=1e-12, policy_stop=5, check_every=1)
    assert kept.sweeps == 3 and kept.policy.tolist() == [0, 0]
    assert value_iteration(near, tol=1e-12).policy.tolist() == [1, 0]  # no checks: the strict best (1e-9)


def test_a_checked_policy_gives_way_to_a_gain_above_a_millionth_of_the_values() -> None:
    # values ~1.11: a gain of 1.5e-6 is above 1e-6 x 1.11
    near = act_or_step(1.5e-6)
    switched = value_iteration(near, tol=1e-12, policy_stop=1, check_every=1)
    assert switched.sweeps == 3 and switched.policy.tolist() == [1, 0]  # the second check saw a new policy
    stopped = value_iteration(near, tol=1e-4, policy_stop=5, check_every=1)  # stops by tol after one check ("act")
    assert stopped.sweeps == 2 and stopped.policy.tolist() == [1, 0]


def test_a_policy_checked_before_the_values_settled_is_replaced_where_another_action_is_clearly_better() -> None:
    # act now for 1, or walk two cells to act for 10: the check at sweep 2 still says "act" on the first cell
    nxt = np.array([[0, 1, 2], [1, 2, 2]])
    reward = np.array([[1.0, 0.0, 10.0], [0.0, 0.0, 0.0]])
    allowed = np.array([[True, False, True], [True, True, False]])
    mdp = GridMDP(nxt, reward, allowed, (True, False), 0.9)
    sol = value_iteration(mdp, policy_stop=5, check_every=2)
    assert sol.sweeps == 4 and sol.policy.tolist() == [1, 1, 0]
    assert sol.values.tolist() == pytest.approx([8.1, 9.0, 10.0])


def test_a_checked_preference_decides_an_exact_tie_to_the_end() -> None:
    mdp = GridMDP(np.zeros((2, 2), dtype=np.int64), np.ones((2, 2)), np.ones((2, 2), bool), (True, True), 0.9)
    sol = value_iteration(mdp, preference=np.array([1, 0]), policy_stop=1, check_every=1)
    assert sol.policy.tolist() == [1, 1]


def test_without_checks_a_preference_breaks_only_ties_to_within_1e_9() -> None:
    def one_cell(a: float, b: float) -> GridMDP:
        return GridMDP(np.zeros((2, 1), dtype=np.int64), np.array([[a], [b]]), np.ones((2, 1), bool),
                       (True, True), 0.9)

    prefer_1 = np.array([1, 0])
    assert value_iteration(one_cell(1.0, 1.0), preference=prefer_1).policy.tolist() == [1]
    assert value_iteration(one_cell(1.0 + 1e-7, 1.0), preference=prefer_1).policy.tolist() == [0]
    assert value_iteration(one_cell(2.0, 1.5), preference=prefer_1).policy.tolist() == [0]
