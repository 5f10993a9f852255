"""The robots' MDP (paper eq. 1) against hand computation and brute force: the per-cell reward, the decentralized
legs drone by drone, and the exact joint MDP's rewards for every joint state and move."""

from __future__ import annotations

import itertools
import math
import warnings

import numpy as np
import pytest

from planner.mdp import MOVE_DELTAS, move_table, policy_iteration, value_iteration
from planner.robot import (
    best_leg,
    cell_reward_mdp,
    information_gain,
    joint_mdp,
    joint_value_of,
    manhattan_sum,
    paper_cell_reward,
    paper_legs,
    solve,
    uncertainty,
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


def test_the_summed_manhattan_distances_cell_by_cell() -> None:
    cells = [(0, 0), (2, 3), (1, 1)]
    got = manhattan_sum((3, 5), cells)
    assert got.shape == (3, 5) and got.dtype == np.float64
    for r in range(3):
        for c in range(5):
            assert got[r, c] == sum(abs(r - a) + abs(c - b) for a, b in cells)
    assert manhattan_sum((2, 2), []).tolist() == [[0.0, 0.0], [0.0, 0.0]]


@pytest.mark.parametrize("dtype", ["float32", "float64"])
def test_a_cell_reward_mdp_pays_the_reward_of_the_cell_entered(dtype: str) -> None:
    cell_reward = np.arange(12, dtype=np.float64).reshape(3, 4) * 0.25 - 1.0
    walls = np.zeros((3, 4), bool)
    walls[1, 2] = True
    mdp = cell_reward_mdp(cell_reward, gamma=0.7, dtype=dtype, walls=walls)
    nxt, ok = move_table((3, 4), walls)
    assert mdp.reward.dtype == np.dtype(dtype) and mdp.gamma == 0.7 and mdp.grid_shape == (3, 4)
    assert mdp.terminal == (False,) * 4
    assert np.array_equal(mdp.next_state, nxt) and np.array_equal(mdp.allowed, ok)
    for a in range(4):
        for s in range(12):
            assert mdp.reward[a, s] == np.asarray(cell_reward.ravel()[nxt[a, s]], dtype=dtype)
    assert cell_reward_mdp(cell_reward, gamma=0.7).reward.dtype == np.float32  # the default


def test_solve_runs_the_solver_asked_for_from_the_warm_start_asked_for() -> None:
    mdp = cell_reward_mdp(paper_cell_reward(PMF, [(0, 0)], alpha=5.0, beta=-0.05), gamma=0.95, dtype="float64")
    cold = solve(mdp)
    assert np.array_equal(cold.values, policy_iteration(mdp, tol=1e-6).values)
    assert solve(mdp, warm=cold).iterations == 1
    assert np.array_equal(solve(mdp, tol=0.5).values, policy_iteration(mdp, tol=0.5).values)
    vi = solve(mdp, solver="value", tol=1e-9, policy_stop=2)
    want = value_iteration(mdp, tol=1e-9, policy_stop=2)
    assert vi.sweeps == want.sweeps and np.array_equal(vi.values, want.values)
    assert solve(mdp, solver="value", tol=1e-9).sweeps == value_iteration(mdp, tol=1e-9).sweeps > vi.sweeps
    warm = solve(mdp, solver="value", warm=vi, tol=1e-9)
    assert warm.sweeps == value_iteration(mdp, values=vi.values, tol=1e-9).sweeps
    assert solve(mdp, solver="value").sweeps == value_iteration(mdp, tol=1e-6).sweeps


def entropy(p: float) -> float:
    return 0.0 if p <= 0.0 or p >= 1.0 else -(p * math.log2(p) + (1 - p) * math.log2(1 - p))


def gain_by_hand(p: float, fp: float, fn: float) -> float:
    """H(p) minus the expected entropy after one reading: P(+) H(p | +) + P(-) H(p | -)."""
    p = min(max(p, 0.0), 1.0)
    pos = (1 - fn) * p + fp * (1 - p)
    after_pos = entropy((1 - fn) * p / pos) if pos > 0 else 0.0
    after_neg = entropy(fn * p / (1 - pos)) if pos < 1 else 0.0
    return max(entropy(p) - pos * after_pos - (1 - pos) * after_neg, 0.0)


@pytest.mark.parametrize(("fp", "fn"), [(0.0, 0.0), (0.3, 0.01), (0.01, 0.3), (0.1, 0.0), (0.0, 0.2), (0.25, 0.25)])
def test_the_information_gain_of_one_reading_by_hand(fp: float, fn: float) -> None:
    ps = [-0.2, 0.0, 1e-9, 0.01, 0.3, 0.5, 0.7, 0.99, 1 - 1e-9, 1.0, 1.3]
    got = information_gain(np.array(ps).reshape(1, -1), fp, fn)
    assert got.shape == (1, len(ps))
    for p, g in zip(ps, got[0], strict=True):
        assert g == pytest.approx(gain_by_hand(p, fp, fn), abs=1e-9)


def test_entropy_is_clipped_a_trillionth_from_certainty() -> None:
    # p = 1e-13 is read as 1e-12 (the clip), p = 0 and 1 exactly as no uncertainty at all
    got = information_gain(np.array([1e-13, 0.0, 1.0, 1 - 1e-13]), 0.0, 0.0)  # a perfect sensor: the gain is H(p)
    h12 = entropy(1e-12)
    assert got[0] == pytest.approx(h12, rel=1e-6) and got[3] == pytest.approx(h12, rel=1e-6)
    assert got[1] == 0.0 and got[2] == 0.0


def leg_by_hand(value: np.ndarray, tail: np.ndarray, start: tuple[int, int], steps: int, gamma: float,
                walls: np.ndarray) -> tuple[tuple[int, int], ...]:
    """Every sequence of up to five moves that stays on open cells (first better by 1e-12 wins), then one cell
    at a time: the best of value (0 once read) + gamma * tail, N before S before E before W on a tie."""
    rows, cols = value.shape
    k = min(steps, 5)
    best: tuple[float, tuple[tuple[int, int], ...]] | None = None
    for seq in itertools.product(range(4), repeat=k):
        r, c = start
        cells: list[tuple[int, int]] = []
        score, g = 0.0, 1.0
        for a in seq:
            r, c = r + MOVE_DELTAS[a][0], c + MOVE_DELTAS[a][1]
            if not (0 <= r < rows and 0 <= c < cols) or walls[r, c]:
                break
            if (r, c) not in cells:
                score += g * float(value[r, c])
            g *= gamma
            cells.append((r, c))
        else:
            score += g * float(tail[r, c])
            if best is None or score > best[0] + 1e-12:
                best = (score, tuple(cells))
    if best is None:
        return ()
    leg = list(best[1])
    seen = {start, *leg}
    while len(leg) < steps:
        r, c = leg[-1] if leg else start
        top: tuple[float, tuple[int, int]] | None = None
        for dr, dc in MOVE_DELTAS:
            nr, nc = r + dr, c + dc
            if 0 <= nr < rows and 0 <= nc < cols and not walls[nr, nc]:
                v = (0.0 if (nr, nc) in seen else float(value[nr, nc])) + gamma * float(tail[nr, nc])
                if top is None or v > top[0]:
                    top = (v, (nr, nc))
        assert top is not None
        leg.append(top[1])
        seen.add(top[1])
    return tuple(leg)


@pytest.mark.parametrize("seed", range(10))
@pytest.mark.parametrize("steps", [1, 3, 5, 6, 8])
def test_a_drones_leg_around_walls_short_or_long_is_the_best_by_hand(seed: int, steps: int) -> None:
    rng = np.random.default_rng(seed)
    value = rng.random((4, 5)).round(1)  # coarse: exact ties, decided by the order
    tail = rng.random((4, 5)).round(1)
    walls = rng.random((4, 5)) < 0.25
    start = (int(rng.integers(4)), int(rng.integers(5)))
    walls[start] = False
    got = best_leg(value, tail, start, steps, 0.8, walls=walls)
    assert got == leg_by_hand(value, tail, start, steps, 0.8, walls)
    assert not any(walls[c] for c in got)
    free = best_leg(value, tail, start, steps, 0.8)
    assert free == leg_by_hand(value, tail, start, steps, 0.8, np.zeros((4, 5), bool))


def test_a_walled_in_drone_or_a_one_cell_grid_has_no_leg() -> None:
    walls = np.array([[False, True], [True, False]])
    assert best_leg(np.ones((2, 2)), np.ones((2, 2)), (0, 0), 3, 0.9, walls=walls) == ()
    assert best_leg(np.ones((1, 1)), np.ones((1, 1)), (0, 0), 7, 0.9) == ()
    # 0/1 walls mean what booleans do
    w = np.array([[0, 1, 0], [0, 0, 0]])
    v = np.array([[0.0, 5.0, 1.0], [0.0, 0.0, 0.0]])
    assert best_leg(v, np.zeros((2, 3)), (0, 0), 3, 0.9, walls=w) == best_leg(v, np.zeros((2, 3)), (0, 0), 3, 0.9,
                                                                             walls=w.astype(bool))


def test_exact_ties_between_legs_go_north_before_south_before_east_before_west() -> None:
    flat = np.zeros((3, 3))
    assert best_leg(flat, flat, (1, 1), 1, 0.9) == ((0, 1),)  # all four moves worth 0: north
    assert best_leg(flat, flat, (1, 1), 2, 0.9) == ((0, 1), (1, 1))  # north, then back south (north is off)
    east_west = np.zeros((3, 3))
    east_west[1, 0] = east_west[1, 2] = 1.0
    assert best_leg(east_west, flat, (1, 1), 1, 0.9) == ((1, 2),)  # east before west
    north_south = np.zeros((3, 3))
    north_south[0, 1] = north_south[2, 1] = 1.0
    assert best_leg(north_south, flat, (2, 1), 2, 0.9) == ((1, 1), (0, 1))
    for value in (flat, east_west, north_south):
        assert best_leg(value, flat, (1, 1), 3, 0.9) == leg_by_hand(value, flat, (1, 1), 3, 0.9, flat > 0)


def test_a_leg_better_by_less_than_a_trillionth_does_not_replace_an_earlier_one() -> None:
    value = np.zeros((3, 3))
    value[0, 1] = 1.0
    value[2, 1] = 1.0 + 7e-13  # south is better by 7e-13: a tie, north comes first
    assert best_leg(value, np.zeros((3, 3)), (1, 1), 1, 0.9) == ((0, 1),)
    value[2, 1] = 1.0 + 1.5e-12  # better by more than 1e-12: south
    assert best_leg(value, np.zeros((3, 3)), (1, 1), 1, 0.9) == ((2, 1),)
    value[2, 1] = 1.0 - 7e-13  # north is the best and the first
    assert best_leg(value, np.zeros((3, 3)), (1, 1), 1, 0.9) == ((0, 1),)
    value[2, 1] = 1.0 + 1e-12  # better by exactly 1e-12 (in floating point): not more, north stays
    assert best_leg(value, np.zeros((3, 3)), (1, 1), 1, 0.9) == ((0, 1),)


def test_a_long_legs_greedy_cells_break_ties_north_before_south_before_east_before_west() -> None:
    # 13 x 7, from (6, 3): the five exhaustive moves on a flat map are the first sequence that stays on the grid,
    # north five times to (1, 3); the sixth cell is greedy
    flat = np.zeros((13, 7))
    assert best_leg(flat, flat, (6, 3), 6, 0.9) == ((5, 3), (4, 3), (3, 3), (2, 3), (1, 3), (0, 3))  # north, not back
    tail = np.zeros((13, 7))
    tail[1, 2] = tail[1, 4] = 1.0  # east and west of (1, 3) worth 0.9 each, six cells away (out of the five's reach)
    assert best_leg(flat, tail, (6, 3), 6, 0.9) == ((5, 3), (4, 3), (3, 3), (2, 3), (1, 3), (1, 4))  # east
    no_walls = np.zeros((13, 7), bool)
    for t in (flat, tail):
        assert best_leg(flat, t, (6, 3), 7, 0.9) == leg_by_hand(flat, t, (6, 3), 7, 0.9, no_walls)


def test_float32_values_and_tails_are_weighed_in_float64() -> None:
    # the drones' MDP values (the tail) come in float32; 0.9 * 1.0 beats float32(0.9) = 0.89999998 by 2.4e-8, a
    # difference float32 products would round away (making it a tie, which north, the first, would win)
    f32_09 = float(np.float32(0.9))
    value = np.zeros((3, 3))
    value[0, 1] = f32_09  # north: read a cell worth float32(0.9)
    tail = np.zeros((3, 3), dtype=np.float32)
    tail[2, 1] = 1.0  # south: nothing to read, the tail worth 1.0 after gamma 0.9
    assert best_leg(value, tail, (1, 1), 1, 0.9) == ((2, 1),) == leg_by_hand(value, tail, (1, 1), 1, 0.9,
                                                                              np.zeros((3, 3), bool))
    # the same in the value map: north pays float32(0.9) at once, south then west pays 0.9 * 1.0 one step later
    v32 = np.zeros((3, 3), dtype=np.float32)
    v32[0, 1], v32[2, 0] = f32_09, 1.0
    assert best_leg(v32, np.zeros((3, 3)), (1, 1), 2, 0.9) == ((2, 1), (2, 0))
    assert leg_by_hand(v32, np.zeros((3, 3)), (1, 1), 2, 0.9, np.zeros((3, 3), bool)) == ((2, 1), (2, 0))


def test_the_information_gain_of_a_float32_pmf_is_computed_in_float64() -> None:
    pmf = np.array([[0.013, 0.3, 0.5], [0.77, 0.9, 0.999]], dtype=np.float32)
    got = information_gain(pmf, 0.1, 0.2)
    assert got.dtype == np.float64
    for p, g in zip(pmf.ravel(), got.ravel(), strict=True):
        assert g == pytest.approx(gain_by_hand(float(p), 0.1, 0.2), abs=1e-13)


def test_a_certain_cell_read_by_a_near_perfect_sensor_gains_nothing_and_warns_of_nothing() -> None:
    # 1 - 1e-17 is 1.0 in floating point: the chance of a negative reading on a certain cell is 0, and the
    # posterior after one (1e-17 / 0) is never needed; no division warning reaches the operator's log
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = information_gain(np.array([1.0, 0.5, 0.0]), 0.0, 1e-17)
    assert got[0] == 0.0 and got[2] == 0.0 and got[1] == pytest.approx(1.0, abs=1e-9)


def test_eq1s_uncertainty_of_a_float32_pmf_is_that_of_its_values_in_float64() -> None:
    pmf = np.array([[0.1, 0.3, 0.5, 0.7, 0.999]], dtype=np.float32)
    got = uncertainty(pmf)
    assert got.dtype == np.float64
    assert got.ravel().tolist() == [0.5 - abs(0.5 - float(p)) for p in pmf.ravel()]
