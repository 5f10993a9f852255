"""The leg controller's exact behaviour, as the operator and the vehicle see it: which upload a leg is on and
what its items number, what counts as a waypoint reached, when a leg is flown, retried, timed out or released,
what a turn hands on to the log, and a vehicle's standing (lost, rebooted, disarmed, released).

Each test drives :class:`api.vehicle_control.TurnControl` or :class:`~api.vehicle_control.Leg` the way the
adapter and the pilot do and checks every field the adapter reads."""

from __future__ import annotations

import pytest

from api.vehicle_control import (
    OPEN,
    FlyLeg,
    Leg,
    LegState,
    LegStateError,
    Release,
    SubmitBatch,
    TurnControl,
    leg_events,
)
from api.vehicle_standing import VehicleStanding
from mission.events import DroneMoved, ItemReached

ROW = ((0, 0), (0, 1), (0, 2), (0, 3))  # a four-cell leg


def started(leg: Leg, first_seq: int, n_items: int) -> Leg:
    """The pilot's attempt: retry, upload the rest as items ``first_seq ...`` of ``n_items``, verified, started."""
    leg.retry()
    leg.begin_upload(first_seq, n_items)
    leg.uploaded()
    return leg


def reached_seqs(leg: Leg) -> list[tuple[float, int]]:
    return [(e.t_s, e.seq) for e in leg.events if isinstance(e, ItemReached)]


# -- a leg ----------------------------------------------------------------------------------------------------
def test_a_new_leg_is_owed_with_nothing_uploaded_or_reached() -> None:
    leg = Leg(4, ROW)
    assert (leg.drone_id, leg.cells, leg.resumed, leg.state) == (4, ROW, False, LegState.PENDING)
    assert (leg.reached, leg.offset, leg.first_seq, leg.n_items, leg.generation, leg.uploads) == (-1, 0, 0, 0, 0, 0)
    assert leg.events == [] and leg.rest == ROW
    assert leg.to_dict() == {"cells": [[0, 0], [0, 1], [0, 2], [0, 3]], "reached": -1, "done": False,
                             "timed_out": False, "uploads": 0}


@pytest.mark.parametrize(("state", "is_open", "done", "timed_out", "is_started"), [
    (LegState.PENDING, True, False, False, False),
    (LegState.UPLOADING, True, False, False, False),
    (LegState.STARTING, True, False, False, True),
    (LegState.FLYING, True, False, False, True),
    (LegState.DONE, False, True, False, False),
    (LegState.TIMED_OUT, False, False, True, False),
    (LegState.RELEASED, False, True, True, False),
])
def test_each_state_says_whether_the_leg_is_open_done_timed_out_or_started(
        state: LegState, is_open: bool, done: bool, timed_out: bool, is_started: bool) -> None:
    leg = Leg(1, ROW, state=state)
    assert (leg.open, leg.done, leg.timed_out, leg.started) == (is_open, done, timed_out, is_started)
    assert (state in OPEN) == is_open
    assert leg.to_dict()["done"] is done and leg.to_dict()["timed_out"] is timed_out


def test_the_states_are_stored_by_these_names() -> None:
    assert {s.name: s.value for s in LegState} == {
        "PENDING": "pending", "UPLOADING": "uploading", "STARTING": "starting", "FLYING": "flying",
        "DONE": "done", "TIMED_OUT": "timed_out", "RELEASED": "released"}


@pytest.mark.parametrize(("state", "step", "words"), [
    (LegState.DONE, "retry", "drone 7: cannot retry a leg: expected FLYING/PENDING/STARTING/UPLOADING, got DONE"),
    (LegState.TIMED_OUT, "finish",
     "drone 7: cannot finish a leg: expected FLYING/PENDING/STARTING/UPLOADING, got TIMED_OUT"),
    (LegState.STARTING, "begin_upload", "drone 7: cannot upload a leg: expected PENDING, got STARTING"),
    (LegState.PENDING, "uploaded", "drone 7: cannot start a leg: expected UPLOADING, got PENDING"),
    (LegState.FLYING, "uploaded", "drone 7: cannot start a leg: expected UPLOADING, got FLYING"),
])
def test_an_illegal_step_is_refused_word_for_word_and_changes_nothing(state: LegState, step: str, words: str
                                                                       ) -> None:
    leg = Leg(7, ROW, state=state)
    with pytest.raises(LegStateError) as err:
        if step == "begin_upload":
            leg.begin_upload(1, 5)
        else:
            getattr(leg, step)()
    assert str(err.value) == words
    assert err.value.drone_id == 7 and err.value.got is state
    expected = {"retry": OPEN, "finish": OPEN, "begin_upload": {LegState.PENDING},
                "uploaded": {LegState.UPLOADING}}[step]
    assert err.value.expected == frozenset(expected) and isinstance(err.value.expected, frozenset)
    assert isinstance(err.value, RuntimeError)
    assert leg.state is state and (leg.generation, leg.uploads, leg.first_seq, leg.n_items) == (0, 0, 0, 0)


