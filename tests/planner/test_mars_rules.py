"""The "mars" changes to the paper's person MDP and the drones: each on a hand-made case."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner import PlannerConfig, plan_arrays
from planner.count import MAX_COUNT, condition_on_count

KW = {"drones": {}, "fp_rate": 0.1, "fn_rate": 0.01, "memory": None}


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0.0, 0.95), min_size=2, max_size=7), st.integers(1, 3))
def test_count_conditioning_equals_brute_force(ps: list[float], k: int) -> None:
    p = np.array(ps)
    live = int((p > 0).sum())
    got = condition_on_count(p.reshape(1, -1), k).ravel()
    if live <= k:
        assert got == pytest.approx(p)
        return
    total = 0.0
    marg = np.zeros(len(p))
    for sub in itertools.combinations(range(len(p)), k):
        pr = float(np.prod([p[i] if i in sub else 1 - p[i] for i in range(len(p))]))
        total += pr
        for i in sub:
            marg[i] += pr
    if total < 1e-12:
        return
    assert got == pytest.approx(marg / total, abs=1e-6)
    assert got.sum() == pytest.approx(k, abs=1e-6)


def test_conditioning_moves_mass_to_the_cells_that_can_still_hold_the_targets() -> None:
    pmf = np.full((5, 9), 0.001)  # the drone read most cells negative...
    pmf[4, 4:] = 4 / 45  # ...but not these five
    out = condition_on_count(pmf, 2)
    assert out.sum() == pytest.approx(2.0)
    assert out[4, 5] > 0.3 and out[0, 0] < 0.01


def test_the_person_looks_past_the_first_act_to_a_cluster() -> None:
    pmf = np.full((1, 9), 0.001)
    pmf[0, 1] = 0.9  # slightly more likely, but alone
    pmf[0, 7] = pmf[0, 8] = 0.88  # two likely cells together
    resolved = np.zeros((1, 9), bool)
    one = plan_arrays(pmf, resolved, person=(0, 4), goals_left=3, config=PlannerConfig(human_stages=1), **KW)
    two = plan_arrays(pmf, resolved, person=(0, 4), goals_left=3, config=PlannerConfig(human_stages=2), **KW)
    assert one.guidance.act_cell == (0, 1)
    assert two.guidance.act_cell == (0, 7)


def test_the_person_acts_before_leaving_an_unscanned_cell() -> None:
    pmf = np.full((3, 3), 0.001)
    pmf[0, 0] = 0.09  # where the person stands, never read
    pmf[2, 2] = 0.95
    resolved = np.zeros((3, 3), bool)
    cfg = PlannerConfig(safe_leave_p=0.05)
    plan = plan_arrays(pmf, resolved, person=(0, 0), goals_left=2, config=cfg, **KW)
    assert plan.guidance.actions == ("act",)
    # once the cell is cleared the person walks on
    pmf[0, 0] = 0.0
    resolved[0, 0] = True
    plan = plan_arrays(pmf, resolved, person=(0, 0), goals_left=2, config=cfg, **KW)
    assert plan.guidance.act_cell == (2, 2) and len(plan.guidance.actions) == 5


def test_the_paper_variant_keeps_its_literal_rewards() -> None:
    # with the paper's rewards and a positive penalty the person acts on the spot, even on a 9% cell
    pmf = np.full((3, 3), 0.09)
    resolved = np.zeros((3, 3), bool)
    plan = plan_arrays(pmf, resolved, person=(1, 1), goals_left=4,
                       config=PlannerConfig(variant="mars-paper", human_alpha=0.0, human_beta=10.0), **KW)
    assert plan.guidance.actions == ("act",)


def test_a_local_window_gives_the_same_legs_as_the_whole_grid_nearby() -> None:
    rng = np.random.default_rng(4)
    pmf = np.clip(rng.random((60, 60)) * 0.3, 0.001, 0.9)
    resolved = np.zeros(pmf.shape, bool)
    common = {"person": (30, 30), "drones": {1: (10, 10), 2: (50, 45)}, "goals_left": 5.0, "fp_rate": 0.1,
              "fn_rate": 0.01, "memory": None}
    full = plan_arrays(pmf, resolved, config=PlannerConfig(local_radius=0), **common)  # type: ignore[arg-type]
    local = plan_arrays(pmf, resolved, config=PlannerConfig(local_radius=24, local_above_cells=100),
                        **common)  # type: ignore[arg-type]
    assert local.robot_legs == full.robot_legs
    assert local.guidance.actions == full.guidance.actions


def test_endgame_weight_sends_the_drone_to_far_cells_only_when_few_targets_are_left() -> None:
    from planner.legs import mars_value

    pmf = np.full((5, 9), 0.3)
    cfg = PlannerConfig(endgame_goals=1, endgame_far_weight=40.0)
    person = (0, 0)
    early = mars_value(pmf, person, None, 0.1, 0.01, cfg, goals_left=3)
    late = mars_value(pmf, person, None, 0.1, 0.01, cfg, goals_left=1)
    assert np.array_equal(early, mars_value(pmf, person, None, 0.1, 0.01, PlannerConfig(), goals_left=1))
    assert early[4, 8] < early[0, 3]  # the drone stays near the person ...
    assert late[4, 8] > late[0, 3] and late[4, 8] > early[4, 8]  # ... until one target is left
    assert late[0, 0] == pytest.approx(early[0, 0])  # no extra weight where the person stands


def test_count_conditioning_outside_its_range_and_at_its_edges() -> None:
    p = np.full((4, 5), 0.3)
    for k in (0, -1, MAX_COUNT + 1):  # out of range: the pmf as it is, as floats
        assert np.array_equal(condition_on_count(p, k), p)
    assert condition_on_count([[0, 1, 0]], 0).dtype == np.float64
    assert condition_on_count(p, MAX_COUNT).sum() == pytest.approx(MAX_COUNT)  # the largest count it conditions
    sure = p.copy()
    sure[0, 0] = 1.0  # a cell known to hold a target: finite odds, and it keeps its target
    out = condition_on_count(sure, 2)
    assert np.all(np.isfinite(out)) and out[0, 0] == pytest.approx(1.0) and out.sum() == pytest.approx(2.0)
    tiny = np.array([[0.5, 1e-200, 1e-200, 1e-200, 1e-200, 1e-200]])  # e_3 underflows to 0: left as it is
    assert np.array_equal(condition_on_count(tiny, 3), tiny)
