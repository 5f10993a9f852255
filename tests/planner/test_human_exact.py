"""The person's MDP: a route's discounted reward by hand, and the solver each configuration asks for (value
iteration with its tolerance, warm start, policy check and the act-first tie order)."""

from __future__ import annotations

from typing import Literal

import numpy as np
import pytest

from planner.config import PlannerConfig, Variant
from planner.human import PREFERENCE, Route, human_mdp, route_value, solve_human
from planner.mdp import Solution, policy_iteration, value_iteration

CFG = PlannerConfig(dtype="float64", human_stages=1, safe_leave_p=1.0)
PMF = np.array([[0.1, 0.02, 0.6], [0.3, 0.05, 0.2]])


def test_a_routes_value_is_its_discounted_rewards_action_by_action() -> None:
    mdp = human_mdp(PMF, np.zeros((2, 3), bool), config=CFG, goals_left=1.0)
    r, g = mdp.reward, CFG.human_gamma  # reward[action, state]: N S E W act; state = row * 3 + col
    acting = Route(start=(1, 0), actions=("E", "N", "E", "act"), path=((1, 0), (1, 1), (0, 1), (0, 2)))
    by_hand = r[2, 3] + g * r[0, 4] + g**2 * r[2, 1] + g**3 * r[4, 2]
    assert route_value(mdp, acting, 3) == pytest.approx(by_hand, abs=1e-12)
    assert route_value(mdp, acting, 3, values=np.full(6, 1e6)) == pytest.approx(by_hand, abs=1e-12)  # acted: no tail
    walking = Route(start=(0, 0), actions=("S", "E"), path=((0, 0), (1, 0), (1, 1)))
    values = np.arange(6, dtype=np.float64) * 1.5 - 2.0
    assert route_value(mdp, walking, 3) == pytest.approx(r[1, 0] + g * r[2, 3], abs=1e-12)
    tail = r[1, 0] + g * r[2, 3] + g**2 * values[4]  # the value of the cell it stops on, (1, 1)
    assert route_value(mdp, walking, 3, values=values) == pytest.approx(tail, abs=1e-12)
    off = Route(start=(0, 2), actions=("E",), path=((0, 2), (0, 3)))
    assert route_value(mdp, off, 3) == float("-inf")
    assert route_value(mdp, Route(start=(1, 2), actions=(), path=((1, 2),)), 3, values=values) == values[5]


def test_a_route_acting_on_a_resolved_cell_is_worth_minus_infinity() -> None:
    resolved = np.zeros((2, 3), bool)
    resolved[0, 1] = True
    mdp = human_mdp(PMF, resolved, config=CFG, goals_left=1.0)
    route = Route(start=(0, 0), actions=("E", "act"), path=((0, 0), (0, 1)))
    assert route_value(mdp, route, 3) == float("-inf")


@pytest.mark.parametrize("policy_stop", [0, 2])
def test_the_value_solver_is_value_iteration_with_the_configs_tolerance_policy_check_and_tie_order(
        policy_stop: int) -> None:
    # acting costs more than walking for ever (false acts at 1000): the values converge only geometrically
    cfg = CFG.with_(solver="value", policy_stop=policy_stop, tol=1e-9, false_act_cost=1000.0)
    mdp = human_mdp(PMF, np.zeros((2, 3), bool), config=cfg, goals_left=1.0)
    sol, same = solve_human(mdp, config=cfg)
    assert same is mdp
    expected = value_iteration(mdp, tol=1e-9, preference=PREFERENCE, policy_stop=policy_stop)
    assert (sol.sweeps, sol.policy.tolist()) == (expected.sweeps, expected.policy.tolist())
    assert np.array_equal(sol.values, expected.values)
    assert sol.sweeps != value_iteration(mdp, preference=PREFERENCE).sweeps  # not the solver's own default tol
    warm, _ = solve_human(mdp, config=cfg, warm=sol)  # from the last turn's values
    assert warm.policy.tolist() == sol.policy.tolist()
    if policy_stop == 0:
        assert warm.sweeps < sol.sweeps  # already converged: it stops at once
    else:
        assert not np.array_equal(warm.values, sol.values)  # stopped by the policy check: closer values
    cold = policy_iteration(mdp, tol=1e-9, preference=PREFERENCE)
    assert sol.policy.tolist() == cold.policy.tolist()


