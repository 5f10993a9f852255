"""The turn (Algorithm 1) written once: its order, its log markers, the legs still owed, the one simulated person."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mars.cli import main
from mission import (
    DroneMoved,
    Environment,
    GuidancePlanned,
    LegAssigned,
    MissionConfig,
    MissionCreated,
    PersonActed,
    PersonMoved,
    Reading,
    Scenario,
    initial_state,
)
from mission.scenario import STUDY_GRID
from planner import PlannerConfig
from planner.errors import ConfigError
from planner.evaluate import EvalSetup, evaluate, parse_maps
from planner.humans import SimulatedPerson
from planner.turns import drone_turn, flight, fold, input_plan, markers, owed_legs, plan

SCENARIO = Scenario(grid=STUDY_GRID, targets=((1, 1), (3, 7)), drone_starts=((4, 8), (0, 8)), noise_seed=4)


def _start():  # type: ignore[no-untyped-def]
    return initial_state(MissionCreated(0.0, MissionConfig.for_scenario("t", SCENARIO)))


def test_a_drone_turn_plans_legs_flies_and_reads_then_plans_the_guidance_on_the_new_pmf() -> None:
    state = _start()
    env = Environment.of_mission("t", SCENARIO)
    turn = drone_turn(state, None, PlannerConfig(), env, t_s=5.0)
    kinds = [type(e).__name__ for e in turn.events]
    assert kinds[:2] == ["LegAssigned", "LegAssigned"] and kinds[-1] == "GuidancePlanned"
    assert kinds[2:-1] == ["DroneMoved", "Reading"] * 6  # two drones, three cells each, drone 1 first
    legs = {e.system_id: e.cells for e in turn.events if isinstance(e, LegAssigned)}
    assert legs == turn.legs.robot_legs and turn.guidance.robot_legs == {}
    moved = [(e.system_id, (e.row, e.col)) for e in turn.events if isinstance(e, DroneMoved)]
    assert moved == [(1, c) for c in legs[1]] + [(2, c) for c in legs[2]]
    readings = [e for e in turn.events if isinstance(e, Reading)]
    assert [e.present for e in readings] == [env.read(e.row, e.col, i) for i, e in enumerate(readings)]
    assert turn.state.readings == 6 and turn.state.drones == {1: legs[1][-1], 2: legs[2][-1]}
    # the guidance is the plan of the PMF after the readings, from the legs plan's memory
    again = plan("guidance", fold(state, turn.events[:-1]), turn.legs.memory, PlannerConfig(),
                 [e for e in turn.events if isinstance(e, (DroneMoved, Reading))])
    assert again.guidance == turn.guidance.guidance
    assert turn.guidance.memory.turn == turn.legs.memory.turn + 1


def test_owed_legs_are_the_unflown_rest_of_the_last_turn() -> None:
    legs = [LegAssigned(1.0, 1, ((4, 7), (4, 6), (4, 5))), LegAssigned(1.0, 2, ((0, 7), (1, 7), (2, 7)))]
    assert owed_legs(legs, {1: (4, 8), 2: (0, 8)}) == {1: legs[0].cells, 2: legs[1].cells}
    assert owed_legs(legs, {1: (4, 6), 2: (2, 7)}) == {1: ((4, 5),)}
    assert owed_legs(legs, {1: (4, 5), 2: (2, 7)}) == {}  # all flown: the turn still needs its end
    assert owed_legs([*legs, GuidancePlanned(2.0)], {1: (4, 8), 2: (0, 8)}) is None  # the turn ended
    assert owed_legs([*legs, PersonMoved(2.0, "S", 1, 0)], {1: (4, 8)}) is None  # its legs are not planned yet
    assert owed_legs([], {}) is None
    read = Reading(2.0, 4, 6, False, source="mavlink", system_id=1, seq=0)
    assert owed_legs([*legs, read], {1: (4, 6), 2: (2, 7)}) == {1: ((4, 5),)}  # readings of the turn in flight
    assert owed_legs([*legs, GuidancePlanned(2.0), read], {1: (4, 8)}) is None  # a reading after the turn's end


def test_an_input_plans_what_its_pacing_and_the_turn_phase_ask_for() -> None:
    reading, moved = Reading(1.0, 2, 2, False), PersonMoved(1.0, "S", 1, 0)
    acted = PersonActed(1.0, 1, 0, "empty")
    for current in ("legs", "guidance"):  # live, or no vehicles flying the turns: every input re-plans the legs
        assert input_plan("live", current, [reading], vehicles=True) == "legs"
        assert input_plan("turns", current, [reading], vehicles=False) == "legs"
    assert input_plan("turns", "guidance", [moved], vehicles=True) == "legs"  # an action starts the drones' turn
    assert input_plan("turns", "legs", [reading, acted], vehicles=True) == "legs"
    assert input_plan("turns", "legs", [reading], vehicles=True) is None  # the drones fly: the turn's end plans
    assert input_plan("turns", "guidance", [reading], vehicles=True) == "guidance"  # after it: no drone turn
    assert input_plan("turns", None, [reading], vehicles=True) == "legs"  # no plan yet: the round's first


def test_the_simulated_person_parses_its_models_and_takes_only_legal_actions() -> None:
    assert SimulatedPerson.parse("compliant") == SimulatedPerson("compliant", 1.0)
    assert SimulatedPerson.parse("compliant:0.25").label == "compliant:0.25"
    for bad in ("compliant:2", "compliant:x", "lazy", "random:1", "greedy:0.5"):
        with pytest.raises(ConfigError):
            SimulatedPerson.parse(bad)
    pmf = np.full((3, 4), 0.1)
    pmf[2, 3] = 0.9
    resolved = np.zeros((3, 4), dtype=bool)
    resolved[0, 0] = True
    rng = np.random.default_rng(0)
    assert SimulatedPerson("compliant").choose(pmf, resolved, (0, 0), "E", rng) == "E"
    # a recommendation the rules refuse (act on a resolved cell) is not followed
    assert SimulatedPerson("compliant").choose(pmf, resolved, (0, 0), "act", rng) in {"S", "E"}
    assert SimulatedPerson("greedy").choose(pmf, resolved, (0, 0), "N", rng) in {"S", "E"}  # towards (2, 3)
    assert SimulatedPerson("greedy").choose(pmf, resolved, (2, 3), None, rng) == "act"
    picks = {SimulatedPerson("random").choose(pmf, resolved, (0, 0), None, rng) for _ in range(50)}
    assert picks == {"S", "E"}


def test_mars_eval_plays_given_maps(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    maps = tmp_path / "maps.jsonl"
    maps.write_text('{"targets": [[1, 2], [3, 4]]}\n\n{"targets": [[0, 8]], "person_start": [2, 2], '
                    '"drone_starts": [[4, 0], [0, 0]]}\n', encoding="utf-8")
    out = tmp_path / "eval.json"
    assert main(["eval", "--maps", str(maps), "--guidance", "mars", "--drone-planner", "mars", "--human", "compliant",
                 "--no-progress", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["config"]["maps"] == 2 and result["results"][0]["episodes"] == 2
    specs = parse_maps(maps.read_text().splitlines(), STUDY_GRID)
    setup = EvalSetup(maps=specs)
    assert setup.scenario(1).person_start == (2, 2) and len(setup.scenario(1).drone_starts) == 2
    direct = evaluate(setup, ["mars"], [SimulatedPerson("compliant")])[0]
    assert direct["mean_total_moves"] == result["results"][0]["mean_total_moves"]
    for text, error in [('{"targets": [[5, 0]]}', "line 1: targets: cell (5, 0) is outside"),
                        ('{"targets": []}', "at least one target"), ('{"cells": [[1, 1]]}', '"targets"'),
                        ('{"targets": [[1, 1]], "speed": 2}', "unknown keys"), ("[1, 2", "line 1")]:
        maps.write_text(text + "\n", encoding="utf-8")
        assert main(["eval", "--maps", str(maps)]) == 2
        assert error in capsys.readouterr().err


def test_a_plan_names_the_new_readings_that_raised_a_likely_target() -> None:
    state = _start()
    first = plan("guidance", state, None, PlannerConfig())
    readings = [Reading(1.0, 2, 4, True, source="mavlink", system_id=1, seq=i) for i in range(2)]
    after = fold(state, readings)
    told = plan("guidance", after, first.memory, PlannerConfig(), readings)
    untold = plan("guidance", after, first.memory, PlannerConfig())
    [alert] = [a for a in told.guidance.alerts if a.cell == (2, 4)]
    assert alert.kind == "likely_target" and "drone 1" in alert.cause  # the T3 alert says which reading did it
    assert [a.cause.split(":")[0] for a in untold.guidance.alerts if a.cell == (2, 4)] == ["belief update"]


def test_markers_and_the_flight_give_a_drone_without_a_leg_an_empty_one() -> None:
    state = _start()  # drones 1 and 2; only drone 2 has a leg
    assert markers("legs", state, {2: [(0, 7)]}, 5.0) == [LegAssigned(5.0, 1, ()), LegAssigned(5.0, 2, ((0, 7),))]
    env = Environment.of_mission("t", SCENARIO)
    flown = flight(state, {2: [(0, 7)]}, env, 5.0)
    assert [(type(e).__name__, e.system_id) for e in flown] == [("DroneMoved", 2), ("Reading", 2)]


def test_the_flight_reads_with_the_missions_reading_numbers_from_the_state_on() -> None:
    state = fold(_start(), [Reading(1.0, 0, 0, False, source="sim", system_id=1)] * 3)  # 3 readings so far
    env = Environment.of_mission("t", SCENARIO)
    leg = [(r, c) for r in range(5) for c in range(4)]  # 20 cells: a wrong reading number shows
    readings = [e for e in flight(state, {1: leg}, env, 5.0) if isinstance(e, Reading)]
    assert [(e.row, e.col) for e in readings] == leg and {e.source for e in readings} == {"sim"}
    assert [e.present for e in readings] == [env.read(r, c, 3 + i) for i, (r, c) in enumerate(leg)]


def test_a_drone_turn_plans_from_the_memory_and_names_the_events_in_both_plans() -> None:
    from mission import SensorModel

    crowded = Scenario(grid=STUDY_GRID, targets=tuple((r, c) for r in (2, 3, 4) for c in range(9)),
                       drone_starts=((4, 8),), sensor=SensorModel(0.0, 0.0), noise_seed=4)
    state = initial_state(MissionCreated(0.0, MissionConfig.for_scenario("t", crowded)))
    env = Environment.of_mission("t", crowded)
    first = drone_turn(state, None, PlannerConfig(), env, t_s=1.0)
    # every cell the drone reads holds a target and the sensor is perfect: the guidance plan's T3 alerts name
    # the drone's readings (the flight's events reach the guidance plan)
    alerts = first.guidance.guidance.alerts
    assert alerts and all(a.kind == "likely_target" and "drone 1 read present" in a.cause for a in alerts)
    acted = [PersonMoved(2.0, "S", 1, 0)]
    after = fold(first.state, acted)
    turn = drone_turn(after, first.guidance.memory, PlannerConfig(), env, new_events=acted, t_s=2.0)
    assert turn.legs.memory.turn == first.guidance.memory.turn + 1  # the legs plan goes on from the memory
    assert turn.legs.guidance == plan("legs", after, first.guidance.memory, PlannerConfig(), acted).guidance
