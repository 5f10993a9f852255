"""The reducer, event by event: what each event changes in the mission's state (and nothing else), and the exact
words of every refusal, since the API hands them to the person or the operator as they are."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mission import (
    STUDY_GRID,
    BatteryStatus,
    Detonation,
    DroneMoved,
    EventError,
    GuidancePlanned,
    ItemReached,
    LegAssigned,
    LinkStateChanged,
    MissionConfig,
    MissionCreated,
    MissionEnded,
    OperatorCommand,
    PersonActed,
    PersonMoved,
    Reading,
    Scenario,
    SensorModel,
    apply,
    initial_state,
    replay,
)
from mission.state import MissionState, VehicleStatus, accepted_after_end, fold_flagging

TARGETS = ((0, 1), (2, 2))


def _created(**kw: object) -> MissionCreated:
    scenario = Scenario(grid=STUDY_GRID, targets=TARGETS, drone_starts=((4, 8), (4, 0)))
    return MissionCreated(t_s=100.0, config=MissionConfig.for_scenario("m", scenario, **kw))


def _state(**kw: object) -> MissionState:
    return initial_state(_created(**kw))


def _walled() -> MissionState:
    """(0, 2) outside the search area, (1, 0) in a no-go zone; the person at (0, 1)."""
    from mission.area import AreaSpec, SearchArea

    spec = AreaSpec.parse(
        {"type": "Polygon", "coordinates": [[[8.0, 47.0], [8.1, 47.0], [8.1, 47.1], [8.0, 47.0]]]}
    )
    inside, blocked = np.ones(STUDY_GRID.shape, bool), np.zeros(STUDY_GRID.shape, bool)
    inside[0, 2], blocked[1, 0] = False, True
    scenario = Scenario(grid=STUDY_GRID, targets=TARGETS, area=SearchArea(spec, STUDY_GRID, inside, blocked))
    state = initial_state(MissionCreated(0.0, MissionConfig.for_scenario("w", scenario)))
    return dataclasses.replace(state, person=(0, 1))


def _refusal(state: MissionState, event: object) -> str:
    with pytest.raises(EventError) as err:
        apply(state, event)  # type: ignore[arg-type]
    return str(err.value)


# -- the first state ---------------------------------------------------------------------------------------------
def test_the_first_state_holds_the_config_the_starts_and_a_uniform_belief() -> None:
    s = _state(condition="arrow")
    assert s.person == (0, 0) and s.drones == {1: (4, 8), 2: (4, 0)}
    assert s.vehicles == {1: VehicleStatus(), 2: VehicleStatus()}
    assert VehicleStatus() == VehicleStatus(
        link="connecting", battery_pct=None, last_item_reached=None, leg=()
    )
    assert (s.t_start_s, s.t_s, s.n_events, s.condition) == (100.0, 100.0, 1, "arrow")
    assert (
        s.moves,
        s.acts,
        s.targets_found,
        s.false_acts,
        s.detonations,
        s.readings,
        s.contradictions,
        s.late_readings,
        s.found,
        s.detonated,
        s.ended,
        s.end_reason,
        s.paused,
    ) == (0, 0, 0, 0, 0, 0, 0, 0, (), (), False, None, False)
    assert s.grid is STUDY_GRID and s.sensor == s.config.sensor
    assert np.allclose(s.pmf(), 2 / 45) and s.goals_left == 2.0


def test_the_first_state_takes_an_explicit_prior_and_leaves_the_walls_out_of_the_belief() -> None:
    prior = np.full(STUDY_GRID.shape, 0.1)
    prior[3, 4] = 0.6
    s = _state(prior=tuple(map(tuple, prior.tolist())))
    assert np.allclose(s.pmf(), prior)
    walled = _walled()
    pmf = walled.pmf()
    assert pmf[0, 2] == 0.0 and pmf[1, 0] == 0.0 and walled.belief.resolved.sum() == 2
    assert pmf.sum() == pytest.approx(2.0) and np.allclose(pmf[~walled.config.walls], 2 / 43)


def test_the_first_state_builds_a_prior_layer_other_than_uniform() -> None:
    from mission.prior import PriorLayer

    lat, lon = STUDY_GRID.origin_lat_deg - 2.5 * 4.0 / 111_320, STUDY_GRID.origin_lon_deg + 6.5 * 4.0 / 75_000
    lkp = PriorLayer.parse(
        {"kind": "lkp", "lat_deg": lat, "lon_deg": lon, "rings_m": [6, 30], "percentiles": [50, 95]}
    )
    pmf = _state(prior_layer=lkp).pmf()
    assert pmf.sum() == pytest.approx(2.0) and pmf.max() > 4 * np.median(
        pmf
    )  # not uniform: mass near the point
    assert np.allclose(_state(prior_layer=PriorLayer.parse({"kind": "uniform"})).pmf(), 2 / 45)


def test_replay_needs_a_log_that_starts_with_the_mission() -> None:
    assert _refusal_replay([]) == "expected a log starting with MissionCreated, got an empty log"
    assert (
        _refusal_replay([Reading(1.0, 0, 0, True)])
        == "expected a log starting with MissionCreated, got Reading"
    )
    s = replay([_created(), PersonMoved(101.0, "S", 1, 0), PersonMoved(102.0, "S", 2, 0)])
    assert s.person == (2, 0) and s.moves == 2 and s.n_events == 3


def _refusal_replay(events: list[object]) -> str:
    with pytest.raises(EventError) as err:
        replay(events)  # type: ignore[arg-type]
    return str(err.value)


# -- every event ---------------------------------------------------------------------------------------------
def test_every_event_counts_and_time_only_moves_forward() -> None:
    s = apply(_state(), GuidancePlanned(105.0))
    assert (s.t_s, s.n_events) == (105.0, 2)
    s = apply(s, DroneMoved(103.0, 1, 4, 7))  # a late event: the clock stays at the latest
    assert (s.t_s, s.n_events, s.drones) == (105.0, 3, {1: (4, 7), 2: (4, 0)})
    assert isinstance(s.t_s, float) and apply(s, GuidancePlanned(106)).t_s == 106.0


def test_a_reading_updates_the_belief_of_its_cell_and_counts() -> None:
    s0 = _state()
    s = apply(s0, Reading(101.0, 2, 3, True, system_id=1))
    assert s.readings == 1 and s.contradictions == 0 and s.late_readings == 0
    assert s.pmf()[2, 3] > s0.pmf()[2, 3] and np.array_equal(
        np.delete(s.pmf().ravel(), 2 * 9 + 3), np.delete(s0.pmf().ravel(), 2 * 9 + 3)
    )
    both = apply(s, Reading(102.0, 2, 3, False))
    assert (both.belief.n_present[2, 3], both.belief.n_absent[2, 3], both.belief.n_absent.sum()) == (1, 1, 1)
    flagged = apply(s, Reading(102.0, 2, 3, False, contradicts=True))  # flagged: counted, not weighed
    assert (flagged.readings, flagged.contradictions) == (2, 1) and flagged.belief is s.belief


def test_an_ended_mission_keeps_a_vehicles_late_reading_but_no_longer_weighs_it() -> None:
    ended = apply(apply(_state(), Reading(101.0, 2, 3, True)), MissionEnded(102.0, "operator"))
    late = apply(ended, Reading(103.0, 4, 4, True, source="mavlink", system_id=1))
    assert (late.readings, late.late_readings, late.contradictions) == (
        2,
        1,
        0,
    ) and late.belief is ended.belief
    for source in ("http", "sim", "tak"):
        assert _refusal(ended, Reading(103.0, 4, 4, True, source=source)) == (  # type: ignore[arg-type]
            "Reading: expected a running mission, got one that ended (operator)"
        )
    assert (
        _refusal(ended, Reading(103.0, 5, 4, True)) == "Reading: expected a cell on the 5x9 grid, got (5, 4)"
    )


def test_what_an_ended_mission_still_records() -> None:
    assert accepted_after_end(DroneMoved(1.0, 1, 0, 0)) and accepted_after_end(ItemReached(1.0, 1, 2))
    assert accepted_after_end(BatteryStatus(1.0, 1, 50.0, 12.0)) and accepted_after_end(
        LinkStateChanged(1.0, 1, "up")
    )
    assert accepted_after_end(Reading(1.0, 0, 0, True, source="mavlink"))
    assert not accepted_after_end(Reading(1.0, 0, 0, True, source="http"))
    for event in (
        PersonMoved(1.0, "S", 1, 0),
        PersonActed(1.0, 0, 0, "empty"),
        Detonation(1.0, 0, 0),
        LegAssigned(1.0, 1, ((0, 0),)),
        GuidancePlanned(1.0),
        OperatorCommand(1.0, "pause"),
        MissionEnded(1.0),
    ):
        assert not accepted_after_end(event)
    ended = apply(_state(), MissionEnded(101.0, "operator"))
    s = apply(
        apply(
            apply(apply(ended, DroneMoved(102.0, 2, 3, 0)), ItemReached(102.0, 2, 4)),
            BatteryStatus(102.0, 2, 40.0, 11.1),
        ),
        LinkStateChanged(102.0, 2, "lost"),
    )
    assert s.drones[2] == (3, 0) and s.vehicles[2] == VehicleStatus(
        link="lost", battery_pct=40.0, last_item_reached=4
    )


def test_a_move_walks_the_person_one_cell() -> None:
    s = apply(_state(), PersonMoved(101.0, "E", 0, 1))
    assert s.person == (0, 1) and s.moves == 1
    s = apply(apply(s, PersonMoved(102.0, "S", 1, 1)), PersonMoved(103.0, "W", 1, 0))
    assert s.person == (1, 0) and s.moves == 3 and apply(s, PersonMoved(104.0, "N", 0, 0)).person == (0, 0)


def test_acts_resolve_the_cell_and_count_finds_and_false_acts_in_order() -> None:
    s = apply(_state(), PersonActed(101.0, 0, 0, "empty"))
    assert (s.acts, s.false_acts, s.targets_found, s.found) == (1, 1, 0, ())
    assert s.pmf()[0, 0] == 0.0 and s.belief.resolved[0, 0] and s.goals_left == 2.0
    s = apply(apply(s, PersonMoved(102.0, "E", 0, 1)), PersonActed(103.0, 0, 1, "target"))
    assert (s.acts, s.false_acts, s.targets_found, s.found, s.ended) == (2, 1, 1, ((0, 1),), False)
    assert s.goals_left == 1.0
    s = apply(s, Detonation(104.0, 2, 2))
    assert (s.detonations, s.detonated, s.ended, s.end_reason) == (1, ((2, 2),), True, "all targets resolved")
    assert s.goals_left == 0.0 and s.pmf()[2, 2] == 0.0


def test_found_and_detonated_keep_their_order() -> None:
    s = _state(expected_targets=4.0)
    s = apply(apply(s, Detonation(101.0, 3, 3)), Detonation(102.0, 1, 5))
    s = apply(apply(s, PersonActed(103.0, 0, 0, "target")), PersonMoved(104.0, "E", 0, 1))
    s = apply(s, PersonActed(105.0, 0, 1, "target"))
    assert s.detonated == ((3, 3), (1, 5)) and s.found == ((0, 0), (0, 1)) and s.ended


def test_the_game_ends_at_the_rounded_known_count_only() -> None:
    s = apply(_state(expected_targets=1.4), Detonation(101.0, 4, 4))
    assert s.ended and s.end_reason == "all targets resolved"
    s = apply(_state(expected_targets=2.0, targets_known=False), Detonation(101.0, 4, 4))
    s = apply(s, Detonation(102.0, 4, 3))
    assert not s.ended and s.goals_left == 0.0
    s = apply(apply(s, Detonation(103.0, 4, 2)), PersonActed(104.0, 0, 0, "target"))
    assert not s.ended and s.goals_left == 0.0 and s.detonations == 3  # never below zero
    s = apply(_state(expected_targets=2.6), Detonation(101.0, 4, 4))
    assert not apply(s, Detonation(102.0, 4, 3)).ended  # 2.6 rounds to 3
    assert apply(apply(s, Detonation(102.0, 4, 3)), Detonation(103.0, 4, 2)).ended


def test_a_leg_battery_item_and_link_change_only_their_vehicle() -> None:
    s = apply(_state(), LegAssigned(101.0, 2, ((4, 1), (3, 1))))
    assert s.vehicles == {1: VehicleStatus(), 2: VehicleStatus(leg=((4, 1), (3, 1)))}
    s = apply(s, ItemReached(102.0, 2, 1))
    assert s.vehicles[2].last_item_reached == 1 and s.vehicles[2].leg == ((4, 1), (3, 1))
    s = apply(s, BatteryStatus(103.0, 1, 87, 15.9))
    assert s.vehicles[1].battery_pct == 87.0 and isinstance(s.vehicles[1].battery_pct, float)
    assert apply(s, BatteryStatus(104.0, 1, None, None)).vehicles[1].battery_pct is None
    s = apply(s, LinkStateChanged(105.0, 1, "up"))
    assert s.vehicles[1] == VehicleStatus(link="up", battery_pct=87.0) and s.vehicles[2].link == "connecting"


def test_the_operator_pauses_resumes_and_sets_the_condition() -> None:
    s = apply(_state(), OperatorCommand(101.0, "pause"))
    assert s.paused and apply(s, OperatorCommand(102.0, "pause")).paused
    assert (
        apply(s, OperatorCommand(102.0, "resume")).paused is False
    )  # not None: the views compare it with the last state
    for condition in ("arrow", "heatmap", "combined"):
        assert (
            apply(_state(condition="arrow"), OperatorCommand(101.0, "set_condition", condition)).condition
            == condition
        )
    s = apply(_state(), MissionEnded(101.0, "all found"))
    assert (s.ended, s.end_reason) == (True, "all found")
    assert apply(_state(), MissionEnded(101.0)).end_reason == "operator"
    s0 = _state()
    assert (
        dataclasses.replace(apply(s0, GuidancePlanned(101.0)), t_s=100.0, n_events=1) == s0
    )  # changes nothing


# -- the refusals, word for word ------------------------------------------------------------------------------
ENDED = "expected a running mission, got one that ended (operator)"


@pytest.mark.parametrize(
    "event, message",
    [
        (Reading(1.0, -1, 0, True), "Reading: expected a cell on the 5x9 grid, got (-1, 0)"),
        (Reading(1.0, 0, 9, True), "Reading: expected a cell on the 5x9 grid, got (0, 9)"),
        (Reading(1.0, 0, -1, True), "Reading: expected a cell on the 5x9 grid, got (0, -1)"),
        (Reading(1.0, 1.0, 0, True), "Reading: expected a cell on the 5x9 grid, got (1.0, 0)"),  # type: ignore[arg-type]
        (Reading(1.0, 0, 1.0, True), "Reading: expected a cell on the 5x9 grid, got (0, 1.0)"),  # type: ignore[arg-type]
        (PersonMoved(1.0, "X", 0, 1), "PersonMoved: expected a direction N/S/E/W, got 'X'"),  # type: ignore[arg-type]
        (PersonMoved(1.0, "E", 0, 2), "PersonMoved: expected E from (0, 0) to reach (0, 1), got (0, 2)"),
        (PersonMoved(1.0, "S", 0, 0), "PersonMoved: expected S from (0, 0) to reach (1, 0), got (0, 0)"),
        (PersonMoved(1.0, "N", -1, 0), "PersonMoved: expected a cell on the 5x9 grid, got (-1, 0)"),
        (PersonMoved(1.0, "W", 0, -1), "PersonMoved: expected a cell on the 5x9 grid, got (0, -1)"),
        (PersonActed(1.0, 3, 3, "target"), "PersonActed: expected the person's cell (0, 0), got (3, 3)"),
        (PersonActed(1.0, 0, 0, "found"), "PersonActed: expected outcome 'target' or 'empty', got 'found'"),  # type: ignore[arg-type]
        (Detonation(1.0, 5, 0), "Detonation: expected a cell on the 5x9 grid, got (5, 0)"),
        (DroneMoved(1.0, 9, 0, 0), "DroneMoved: expected one of drones [1, 2], got 9"),
        (DroneMoved(1.0, 1, 0, 9), "DroneMoved: expected a cell on the 5x9 grid, got (0, 9)"),
        (LegAssigned(1.0, 3, ((0, 0),)), "LegAssigned: expected one of drones [1, 2], got 3"),
        (LegAssigned(1.0, 1, ((0, 0), (5, 5))), "LegAssigned: expected a cell on the 5x9 grid, got (5, 5)"),
        (ItemReached(1.0, 3, 0), "ItemReached: expected one of drones [1, 2], got 3"),
        (BatteryStatus(1.0, 3, 50.0, None), "BatteryStatus: expected one of drones [1, 2], got 3"),
        (LinkStateChanged(1.0, 3, "up"), "LinkStateChanged: expected one of drones [1, 2], got 3"),
        (
            OperatorCommand(1.0, "set_condition", "hologram"),
            "set_condition: expected arrow, heatmap or combined, got 'hologram'",
        ),
        (
            OperatorCommand(1.0, "set_condition"),
            "set_condition: expected arrow, heatmap or combined, got None",
        ),
        (
            OperatorCommand(1.0, "stop"),
            "OperatorCommand: expected pause, resume or set_condition, got 'stop'",
        ),
        (
            MissionCreated(1.0, _created().config),
            "MissionCreated: expected it only as the first event of a mission",
        ),
        (object(), "expected a mission event, got object"),
    ],
)
def test_an_event_that_does_not_fit_is_refused_in_words_and_changes_nothing(
    event: object, message: str
) -> None:
    s = _state()
    assert _refusal(s, event) == message


def test_a_resolved_cell_cannot_be_acted_on_or_detonate_again() -> None:
    s = apply(_state(), PersonActed(1.0, 0, 0, "empty"))
    assert _refusal(s, PersonActed(2.0, 0, 0, "empty")) == (
        "PersonActed: expected an unresolved cell, got (0, 0) already resolved"
    )
    assert (
        _refusal(s, Detonation(2.0, 0, 0))
        == "Detonation: expected an unresolved cell, got (0, 0) already resolved"
    )


def test_no_person_no_move() -> None:
    s = dataclasses.replace(_state(), person=None)
    assert _refusal(s, PersonMoved(1.0, "S", 1, 0)) == "PersonMoved: expected a person on the grid, got none"


def test_the_person_does_not_walk_into_a_wall() -> None:
    s = _walled()
    assert _refusal(s, PersonMoved(1.0, "E", 0, 2)) == (
        "PersonMoved: expected an open cell, got (0, 2) (outside the search area)"
    )
    s = apply(s, PersonMoved(1.0, "W", 0, 0))
    assert (
        _refusal(s, PersonMoved(2.0, "S", 1, 0))
        == "PersonMoved: expected an open cell, got (1, 0) (in a no-go zone)"
    )
    assert apply(s, PersonMoved(2.0, "E", 0, 1)).person == (0, 1)


@pytest.mark.parametrize(
    "event, what",
    [
        (PersonMoved(2.0, "S", 1, 0), "PersonMoved"),
        (PersonActed(2.0, 0, 0, "empty"), "PersonActed"),
        (Detonation(2.0, 3, 3), "Detonation"),
        (LegAssigned(2.0, 1, ((0, 0),)), "LegAssigned"),
        (GuidancePlanned(2.0), "GuidancePlanned"),
        (OperatorCommand(2.0, "resume"), "OperatorCommand"),
        (MissionEnded(2.0, "again"), "MissionEnded"),
        (Reading(2.0, 0, 0, True, source="http"), "Reading"),
    ],
)
def test_an_ended_mission_refuses_what_would_change_the_game(event: object, what: str) -> None:
    ended = apply(_state(), MissionEnded(1.0, "operator"))
    assert _refusal(ended, event) == f"{what}: {ENDED}"


def test_a_detonation_off_the_grid_is_refused_before_the_end_check_and_a_running_check() -> None:
    ended = apply(_state(), MissionEnded(1.0, "operator"))
    assert _refusal(ended, Detonation(2.0, 5, 0)) == f"Detonation: {ENDED}"
    assert _refusal(ended, PersonActed(2.0, 3, 3, "empty")) == f"PersonActed: {ENDED}"


# -- folding with the contradiction check ---------------------------------------------------------------------
def test_fold_flagging_flags_only_readings_that_contradict_a_proof_of_a_perfect_sensor() -> None:
    cfg = MissionConfig(mission_id="perfect", grid=STUDY_GRID, sensor=SensorModel(0.0, 0.0))
    state = initial_state(MissionCreated(0.0, cfg))
    events = [
        Reading(1.0, 2, 3, False),
        PersonMoved(1.5, "S", 1, 0),
        Reading(2.0, 2, 3, True),
        Reading(2.5, 1, 1, True),
    ]
    after, out = fold_flagging(state, events)
    assert out == [events[0], events[1], dataclasses.replace(events[2], contradicts=True), events[3]]
    assert (after.readings, after.contradictions, after.person, after.n_events) == (3, 1, (1, 0), 5)
    assert after.pmf()[2, 3] < 1e-300 and after.pmf()[1, 1] == 1.0  # the flagged reading is not weighed
    noisy, out = fold_flagging(_state(), events[:1] + events[2:])
    assert [e.contradicts for e in out] == [False, False, False]  # type: ignore[union-attr]
    assert noisy.contradictions == 0 and noisy.readings == 3


def _walled_config(**kw: object) -> MissionConfig:
    walled = _walled()
    assert walled.config.scenario is not None
    return MissionConfig.for_scenario("w", walled.config.scenario, **kw)


def test_an_explicit_prior_or_a_prior_layer_leaves_the_walls_of_the_area_resolved() -> None:
    from mission.prior import PriorLayer

    prior = np.full(STUDY_GRID.shape, 0.1)
    s = initial_state(MissionCreated(0.0, _walled_config(prior=tuple(map(tuple, prior.tolist())))))
    assert s.belief.resolved.sum() == 2 and s.belief.resolved[0, 2] and s.belief.resolved[1, 0]
    assert s.pmf()[0, 2] == 0.0 and s.pmf()[1, 0] == 0.0 and s.pmf()[3, 3] == pytest.approx(0.1)
    lat, lon = STUDY_GRID.origin_lat_deg - 2.5 * 4.0 / 111_320, STUDY_GRID.origin_lon_deg + 6.5 * 4.0 / 75_000
    lkp = PriorLayer.parse(
        {"kind": "lkp", "lat_deg": lat, "lon_deg": lon, "rings_m": [6, 30], "percentiles": [50, 95]}
    )
    s = initial_state(MissionCreated(0.0, _walled_config(prior_layer=lkp)))
    assert s.belief.resolved.sum() == 2 and s.pmf()[0, 2] == 0.0 and s.pmf()[1, 0] == 0.0
    assert s.pmf().sum() == pytest.approx(2.0)