def test_with_value_iteration_an_exact_tie_between_acting_and_walking_on_is_an_act() -> None:
    # cell (0, 0): act for 4 * 0 - 1 = -1, or step east (-1) and act there for 4 * 0.25 - 1 = 0: both -1 exactly
    cfg = CFG.with_(solver="value", act_reward=4.0, detonation_cost=50.0, step_cost=1.0)
    pmf = np.array([[0.0, 0.25]])
    mdp = human_mdp(pmf, np.zeros((1, 2), bool), config=cfg, goals_left=1.0)
    sol, _ = solve_human(mdp, config=cfg)
    q = sol.q_values(mdp)
    assert q[4, 0] == q[2, 0] == -1.0
    assert sol.policy.tolist() == [4, 4]
    assert value_iteration(mdp, tol=cfg.tol).policy.tolist() == [2, 4]  # by array order alone: east
    policy, _ = solve_human(mdp, config=cfg.with_(solver="policy"))
    assert policy.policy.tolist() == [4, 4]


def test_the_mars_act_reward_charges_a_false_act_on_the_empty_share() -> None:
    cfg = CFG.with_(act_reward=40.0, false_act_cost=7.0, step_cost=1.5, detonation_cost=30.0, explore_weight=2.0)
    mdp = human_mdp(PMF, np.zeros((2, 3), bool), config=cfg, goals_left=2.0)
    for s, p in enumerate(PMF.ravel()):
        assert mdp.reward[4, s] == pytest.approx(40.0 * p - 7.0 * (1.0 - p) - 1.5, abs=1e-12)
    # a move east from (0, 0) onto (0, 1): 2 * 0.02 - 1.5 - 30 * 0.1
    assert mdp.reward[2, 0] == pytest.approx(2.0 * 0.02 - 1.5 - 30.0 * 0.1, abs=1e-12)


def test_the_persons_mdp_is_in_the_configs_dtype_and_reads_0_1_masks_as_booleans() -> None:
    for dtype in ("float32", "float64"):
        mdp = human_mdp(PMF, np.zeros((2, 3), bool), config=CFG.with_(dtype=dtype), goals_left=1.0)
        assert mdp.reward.dtype == np.dtype(dtype)
    resolved = np.array([[1, 0, 0], [0, 0, 1]])
    as_ints = human_mdp(PMF, resolved, config=CFG, goals_left=1.0)
    as_bools = human_mdp(PMF, resolved.astype(bool), config=CFG, goals_left=1.0)
    assert as_ints.allowed.dtype == np.bool_ and np.array_equal(as_ints.allowed, as_bools.allowed)
    assert as_ints.allowed[4].tolist() == [False, True, True, True, True, False]


def test_the_person_may_leave_a_cell_at_exactly_safe_leave_p_but_not_above() -> None:
    pmf = np.array([[0.05, 0.0500001, 0.04]])
    mdp = human_mdp(pmf, np.zeros((1, 3), bool), config=PlannerConfig(dtype="float64", safe_leave_p=0.05),
                    goals_left=1.0)
    assert mdp.allowed[:4].tolist() == [[False] * 3, [False] * 3, [True, False, False], [False, False, True]]
    # once resolved the rule no longer holds the person there
    res = human_mdp(pmf, np.array([[False, True, False]]), config=PlannerConfig(dtype="float64"), goals_left=1.0)
    assert res.allowed[2:4, 1].tolist() == [True, True]


def test_policy_iteration_breaks_the_persons_ties_act_first_even_from_a_warm_start() -> None:
    # 2 x 2: on (0, 0) acting (-1) and stepping east to act on the 0.25 (-1 + 0.95 * 0) tie exactly; the warm start
    # walks south onto (1, 0) and acts there (-1.95), clearly worse: the improvement picks act, not east
    cfg = CFG.with_(act_reward=4.0, step_cost=1.0)
    pmf = np.array([[0.0, 0.25], [0.0, 0.0]])
    mdp = human_mdp(pmf, np.zeros((2, 2), bool), config=cfg, goals_left=1.0)
    south = value_iteration(mdp)  # any solution object: only its policy is read
    south = type(south)(values=south.values, policy=np.array([1, 4, 4, 4]), iterations=0, sweeps=0)
    sol, _ = solve_human(mdp, config=cfg, warm=south)
    assert sol.policy.tolist() == [4, 4, 4, 4]
    assert policy_iteration(mdp, policy=south.policy).policy.tolist() == [2, 4, 4, 4]  # array order: east