def test_each_upload_numbers_the_rest_of_the_leg_from_its_first_item() -> None:
    leg = Leg(1, ROW)
    leg.retry()  # a first attempt: from PENDING to PENDING
    assert leg.state is LegState.PENDING
    leg.begin_upload(1, 5)  # item 0 is home: waypoints 1 to 4 are the four cells
    assert (leg.state, leg.generation, leg.offset, leg.first_seq, leg.n_items) == (LegState.UPLOADING, 1, 0, 1, 5)
    assert leg.uploads == 0 and leg.last_seq == 4
    assert [leg.index_of(s) for s in range(-1, 7)] == [None, None, 0, 1, 2, 3, None, None]
    leg.uploaded()
    assert leg.state is LegState.STARTING and leg.uploads == 1
    leg.note_reached(2, 10.0)  # over the second cell
    assert leg.reached == 1 and leg.rest == ROW[2:]
    # lost; the next attempt uploads the last two cells as items 3 and 4 of five
    leg.retry()
    assert leg.state is LegState.PENDING and leg.reached == 1 and leg.uploads == 1
    leg.begin_upload(3, 5)
    assert (leg.generation, leg.offset, leg.first_seq, leg.n_items, leg.last_seq) == (2, 2, 3, 5, 4)
    assert [leg.index_of(s) for s in range(1, 7)] == [None, None, 2, 3, None, None]
    leg.uploaded()
    assert leg.uploads == 2 and leg.to_dict()["uploads"] == 2
    # and once more, the last cell alone as item 1 of two
    leg.note_reached(3, 11.0)
    started(leg, 1, 2)
    assert (leg.generation, leg.offset, leg.first_seq, leg.n_items, leg.last_seq, leg.uploads) == (3, 3, 1, 2, 1, 3)
    assert [leg.index_of(s) for s in range(3)] == [None, 3, None]
    leg.note_reached(1, 12.0)
    assert leg.state is LegState.DONE and reached_seqs(leg) == [(10.0, 2), (11.0, 3), (12.0, 1)]


def test_a_waypoint_counts_once_per_upload_and_only_while_the_upload_is_started() -> None:
    leg = Leg(2, ROW)
    leg.retry()
    leg.begin_upload(1, 5)
    leg.note_reached(1, 1.0)  # uploading: the vehicle still flies its old mission
    assert leg.reached == -1 and leg.events == [] and leg.state is LegState.UPLOADING
    leg.uploaded()
    leg.note_reached(0, 2.0)  # home, not a waypoint of the leg
    leg.note_reached(5, 2.0)  # past the last waypoint
    assert leg.state is LegState.STARTING and leg.events == []
    leg.note_reached(1, 3.0)
    assert leg.state is LegState.FLYING and leg.reached == 0
    assert leg.events == [ItemReached(3.0, 2, 1)]
    leg.note_reached(1, 3.5)  # said again
    assert leg.events == [ItemReached(3.0, 2, 1)]
    leg.retry()  # pending again: what it says now is about no upload of this leg
    leg.note_reached(2, 4.0)
    assert leg.reached == 0 and len(leg.events) == 1 and leg.state is LegState.PENDING


def test_waypoints_reached_out_of_order_never_move_the_leg_back() -> None:
    leg = started(Leg(3, ROW), 1, 5)
    leg.note_reached(3, 1.0)  # the third cell (the messages for 1 and 2 were lost)
    assert leg.reached == 2 and leg.rest == ROW[3:]
    leg.note_reached(1, 2.0)  # a late one
    assert leg.reached == 2 and leg.state is LegState.FLYING
    assert reached_seqs(leg) == [(1.0, 3), (2.0, 1)]
    leg.note_reached(4, 3.0)  # the last cell
    assert leg.state is LegState.DONE and leg.reached == 3 and not leg.open
    leg.note_reached(2, 4.0)  # flown: nothing more counts
    assert reached_seqs(leg) == [(1.0, 3), (2.0, 1), (3.0, 4)]


