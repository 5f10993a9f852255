"""plan_step on the mission state: legs, stable guidance, explanations and alerts."""

from __future__ import annotations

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
from mission.state import MissionState
from planner import DRONE_PLANNERS, PlannerConfig, plan_arrays, plan_step


def _state(drones: int = 1) -> MissionState:
    scenario = Scenario(grid=STUDY_GRID, targets=((2, 4), (3, 1), (0, 7), (4, 4)),
                        drone_starts=((4, 8), (0, 8))[:drones])
    return initial_state(MissionCreated(t_s=0.0, config=MissionConfig.for_scenario("t", scenario)))


@pytest.mark.parametrize("planner", DRONE_PLANNERS)
def test_every_drone_planner_gives_legs_of_adjacent_cells(planner: str) -> None:
    state = _state(drones=2)
    plan = plan_step(state, None, PlannerConfig(drone_planner=planner))
    assert set(plan.robot_legs) == {1, 2}
    for sid, leg in plan.robot_legs.items():
        assert len(leg) == (0 if planner == "none" else 3)
        prev = state.drones[sid]
        for cell in leg:
            assert abs(cell[0] - prev[0]) + abs(cell[1] - prev[1]) == 1
            assert 0 <= cell[0] < 5 and 0 <= cell[1] < 9
            prev = cell


def test_guidance_route_starts_at_the_person_and_follows_its_actions() -> None:
    plan = plan_step(_state(), None, PlannerConfig())
    g = plan.guidance
    assert g.path[0] == (0, 0)
    deltas = {"N": (-1, 0), "S": (1, 0), "E": (0, 1), "W": (0, -1)}
    cell = g.path[0]
    for a, nxt in zip(g.actions, g.path[1:]):
        cell = (cell[0] + deltas[a][0], cell[1] + deltas[a][1])
        assert cell == nxt
    assert g.actions[-1] == "act" and g.act_cell == g.path[-1]
    assert g.explanation and g.changed


def _likely_pmf() -> np.ndarray:
    pmf = np.full((5, 9), 0.001)
    pmf[0, 4] = 0.9
    pmf[4, 0] = 0.9  # the same distance from (0, 0): a tie the route must not flip on
    return pmf


def test_tiny_pmf_noise_does_not_change_the_recommendation() -> None:
    cfg = PlannerConfig()  # "mars"; "mars-paper" is literal and has no hysteresis
    pmf = _likely_pmf()
    resolved = np.zeros((5, 9), bool)
    kw = {"person": (0, 0), "drones": {1: (4, 8)}, "goals_left": 2.0, "fp_rate": 0.1, "fn_rate": 0.01, "config": cfg}
    first = plan_arrays(pmf, resolved, memory=None, **kw)  # type: ignore[arg-type]
    rng = np.random.default_rng(0)
    memory = first.memory
    for _ in range(10):
        noisy = np.clip(pmf + rng.normal(0, 1e-3, pmf.shape), 1e-6, 1 - 1e-6)
        plan = plan_arrays(noisy, resolved, memory=memory, **kw)  # type: ignore[arg-type]
        assert plan.guidance.actions == first.guidance.actions
        assert not plan.guidance.changed
        memory = plan.memory


def test_hysteresis_keeps_the_route_for_a_small_gain_and_switches_for_a_large_one() -> None:
    cfg = PlannerConfig(hysteresis_margin=0.5, human_stages=1)  # one act ahead: gains are easy to hand-check
    resolved = np.zeros((5, 9), bool)
    kw = {"person": (0, 0), "drones": {}, "goals_left": 2.0, "fp_rate": 0.1, "fn_rate": 0.01, "config": cfg}
    pmf = _likely_pmf()
    pmf[4, 0] = 0.85
    first = plan_arrays(pmf, resolved, memory=None, **kw)  # type: ignore[arg-type]
    assert first.guidance.act_cell == (0, 4)
    small = pmf.copy()
    small[4, 0] = 0.91  # now better than (0, 4) by 0.95^4 * 40 * 0.01 = 0.33 < 0.5
    kept = plan_arrays(small, resolved, memory=first.memory, **kw)  # type: ignore[arg-type]
    assert kept.guidance.act_cell == (0, 4) and not kept.guidance.changed
    large = pmf.copy()
    large[0, 4] = 0.2
    switched = plan_arrays(large, resolved, memory=first.memory, **kw)  # type: ignore[arg-type]
    assert switched.guidance.act_cell == (4, 0) and switched.guidance.changed