def test_policy_iteration_starts_from_the_warm_solution() -> None:
    mdp = human_mdp(PMF, np.zeros((2, 3), bool), config=CFG, goals_left=1.0)
    cold, _ = solve_human(mdp, config=CFG)
    warm, _ = solve_human(mdp, config=CFG, warm=cold)
    assert cold.iterations > 1 and warm.iterations == 1 and warm.policy.tolist() == cold.policy.tolist()
    looping = CFG.with_(false_act_cost=1000.0)  # no act worth it: the values are geometric sums, cut at the tol
    mdp = human_mdp(PMF, np.zeros((2, 3), bool), config=looping, goals_left=1.0)
    fine, _ = solve_human(mdp, config=looping)
    rough, _ = solve_human(mdp, config=looping.with_(tol=0.5))  # the config's tolerance reaches the evaluation
    assert not np.allclose(rough.values, fine.values, rtol=0, atol=1e-5)  # the default tol is 1e-6
    assert np.array_equal(rough.values, policy_iteration(mdp, tol=0.5, preference=PREFERENCE).values)


STAGED_PMF = np.array([[0.1, 0.4, 0.05, 0.3], [0.02, 0.2, 0.6, 0.01], [0.3, 0.05, 0.1, 0.5]])


@pytest.mark.parametrize("solver", ["policy", "value"])
def test_each_stage_of_the_look_ahead_is_solved_and_handed_out_with_its_own_warm_start(
        solver: Literal["policy", "value"]) -> None:
    cfg = PlannerConfig(dtype="float64", solver=solver, human_stages=3)
    mdp = human_mdp(STAGED_PMF, np.zeros((3, 4), bool), config=cfg, goals_left=2.0)
    stages: list = []  # type: ignore[type-arg]
    last, last_mdp = solve_human(mdp, config=cfg, pmf=STAGED_PMF, stages_out=stages)
    assert len(stages) == 3 and stages[-1] is last and last_mdp is not mdp
    without, _ = solve_human(mdp, config=cfg, pmf=STAGED_PMF)  # no stages_out: the same solution
    assert np.array_equal(without.values, last.values)

    def work(s) -> int:  # type: ignore[no-untyped-def]
        return int(s.iterations)

    again: list = []  # type: ignore[type-arg]
    solve_human(mdp, config=cfg, pmf=STAGED_PMF, warm_stages=stages, stages_out=again)
    assert [work(s) for s in again] == [1, 1, 1] if solver == "policy" else all(
        work(a) < work(s) for a, s in zip(again, stages, strict=True))
    first_only: list = []  # type: ignore[type-arg]
    solve_human(mdp, config=cfg, pmf=STAGED_PMF, warm=stages[0], stages_out=first_only)
    assert work(first_only[0]) == work(again[0])  # `warm` starts stage 0
    skipped: list = []  # type: ignore[type-arg]
    solve_human(mdp, config=cfg, pmf=STAGED_PMF, warm=stages[1], warm_stages=[stages[0], None, stages[2]],
                stages_out=skipped)
    assert work(skipped[0]) == work(again[0]) and work(skipped[2]) == work(again[2])
    for got, want in zip(skipped, again, strict=True):
        assert got.policy.tolist() == want.policy.tolist()


def test_a_stage_without_its_own_warm_start_starts_from_the_stage_before() -> None:
    cfg = PlannerConfig(dtype="float64", human_stages=2)
    pmf = np.random.default_rng(5).uniform(0.0, 0.6, size=(4, 5)).round(2)
    mdp = human_mdp(pmf, np.zeros((4, 5), bool), config=cfg, goals_left=2.0)
    stages: list = []  # type: ignore[type-arg]
    _, mdp1 = solve_human(mdp, config=cfg, pmf=pmf, stages_out=stages)
    from_before = policy_iteration(mdp1, policy=stages[0].policy, tol=cfg.tol, preference=PREFERENCE)
    cold = policy_iteration(mdp1, tol=cfg.tol, preference=PREFERENCE)
    assert from_before.iterations != cold.iterations
    assert stages[1].iterations == from_before.iterations
    one = cfg.with_(human_stages=1)
    out: list[Solution] = []
    single, same = solve_human(mdp, config=one, pmf=pmf, stages_out=out)
    assert same is mdp and len(out) == 1 and single.policy.tolist() == stages[0].policy.tolist()