def test_the_last_waypoint_alone_flies_the_leg() -> None:
    leg = started(Leg(3, ROW), 1, 5)
    leg.note_reached(4, 1.0)
    assert leg.state is LegState.DONE and leg.reached == 3 and reached_seqs(leg) == [(1.0, 4)]


def test_the_second_last_waypoint_does_not_fly_the_leg() -> None:
    leg = started(Leg(3, ROW), 1, 5)
    leg.note_reached(3, 1.0)
    assert leg.state is LegState.FLYING and leg.open


def test_progress_active_at_an_item_reaches_the_waypoints_before_it() -> None:
    leg = started(Leg(5, ROW), 1, 5)
    leg.note_progress(3, 5, active=True, complete=False, here=None, t_s=7.0)
    assert leg.state is LegState.FLYING and leg.reached == 1
    assert leg.events == [ItemReached(7.0, 5, 1), ItemReached(7.0, 5, 2)]
    leg.note_progress(3, 5, active=True, complete=False, here=None, t_s=8.0)  # the same again
    assert len(leg.events) == 2
    leg.note_progress(5, 5, active=True, complete=False, here=None, t_s=9.0)  # past the last item
    assert leg.state is LegState.DONE and [s for _, s in reached_seqs(leg)] == [1, 2, 3, 4]


def test_progress_for_another_mission_or_before_the_start_is_ignored() -> None:
    leg = Leg(5, ROW)
    leg.retry()
    leg.begin_upload(1, 5)
    leg.note_progress(3, 5, active=True, complete=False, here=None, t_s=1.0)  # still uploading
    assert leg.state is LegState.UPLOADING and leg.events == []
    leg.uploaded()
    for total in (4, 6):  # not this upload's item count
        leg.note_progress(3, total, active=True, complete=False, here=None, t_s=2.0)
        leg.note_progress(3, total, active=False, complete=True, here=ROW[-1], t_s=2.0)
    assert leg.state is LegState.STARTING and leg.events == []
    leg.note_progress(3, 5, active=False, complete=False, here=ROW[-1], t_s=3.0)  # neither active nor complete
    assert leg.state is LegState.STARTING and leg.events == []


def test_complete_over_the_last_cell_reaches_every_waypoint_of_the_upload() -> None:
    leg = started(Leg(6, ROW), 1, 5)
    leg.note_reached(2, 1.0)
    leg.retry()
    leg.begin_upload(1, 3)  # the rest, (0, 2) and (0, 3), as items 1 and 2
    leg.uploaded()
    leg.note_progress(2, 3, active=False, complete=True, here=(0, 3), t_s=5.0)
    assert leg.state is LegState.DONE and leg.reached == 3
    assert reached_seqs(leg) == [(1.0, 2), (5.0, 1), (5.0, 2)]


def test_complete_elsewhere_waits_for_the_position_only_once_the_vehicle_flew_this_upload() -> None:
    # flew this upload (active at one of its waypoints), then complete before the position over the end
    leg = started(Leg(1, ROW), 1, 5)
    leg.note_progress(1, 5, active=True, complete=False, here=None, t_s=1.0)
    assert leg.events == [] and leg.state is LegState.FLYING  # active at the first: nothing reached yet
    leg.note_progress(4, 5, active=False, complete=True, here=(0, 1), t_s=2.0)
    assert leg.open
    leg.note_position((0, 2), 3.0)
    assert leg.open
    leg.note_position(ROW[-1], 4.0)
    assert leg.state is LegState.DONE and reached_seqs(leg) == [(4.0, 1), (4.0, 2), (4.0, 3), (4.0, 4)]


def test_active_at_home_is_not_flying_the_upload() -> None:
    """MISSION_CURRENT 0 (home, not a waypoint of the leg): a complete report after it is not this upload's."""
    leg = started(Leg(1, ROW), 1, 5)
    leg.note_progress(0, 5, active=True, complete=False, here=None, t_s=1.0)
    assert leg.state is LegState.FLYING and leg.events == []
    leg.note_progress(4, 5, active=False, complete=True, here=(0, 1), t_s=2.0)
    leg.note_position(ROW[-1], 3.0)
    assert leg.open and leg.events == []