def test_explanation_names_the_reading_that_caused_a_change_and_alerts() -> None:
    state = apply(_state(), PersonActed(t_s=0.5, row=0, col=0, outcome="empty"))  # the start cell is cleared
    state = apply(state, Reading(t_s=0.6, row=0, col=1, present=False, source="sim", system_id=1))
    cfg = PlannerConfig()
    first = plan_step(state, None, cfg)
    target = (1, 1)  # two present readings make it a likely target near the person
    events = [Reading(t_s=1.0, row=1, col=1, present=True, source="sim", system_id=1),
              Reading(t_s=2.0, row=1, col=1, present=True, source="sim", system_id=1)]
    for e in events:
        state = apply(state, e)
    plan = plan_step(state, first.memory, cfg, new_events=events)
    g = plan.guidance
    assert g.changed and g.act_cell == target
    change = next(c for c in g.changes if c.cell == target)
    assert change.before < 0.1 and change.after > 0.9
    assert "drone 1 read present x2" in change.cause
    assert any("(1, 1)" in line and "drone 1 read present x2" in line for line in g.explanation)
    alert = next(a for a in g.alerts if a.kind == "likely_target")
    assert alert.cell == target and "drone 1 read present" in alert.cause
    # a confident cell that drops is explained too
    drops = [Reading(t_s=3.0 + i, row=1, col=1, present=False, source="sim", system_id=1) for i in range(3)]
    for e in drops:
        state = apply(state, e)
    later = plan_step(state, plan.memory, cfg, new_events=drops)
    dropped = [a for a in later.guidance.alerts if a.kind == "confidence_dropped"]
    assert dropped and dropped[0].cell == target and "read absent x3" in dropped[0].cause


def test_switchback_is_counted_when_the_new_route_turns_the_person_back() -> None:
    cfg = PlannerConfig(hysteresis_margin=0.0)
    resolved = np.zeros((1, 9), bool)
    pmf = np.full((1, 9), 0.001)
    pmf[0, 8] = 0.9
    kw = {"drones": {}, "goals_left": 1.0, "fp_rate": 0.1, "fn_rate": 0.01, "config": cfg}
    a = plan_arrays(pmf, resolved, person=(0, 4), memory=None, **kw)  # type: ignore[arg-type]
    assert a.guidance.actions[0] == "E"
    b = plan_arrays(pmf, resolved, person=(0, 5), memory=a.memory, **kw)  # type: ignore[arg-type]
    assert b.guidance.switchbacks == 0
    flipped = pmf.copy()
    flipped[0, 8], flipped[0, 1] = 0.001, 0.95
    c = plan_arrays(flipped, resolved, person=(0, 5), memory=b.memory, **kw)  # type: ignore[arg-type]
    assert c.guidance.changed and c.guidance.actions[0] == "W" and c.guidance.switchbacks == 1


def test_drones_do_not_share_cells_in_one_turn() -> None:
    plan = plan_step(_state(drones=2), None, PlannerConfig())
    assert not set(plan.robot_legs[1]) & set(plan.robot_legs[2])


def test_a_one_cell_grid_plans_without_error() -> None:
    plan = plan_arrays(np.array([[0.3]]), np.zeros((1, 1), bool), person=(0, 0), drones={1: (0, 0)}, goals_left=1.0,
                       fp_rate=0.1, fn_rate=0.01, memory=None, config=PlannerConfig())
    assert plan.robot_legs == {1: ()} and plan.guidance.actions == ("act",)
