"""The rules of a person action (one pure function: events or a typed refusal) and the passive environment."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mission import (
    ActionError,
    Detonation,
    Environment,
    MissionConfig,
    MissionCreated,
    OperatorCommand,
    PersonActed,
    PersonMoved,
    Scenario,
    SensorModel,
    apply,
    initial_state,
)
from mission.environment import uniform
from mission.events import MissionEnded as MissionEndedEvent
from mission.rules import legal_actions, person_action, valid_actions
from mission.scenario import STUDY_GRID

SCENARIO = Scenario(grid=STUDY_GRID, targets=((0, 1), (3, 7)), sensor=SensorModel(0.2, 0.05), noise_seed=9)


def _state(scenario: Scenario = SCENARIO):  # type: ignore[no-untyped-def]
    return initial_state(MissionCreated(0.0, MissionConfig.for_scenario("rules", scenario)))


def test_leaving_an_unresolved_target_cell_detonates_it_and_acting_finds_it() -> None:
    env = Environment.of_mission("rules", SCENARIO)
    state = _state()
    state = apply(state, person_action(state, "E", t_s=1.0, environment=env)[0])  # onto the target (0, 1)
    assert state.person == (0, 1)
    events = person_action(state, "E", t_s=2.0, recommended="act", environment=env)
    assert events == [PersonMoved(2.0, "E", 0, 2, recommended="act"), Detonation(2.0, 0, 1)]
    acted = person_action(state, "act", t_s=2.0, environment=env)
    assert acted == [PersonActed(2.0, 0, 1, "target")]
    after = apply(state, acted[0])
    assert after.found == ((0, 1),) and after.targets_found == 1
    assert person_action(after, "E", t_s=3.0, environment=env) == [PersonMoved(3.0, "E", 0, 2)]  # resolved: safe
    with pytest.raises(ActionError, match="already resolved") as err:
        person_action(after, "act", t_s=3.0, environment=env)
    assert err.value.field == "action"


def test_the_rules_refuse_with_a_field_and_change_nothing() -> None:
    env = Environment.of_mission("rules", SCENARIO)
    state = _state()
    for action, outcome, field, text in [("N", None, "action", "would leave the 5x9 grid"),
                                         ("W", None, "action", "would leave"), ("jump", None, "action", "must be"),
                                         ("E", "target", "outcome", "only an 'act'"),
                                         ("act", "empty", "outcome", "scenario decides")]:
        with pytest.raises(ActionError, match=text) as err:
            person_action(state, action, t_s=1.0, outcome=outcome, environment=env)
        assert err.value.field == field
    with pytest.raises(ActionError, match="needs the outcome") as err:
        person_action(state, "act", t_s=1.0)  # a field mission: the person reports what they found
    assert err.value.field == "outcome"
    assert person_action(state, "act", t_s=1.0, outcome="empty") == [PersonActed(1.0, 0, 0, "empty")]
    paused = apply(state, OperatorCommand(1.0, "pause"))
    with pytest.raises(ActionError, match="paused"):
        person_action(paused, "S", t_s=1.0, environment=env)
    assert valid_actions(paused) == []
    assert valid_actions(state) == ["S", "E", "act"]


def test_legal_actions_are_exactly_the_ones_the_rules_accept() -> None:
    env = Environment.of_mission("rules", SCENARIO)
    state = _state()
    for r in range(STUDY_GRID.rows):
        for c in range(STUDY_GRID.cols):
            here = dataclasses.replace(state, person=(r, c))
            ok = []
            for action in ("N", "S", "E", "W", "act"):
                try:
                    person_action(here, action, t_s=0.0, environment=env)
                    ok.append(action)
                except ActionError:
                    pass
            assert legal_actions(here.belief.resolved, (r, c)) == ok


@given(st.integers(0, 2**63), st.integers(0, 10**9))
def test_the_noise_is_a_function_of_seed_and_reading_number(seed: int, index: int) -> None:
    u = uniform(seed, index)
    assert 0.0 <= u < 1.0 and u == uniform(seed, index)


def test_readings_have_the_sensor_rates() -> None:
    env = Environment(SCENARIO, seed=123)
    n = 20000
    on_target = np.mean([env.read(0, 1, i) for i in range(n)])
    off_target = np.mean([env.read(2, 2, i) for i in range(n)])
    # binomial 99.9% bounds around fn 0.05 and fp 0.2
    assert abs((1 - on_target) - 0.05) < 3.3 * np.sqrt(0.05 * 0.95 / n)
    assert abs(off_target - 0.2) < 3.3 * np.sqrt(0.2 * 0.8 / n)
    other = Environment(SCENARIO, seed=124)
    assert [env.read(2, 2, i) for i in range(200)] != [other.read(2, 2, i) for i in range(200)]


def test_the_environment_answers_outcomes_and_scores_without_showing_the_truth() -> None:
    env = Environment.of_mission("m", SCENARIO)
    assert env.seed == 9  # the scenario's noise seed wins over the mission id
    assert env.outcome(3, 7) == "target" and env.outcome(3, 6) == "empty"
    assert env.detonates(0, 1) and not env.detonates(0, 0)
    assert env.score(lambda start, targets: (start, tuple(targets))) == ((0, 0), ((0, 1), (3, 7)))
    assert not hasattr(env, "targets") and not hasattr(SCENARIO, "has_target")
    unseeded = Scenario(grid=STUDY_GRID, targets=((0, 1),))
    assert Environment.of_mission("a", unseeded).seed != Environment.of_mission("b", unseeded).seed
    assert Scenario.from_dict(SCENARIO.to_dict()) == SCENARIO


def _walled_state():  # type: ignore[no-untyped-def]
    """The study grid with (0, 2) outside the search area and (1, 1) in a no-go zone; the person at (0, 1)."""
    from mission.area import AreaSpec, SearchArea

    spec = AreaSpec.parse({"type": "Polygon", "coordinates": [[[8.0, 47.0], [8.1, 47.0], [8.1, 47.1], [8.0, 47.0]]]})
    inside, blocked = np.ones(STUDY_GRID.shape, bool), np.zeros(STUDY_GRID.shape, bool)
    inside[0, 2], blocked[1, 1] = False, True
    scenario = dataclasses.replace(SCENARIO, area=SearchArea(spec, STUDY_GRID, inside, blocked))
    return dataclasses.replace(_state(scenario), person=(0, 1))


def test_no_move_enters_a_wall_and_the_valid_actions_say_so() -> None:
    state = _walled_state()
    for action, where in (("E", "outside the search area at (0, 2)"), ("S", "a no-go zone at (1, 1)")):
        with pytest.raises(ActionError, match=re.escape(f"would enter {where}")) as err:
            person_action(state, action, t_s=1.0)
        assert err.value.field == "action"
    assert valid_actions(state) == ["W", "act"]  # not E (outside) nor S (no-go); N leaves the grid
    assert legal_actions(state.belief.resolved, (0, 1), walls=state.config.walls) == ["W", "act"]
    assert legal_actions(state.belief.resolved, (0, 1)) == ["S", "E", "W", "act"]  # no walls given: none


def test_an_ended_paused_or_personless_mission_refuses_every_action_on_the_action_field() -> None:
    state = _state()
    ended = apply(state, MissionEndedEvent(1.0, "operator"))
    paused = apply(state, OperatorCommand(1.0, "pause"))
    personless = dataclasses.replace(state, person=None)
    for refused, text in ((ended, "the mission has ended (operator)"), (paused, "the mission is paused; resume it first"),
                          (personless, "this mission has no person on the grid")):
        for action in ("S", "act"):
            with pytest.raises(ActionError) as err:
                person_action(refused, action, t_s=2.0, outcome="empty")
            assert err.value.field == "action" and str(err.value) == f"action: {text}"
        assert valid_actions(refused) == []
    assert valid_actions(state) == ["S", "E", "act"]


def test_every_refusal_says_exactly_why_and_a_field_act_records_what_was_reported() -> None:
    env = Environment.of_mission("rules", SCENARIO)
    state = _state()
    for action, outcome, environment, message in [
            ("S", "target", env, "outcome: only an 'act' has an outcome"),
            ("act", "empty", env, "outcome: this mission is simulated: its scenario decides the outcome"),
            ("act", None, None, "outcome: an 'act' in a field mission needs the outcome: 'target' or 'empty'"),
            ("act", "TARGET", None, "outcome: an 'act' in a field mission needs the outcome: 'target' or 'empty'")]:
        with pytest.raises(ActionError) as err:
            person_action(state, action, t_s=1.0, outcome=outcome, environment=environment)
        assert str(err.value) == message
    for outcome in ("target", "empty"):  # the person's report, and the recommendation they were shown
        assert person_action(state, "act", t_s=1.0, outcome=outcome, recommended="act") == [
            PersonActed(1.0, 0, 0, outcome, recommended="act")]  # type: ignore[arg-type]


def test_a_reading_is_present_on_a_target_for_u_in_fn_1_and_off_target_for_u_in_0_fp() -> None:
    env = Environment(SCENARIO, seed=1)  # fn 0.05, fp 0.2: P(present | target) = 1 - fn, P(present | empty) = fp
    assert env.present(0, 1, 0.05) and not env.present(0, 1, 0.05 - 1e-12)  # (0, 1) holds a target
    assert not env.present(2, 2, 0.2) and env.present(2, 2, 0.2 - 1e-12)