def test_a_complete_report_about_an_earlier_upload_is_not_taken_for_the_new_one() -> None:
    leg = started(Leg(1, ROW), 1, 5)
    leg.note_reached(1, 1.0)  # it flew upload 1
    leg.retry()
    leg.begin_upload(1, 4)  # upload 2: the three cells left
    leg.uploaded()
    leg.note_progress(3, 4, active=False, complete=True, here=(0, 0), t_s=2.0)  # not shown flying upload 2 yet
    leg.note_position(ROW[-1], 3.0)
    assert leg.open and reached_seqs(leg) == [(1.0, 1)]


def test_a_complete_report_is_forgotten_by_the_next_upload() -> None:
    leg = started(Leg(1, ROW), 1, 5)
    leg.note_reached(1, 1.0)
    leg.note_progress(4, 5, active=False, complete=True, here=(0, 1), t_s=2.0)  # waits for the position
    leg.retry()
    leg.note_position(ROW[-1], 2.5)  # no upload started: nothing is about this leg
    assert leg.open and leg.state is LegState.PENDING
    started(leg, 1, 4)
    leg.note_position(ROW[-1], 3.0)  # the new upload was never reported complete
    assert leg.open and leg.reached == 0


def test_a_leg_of_no_cells_reported_complete_is_left_as_it_is() -> None:
    leg = Leg(1, (), state=LegState.STARTING)
    leg.note_progress(1, 0, active=False, complete=True, here=None, t_s=1.0)
    leg.note_position(None, 1.0)
    assert leg.events == [] and leg.reached == -1


def test_a_resumed_leg_skips_to_the_last_visit_of_the_cell_the_vehicle_is_over() -> None:
    cells = ((0, 0), (0, 1), (0, 0), (0, 2))  # a leg that passes (0, 0) twice
    leg = Leg(1, cells, resumed=True)
    assert leg.skip_to((0, 0), 5, 1.0)
    assert leg.reached == 2 and leg.rest == ((0, 2),) and leg.events == []
    assert not leg.skip_to((0, 1), 5, 2.0) and leg.reached == 2  # already behind it
    assert not leg.skip_to(None, 5, 2.0) and leg.reached == 2
    assert leg.skip_to((0, 2), None, 3.0)  # over the end, but no current item known: nothing to report
    assert leg.reached == 3 and leg.rest == () and leg.events == []


def test_a_resumed_leg_over_its_end_reports_the_vehicles_current_item() -> None:
    leg = Leg(2, ROW, resumed=True)
    assert leg.skip_to(ROW[-1], 4, 9.0)
    assert leg.events == [ItemReached(9.0, 2, 4)] and leg.reached == 3
    leg2 = Leg(2, ROW, resumed=True)
    assert leg2.skip_to(ROW[-2], 3, 9.0) and leg2.events == []  # not the end: the pilot flies the rest


# -- commands and what a turn hands on ------------------------------------------------------------------------
def test_the_commands_hold_what_the_adapter_reads() -> None:
    leg = Leg(1, ROW)
    assert (FlyLeg(1, leg).drone_id, FlyLeg(1, leg).leg) == (1, leg)
    assert (Release(2, "why").drone_id, Release(2, "why").reason) == (2, "why")
    batch = SubmitBatch((leg,), "legs")
    assert (batch.legs, batch.plan, batch.turn_over, batch.next_leg, batch.timed_out) == ((leg,), "legs", False,
                                                                                          None, ())


def test_leg_events_give_a_flown_legs_last_cell_only_when_the_mission_has_not_seen_it() -> None:
    flown = started(Leg(1, ROW), 1, 5)
    flown.note_reached(4, 2.0)
    seen = started(Leg(2, ((1, 1), (1, 2))), 1, 3)
    seen.note_reached(2, 3.0)
    late = started(Leg(3, ((2, 2), (2, 3))), 1, 3)
    late.note_reached(1, 4.0)
    late.state = LegState.TIMED_OUT
    released = Leg(4, ((3, 3),), state=LegState.RELEASED)
    empty = Leg(5, (), state=LegState.DONE)
    out = leg_events([flown, seen, late, released, empty], {1: (0, 2), 2: (1, 2), 4: (0, 0)}, 9.0)
    assert out == [DroneMoved(9.0, 1, 0, 3), ItemReached(2.0, 1, 4), ItemReached(3.0, 2, 2), ItemReached(4.0, 3, 1)]
    assert all(leg.events == [] for leg in (flown, seen, late, released, empty))