def test_the_rest_of_a_route_after_its_first_step() -> None:
    act_next = Route(start=(0, 0), actions=("E", "act"), path=((0, 0), (0, 1)))
    assert act_next.after_move((0, 1)) == Route(start=(0, 1), actions=("act",), path=((0, 1),))
    one_step = Route(start=(0, 0), actions=("S",), path=((0, 0), (1, 0)))
    assert one_step.after_move((1, 0)) == Route(start=(1, 0), actions=(), path=((1, 0),))
    longer = Route(start=(1, 1), actions=("N", "E", "E", "act"), path=((1, 1), (0, 1), (0, 2), (0, 3)))
    assert longer.after_move((0, 1)) == Route(start=(0, 1), actions=("E", "E", "act"),
                                              path=((0, 1), (0, 2), (0, 3)))
    assert longer.after_move((1, 1)) is longer  # not moved yet
    assert longer.after_move((2, 1)) is None  # off the route
    assert longer.after_move((0, 2)) is None  # two cells on: not the next cell
    here = Route(start=(0, 0), actions=("act",), path=((0, 0),))
    assert here.after_move((0, 0)) is here and here.after_move((0, 1)) is None


@pytest.mark.parametrize("variant", ["mars", "mars-paper"])
def test_a_float32_pmf_gives_the_persons_mdp_of_its_values_in_float64(variant: Variant) -> None:
    # float32(0.3) and the like are not 0.3: the rewards are those of the float32 values, computed in float64
    pmf32 = STAGED_PMF.astype(np.float32)
    pmf64 = pmf32.astype(np.float64)
    cfg = PlannerConfig(dtype="float64", variant=variant, safe_leave_p=1.0)
    no = np.zeros((3, 4), bool)
    got, want = human_mdp(pmf32, no, config=cfg, goals_left=2.0), human_mdp(pmf64, no, config=cfg, goals_left=2.0)
    assert np.array_equal(got.reward, want.reward) and np.array_equal(got.allowed, want.allowed)
    r = 1 * 4 + 2  # cell (1, 2), float32(0.6); a move north onto (0, 2), float32(0.05)
    p, up = float(pmf64[1, 2]), float(pmf64[0, 2])
    if variant == "mars":
        assert got.reward[4, r] == cfg.act_reward * p - cfg.false_act_cost * (1.0 - p) - cfg.step_cost
        assert got.reward[0, r] == cfg.explore_weight * up - cfg.step_cost - cfg.detonation_cost * p
    else:
        pen = 1.0 - cfg.human_alpha * 2.0
        assert got.reward[4, r] == cfg.human_beta * p - pen
        assert got.reward[0, r] == up - pen - cfg.human_beta * p


def test_the_safe_leave_rule_reads_a_float32_pmf_at_its_own_value() -> None:
    # float32(0.05) is 0.0500000007: above a safe_leave_p of 0.05, so the person may not walk off that cell
    pmf = np.array([[0.05, 0.01]], dtype=np.float32)
    mdp = human_mdp(pmf, np.zeros((1, 2), bool), config=PlannerConfig(dtype="float64", safe_leave_p=0.05),
                    goals_left=1.0)
    assert mdp.allowed[:4, 0].tolist() == [False, False, False, False]
    assert mdp.allowed[:4, 1].tolist() == [False, False, False, True]  # 0.01: free to walk west


def test_the_look_ahead_reads_a_float32_pmf_at_its_own_value_in_float64() -> None:
    cfg = PlannerConfig(dtype="float64", human_stages=3)
    pmf32 = STAGED_PMF.astype(np.float32)
    pmf64 = pmf32.astype(np.float64)
    mdp = human_mdp(pmf64, np.zeros((3, 4), bool), config=cfg, goals_left=2.0)
    got_sol, got = solve_human(mdp, config=cfg, pmf=pmf32)
    want_sol, want = solve_human(mdp, config=cfg, pmf=pmf64)
    assert np.array_equal(got.reward, want.reward)  # the act's reward carries the detonation cost of each p
    assert np.array_equal(got_sol.values, want_sol.values)