# -- turns ----------------------------------------------------------------------------------------------------
def test_a_new_controller_waits_for_the_person() -> None:
    control = TurnControl("turns", [3, 1, 2], leg_timeout_s=30.0)
    assert control.drones == (1, 2, 3) and control.pacing == "turns" and control.leg_timeout_s == 30.0
    assert (control.phase, control.turns, control.legs, control.queued, control.deadline_s) == ("person", 0, {},
                                                                                                 False, None)
    assert control.stats == {} and control.tick(1e9) == []
    assert control.current(1) is None and control.vehicle_back(1) == []
    assert control.reached(1, 1, 1.0) == [] and control.position(1, (0, 0), 1.0) == []
    assert control.progress(1, 1, 2, active=True, complete=False, here=None, t_s=1.0) == []


def test_a_turn_flies_the_drones_in_id_order_and_counts_into_the_stats_it_was_given() -> None:
    stats = {"turns": 5, "legs": 10, "other": 1}
    control = TurnControl("turns", [3, 1, 2], leg_timeout_s=30.0, stats=stats)
    out = control.plan("legs", {2: [(0, 2)], 3: [(0, 3)], 1: [(0, 1)]}, now_s=50.0)
    assert [(type(c), c.drone_id) for c in out] == [(FlyLeg, 1), (FlyLeg, 2), (FlyLeg, 3)]
    assert all(isinstance(c, FlyLeg) and c.leg is control.legs[c.drone_id] for c in out)
    assert all(leg.state is LegState.PENDING and not leg.resumed for leg in control.legs.values())
    assert control.stats is stats and stats == {"turns": 6, "legs": 13, "other": 1}
    assert control.phase == "drones" and control.turns == 1 and control.deadline_s == 80.0


def test_a_controller_without_stats_counts_into_its_own() -> None:
    control = TurnControl("turns", [1, 2], leg_timeout_s=30.0)
    control.plan("legs", {1: [(0, 1)]}, now_s=0.0)
    assert control.stats == {"turns": 1, "legs": 2}


def test_a_guidance_plan_starts_no_turn() -> None:
    control = TurnControl("turns", [1], leg_timeout_s=30.0)
    assert control.plan("guidance", {1: [(0, 1)]}, now_s=0.0) == []
    assert control.phase == "person" and control.turns == 0 and control.legs == {} and not control.queued


def test_a_turn_waits_for_every_leg_then_ends_with_the_guidance_plan() -> None:
    control = TurnControl("turns", [1, 2], leg_timeout_s=30.0)
    a, b = (c.leg for c in control.plan("legs", {1: [(0, 1)], 2: [(1, 1)]}, now_s=0.0) if isinstance(c, FlyLeg))
    started(a, 1, 2)
    assert control.flown(b) == [] and b.state is LegState.DONE  # the pilot found nothing left of b to fly
    assert control.phase == "drones"
    (end,) = control.reached(1, 1, 1.0)
    assert end == SubmitBatch((a, b), "guidance", turn_over=True, timed_out=())
    assert control.phase == "drones" and control.deadline_s == 30.0  # until the batch is stored
    assert control.tick(100.0) == [] and control.flown(a) == []  # over once
    control.turn_stored()
    assert control.phase == "person" and control.deadline_s is None


def test_a_turn_times_out_every_open_leg_at_its_deadline() -> None:
    stats: dict[str, int] = {}
    control = TurnControl("turns", [1, 2, 3], leg_timeout_s=30.0, stats=stats)
    control.plan("legs", {1: [(0, 1)], 2: [(1, 1)], 3: [(2, 2)]}, now_s=10.0)
    started(control.legs[2], 1, 2)
    control.reached(2, 1, 11.0)
    started(control.legs[3], 1, 2)
    assert control.tick(39.99) == []
    (end,) = control.tick(40.0)
    assert isinstance(end, SubmitBatch) and end.plan == "guidance" and end.turn_over and end.timed_out == (1, 3)
    assert [leg.state for leg in end.legs] == [LegState.TIMED_OUT, LegState.DONE, LegState.TIMED_OUT]
    assert stats == {"turns": 1, "legs": 3, "leg_timeouts": 2}
    assert control.tick(41.0) == [] and stats["leg_timeouts"] == 2
    assert control.vehicle_back(1) == [] and control.current(3) is None


def test_an_action_during_the_flight_is_planned_after_the_turn_once() -> None:
    control = TurnControl("turns", [1], leg_timeout_s=30.0)
    (fly,) = control.plan("legs", {1: [(0, 1)]}, now_s=0.0)
    assert control.plan("legs", {1: [(5, 5)]}, now_s=1.0) == [] and control.queued
    assert control.plan("legs", {1: [(6, 6)]}, now_s=2.0) == [] and control.queued  # two actions: one turn
    assert control.turns == 1 and isinstance(fly, FlyLeg) and control.legs[1] is fly.leg
    (end,) = control.tick(30.0)
    assert end == SubmitBatch((fly.leg,), "legs", turn_over=True, timed_out=(1,))
    assert control.phase == "person" and not control.queued
    control.plan("legs", {1: [(6, 6)]}, now_s=31.0)
    (end2,) = control.tick(61.0)
    assert end2.plan == "guidance" and control.turns == 2  # nothing queued this time


def test_a_turn_with_every_vehicle_unavailable_ends_at_once_without_a_flight() -> None:
    stats: dict[str, int] = {}
    control = TurnControl("turns", [1, 2], leg_timeout_s=30.0, stats=stats)
    out = control.plan("legs", {1: [(0, 1)], 2: [(1, 1)]}, unavailable=[2, 1], now_s=0.0)
    (end,) = out
    assert isinstance(end, SubmitBatch) and end.plan == "guidance" and end.timed_out == ()
    assert [leg.state for leg in end.legs] == [LegState.RELEASED, LegState.RELEASED]
    assert stats == {"turns": 1, "legs": 2}  # released before the turn: not counted as released by it


def test_a_vehicle_released_during_the_turn_is_counted_and_the_others_still_fly() -> None:
    stats: dict[str, int] = {}
    control = TurnControl("turns", [1, 2], leg_timeout_s=30.0, stats=stats)
    control.plan("legs", {1: [(0, 1)], 2: [(1, 1)]}, now_s=0.0)
    assert control.cannot_fly(control.legs[1], "no GPS") == [Release(1, "no GPS")]
    assert control.legs[1].state is LegState.RELEASED and control.phase == "drones"
    assert control.cannot_fly(control.legs[1], "no GPS") == [] and stats["released"] == 1
    assert control.vehicle_back(2) == [FlyLeg(2, control.legs[2])]
    release, end = control.cannot_fly(control.legs[2], "battery")
    assert release == Release(2, "battery") and isinstance(end, SubmitBatch) and stats["released"] == 2


def test_an_earlier_turns_leg_ending_late_does_not_end_the_turn_again() -> None:
    """A turn started over an open one (resumed after a restart): the old turn's legs are no longer waited for."""
    control = TurnControl("turns", [1], leg_timeout_s=30.0)
    (fly,) = control.plan("legs", {1: [(0, 1)]}, now_s=0.0)
    assert isinstance(fly, FlyLeg)
    (end,) = control.start_turn({}, now_s=1.0, resumed=True)
    assert isinstance(end, SubmitBatch) and control.turns == 2
    assert control.flown(fly.leg) == [] and fly.leg.state is LegState.DONE
    assert control.cannot_fly(Leg(1, ROW), "old") == [Release(1, "old")]


def test_a_resumed_turn_marks_its_legs_resumed() -> None:
    control = TurnControl("turns", [1, 2], leg_timeout_s=30.0)
    out = control.start_turn({1: [(0, 1)], 2: [(1, 1)]}, now_s=0.0, resumed=True)
    assert [c.leg.resumed for c in out if isinstance(c, FlyLeg)] == [True, True]


def test_a_position_over_the_end_of_an_upload_reported_complete_ends_the_turn() -> None:
    control = TurnControl("turns", [1], leg_timeout_s=30.0)
    (fly,) = control.plan("legs", {1: ROW}, now_s=0.0)
    assert isinstance(fly, FlyLeg)
    leg = started(fly.leg, 1, 5)
    assert control.reached(1, 1, 1.0) == []
    assert control.progress(1, 4, 5, active=False, complete=True, here=(0, 1), t_s=2.0) == []
    assert control.position(1, (0, 2), 2.5) == [] and leg.open
    assert control.position(1, ROW[-1], 3.0) == [SubmitBatch((leg,), "guidance", turn_over=True)]
    assert leg.events == [ItemReached(1.0, 1, 1), ItemReached(3.0, 1, 2), ItemReached(3.0, 1, 3),
                          ItemReached(3.0, 1, 4)]
    assert control.position(1, ROW[-1], 4.0) == []  # flown: nothing more


def test_what_a_vehicle_says_mid_leg_hands_nothing_on_and_its_progress_is_timed_as_it_came() -> None:
    control = TurnControl("live", [1], leg_timeout_s=30.0)
    (fly,) = control.plan("legs", {1: ROW}, now_s=0.0)
    assert isinstance(fly, FlyLeg)
    leg = started(fly.leg, 1, 5)
    assert control.reached(1, 1, 1.0) == []
    assert control.progress(1, 3, 5, active=True, complete=False, here=None, t_s=2.0) == []
    assert control.position(1, (0, 2), 2.5) == []
    for did in (2, 9):  # no leg: nothing to say it about
        assert control.reached(did, 1, 3.0) == [] and control.position(did, (0, 0), 3.0) == []
        assert control.progress(did, 1, 5, active=True, complete=False, here=None, t_s=3.0) == []
    assert leg.events == [ItemReached(1.0, 1, 1), ItemReached(2.0, 1, 2)]
    assert control.progress(1, 4, 5, active=False, complete=True, here=ROW[-1], t_s=4.0) == [
        SubmitBatch((leg,), "legs", next_leg=1)]
    assert leg.events[2:] == [ItemReached(4.0, 1, 3), ItemReached(4.0, 1, 4)]


# -- live legs ------------------------------------------------------------------------------------------------
def test_live_a_plan_gives_a_leg_only_to_drones_without_one() -> None:
    stats: dict[str, int] = {}
    control = TurnControl("live", [2, 1], leg_timeout_s=30.0, stats=stats)
    out = control.plan("guidance", {1: [(0, 1)], 2: []}, now_s=0.0)  # live: any plan's legs fly
    assert [(type(c), c.drone_id) for c in out] == [(FlyLeg, 1)] and 2 not in control.legs
    assert control.phase == "person" and control.turns == 0 and control.deadline_s is None
    assert control.plan("legs", {1: [(5, 5)], 2: [(1, 1)]}, now_s=1.0) == [FlyLeg(2, control.legs[2])]
    assert control.legs[1].cells == ((0, 1),) and stats == {"legs": 2}
    assert control.tick(1e9) == []  # no deadline in live legs


def test_live_an_unavailable_drones_leg_ends_at_once_and_it_gets_no_next_leg() -> None:
    control = TurnControl("live", [1], leg_timeout_s=30.0)
    (end,) = control.plan("legs", {1: [(0, 1)]}, unavailable={1}, now_s=0.0)
    leg = control.legs[1]
    assert end == SubmitBatch((leg,), "legs", next_leg=1) and leg.state is LegState.RELEASED
    assert control.next_leg(leg, [(0, 2)], ended=False, unavailable=[1]) == [] and 1 not in control.legs


def test_live_a_flown_leg_is_stored_alone_and_its_drone_flies_the_newest_plan_next() -> None:
    stats: dict[str, int] = {}
    control = TurnControl("live", [1, 2], leg_timeout_s=30.0, stats=stats)
    control.plan("legs", {1: [(0, 1)], 2: [(1, 1)]}, now_s=0.0)
    leg = started(control.legs[1], 1, 2)
    (end,) = control.reached(1, 1, 1.0)
    assert end == SubmitBatch((leg,), "legs", next_leg=1)
    assert control.next_leg(leg, [(0, 2)], ended=True) == [] and control.legs[1] is leg  # the mission ended
    (fly,) = control.next_leg(leg, [(0, 2)], ended=False)
    assert isinstance(fly, FlyLeg) and fly.leg is control.legs[1] and fly.leg.cells == ((0, 2),)
    assert not fly.leg.resumed and stats == {"legs": 3}
    assert control.cannot_fly(control.legs[2], "lost for good") == [
        Release(2, "lost for good"), SubmitBatch((control.legs[2],), "legs", next_leg=2)]


def test_live_after_a_restart_each_drone_resumes_its_leg_of_the_last_plan() -> None:
    control = TurnControl("live", [1, 2, 3], leg_timeout_s=30.0)
    (old,) = control.plan("legs", {1: [(0, 1)]}, now_s=0.0)
    assert isinstance(old, FlyLeg)
    out = control.resume_live({1: [(0, 1), (0, 2)], 2: [], 3: [(3, 3)]})
    assert [(c.drone_id, c.leg.cells, c.leg.resumed) for c in out if isinstance(c, FlyLeg)] == [
        (1, ((0, 1), (0, 2)), True), (3, ((3, 3),), True)]
    assert len(out) == 2 and 2 not in control.legs and control.phase == "person"
    # the leg it replaced ends with no batch: the new one is the drone's leg now
    assert control.cannot_fly(old.leg, "stale") == [Release(1, "stale")]
    assert control.flown(control.legs[1]) == [SubmitBatch((control.legs[1],), "legs", next_leg=1)]


# -- a vehicle's standing -------------------------------------------------------------------------------------
def test_a_new_vehicle_stands_free_and_uninterrupted() -> None:
    s = VehicleStanding()
    assert (s.interrupted, s.interrupted_at, s.cause, s.unavailable, s.reboots, s.losses) == (False, 0.0, None,
                                                                                              None, 0, 0)
    assert not s.only_lost
    s.link("connected", 1.0)
    s.link("connecting", 1.5)
    assert (s.interrupted, s.cause, s.losses, s.unavailable) == (False, None, 0, None)


def test_a_loss_alone_leaves_the_vehicle_its_mission() -> None:
    s = VehicleStanding()
    s.link("lost", 2.0)
    assert (s.interrupted, s.interrupted_at, s.cause, s.losses, s.only_lost) == (True, 2.0, "lost", 1, True)
    s.link("lost", 3.0)  # lost again before the pilot's attempt
    assert (s.interrupted_at, s.cause, s.losses, s.only_lost) == (3.0, "lost", 2, True)
    s.link("reconnected", 4.0)
    assert s.interrupted and s.only_lost  # until the pilot's attempt
    s.attempt()
    assert not s.interrupted and not s.only_lost and s.cause == "lost" and s.interrupted_at == 3.0


def test_a_reboot_or_disarm_during_an_outage_is_what_the_vehicle_lost() -> None:
    s = VehicleStanding()
    s.link("lost", 1.0)
    s.rebooted(2.0)
    assert (s.cause, s.interrupted_at, s.reboots, s.only_lost) == ("rebooted", 2.0, 1, False)
    s.link("lost", 3.0)  # lost again: the flight is still gone
    assert (s.cause, s.interrupted_at, s.losses, s.only_lost) == ("rebooted", 3.0, 2, False)
    s.disarmed(4.0)  # the first of the two stays the cause
    assert (s.cause, s.interrupted_at) == ("rebooted", 4.0)
    s.attempt()
    s.disarmed(5.0)
    assert (s.cause, s.interrupted, s.reboots) == ("disarmed", True, 1)
    s.rebooted(6.0)
    assert (s.cause, s.interrupted_at, s.reboots) == ("disarmed", 6.0, 2)
    s.attempt()
    s.link("lost", 7.0)  # a new interruption: its own cause
    assert (s.cause, s.only_lost) == ("lost", True)


def test_a_released_vehicle_stays_released_until_it_reboots_or_reconnects() -> None:
    s = VehicleStanding()
    s.release("it refuses to arm")
    assert s.unavailable == "it refuses to arm" and not s.interrupted
    s.link("connected", 1.0)
    s.link("lost", 2.0)
    s.disarmed(3.0)
    s.attempt()
    assert s.unavailable == "it refuses to arm"
    s.link("reconnected", 4.0)
    assert s.unavailable is None
    s.release("no GPS")
    s.rebooted(5.0)
    assert s.unavailable is None and s.reboots == 1 and s.losses == 1
