"""The vehicle turn and leg controller without sockets, tasks or clocks: inputs in, commands out."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from api.vehicle_control import (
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

LEGS = {1: [(0, 1), (0, 2)], 2: [(3, 3)]}


def flying(leg: Leg, first_seq: int = 1) -> Leg:
    """What the pilot does to a leg before the vehicle flies it: an upload of its rest, verified and started."""
    leg.retry()
    leg.begin_upload(first_seq, first_seq + len(leg.rest))
    leg.uploaded()
    return leg


def turn(stats: dict[str, int] | None = None) -> tuple[TurnControl, dict[int, Leg]]:
    control = TurnControl("turns", [1, 2], leg_timeout_s=60.0, stats=stats)
    commands = control.plan("legs", LEGS, now_s=100.0)
    assert [type(c) for c in commands] == [FlyLeg, FlyLeg]
    legs = {c.drone_id: c.leg for c in commands if isinstance(c, FlyLeg)}
    assert {did: list(leg.cells) for did, leg in legs.items()} == LEGS
    for leg in legs.values():
        flying(leg)
    return control, legs


def test_a_turn_flies_every_drones_leg_and_ends_with_the_guidance_plan_on_what_they_reached() -> None:
    stats: dict[str, int] = {}
    control, legs = turn(stats)
    assert control.phase == "drones" and control.turns == 1 and control.deadline_s == 160.0
    assert control.reached(1, 1, 101.0) == []  # drone 1 over its first cell; the turn waits for the others
    assert legs[1].state is LegState.FLYING and legs[1].reached == 0
    assert control.reached(1, 2, 102.0) == [] and legs[1].state is LegState.DONE
    (end,) = control.reached(2, 1, 103.0)
    assert isinstance(end, SubmitBatch) and end.plan == "guidance" and end.turn_over and end.timed_out == ()
    assert control.phase == "drones"  # the person's turn only once the guidance is stored
    control.turn_stored()
    assert control.phase == "person" and control.deadline_s is None
    # the batch: each drone's reached items, and its last cell where the mission has not seen it yet
    events = leg_events(end.legs, {1: (0, 2), 2: (2, 3)}, 104.0)
    assert events == [ItemReached(101.0, 1, 1), ItemReached(102.0, 1, 2), DroneMoved(104.0, 2, 3, 3),
                      ItemReached(103.0, 2, 1)]
    assert leg_events(end.legs, {}, 105.0) == [DroneMoved(105.0, 1, 0, 2), DroneMoved(105.0, 2, 3, 3)]  # taken once
    assert stats == {"turns": 1, "legs": 2}


def test_the_lifecycle_is_an_enum_and_an_illegal_step_says_what_it_expected() -> None:
    leg = Leg(1, ((0, 0), (0, 1)))
    assert leg.state is LegState.PENDING and leg.open and not leg.done and not leg.started
    with pytest.raises(LegStateError, match="cannot start a leg: expected UPLOADING, got PENDING"):
        leg.uploaded()
    leg.note_reached(1, 1.0)  # nothing the vehicle says counts before an upload is verified
    assert leg.reached == -1 and leg.events == []
    leg.begin_upload(1, 3)
    assert leg.state is LegState.UPLOADING and leg.generation == 1
    with pytest.raises(LegStateError, match="expected PENDING, got UPLOADING"):
        leg.begin_upload(1, 3)
    leg.uploaded()
    assert leg.state is LegState.STARTING and leg.started and leg.uploads == 1
    leg.note_reached(9, 2.0)  # not a waypoint of this upload
    assert leg.state is LegState.STARTING
    leg.note_reached(1, 3.0)
    leg.note_reached(1, 3.1)  # a repeat of the same upload's item
    assert leg.state is LegState.FLYING and leg.reached == 0 and len(leg.events) == 1
    # lost on the way: the next attempt uploads the rest; its first waypoint is seq 1 again, a new item
    leg.retry()
    assert leg.state is LegState.PENDING and leg.rest == ((0, 1),)
    leg.begin_upload(1, 2)
    leg.uploaded()
    leg.note_reached(1, 4.0)
    assert leg.state is LegState.DONE and leg.reached == 1 and not leg.open
    assert [e.seq for e in leg.events if isinstance(e, ItemReached)] == [1, 1]
    with pytest.raises(LegStateError, match="expected FLYING/PENDING/STARTING/UPLOADING, got DONE"):
        leg.retry()
    assert leg.to_dict() == {"cells": [[0, 0], [0, 1]], "reached": 1, "done": True, "timed_out": False,
                             "uploads": 2}


def test_a_vehicle_back_flies_its_open_leg_and_nothing_once_the_turn_went_on() -> None:
    control, legs = turn()
    assert control.vehicle_back(1) == [FlyLeg(1, legs[1])]
    assert control.vehicle_back(3) == []  # no leg
    control.tick(1000.0)
    assert control.vehicle_back(1) == []


def test_a_vehicle_is_interrupted_by_a_loss_a_reboot_or_a_disarm_and_freed_by_a_reboot_or_reconnection() -> None:
    status = VehicleStanding()
    status.link("connected", 1.0)
    assert not status.interrupted and status.losses == 0
    status.link("lost", 2.0)
    assert status.interrupted and status.interrupted_at == 2.0 and status.losses == 1
    status.attempt()  # the pilot's next attempt, once the vehicle is back
    assert not status.interrupted and status.interrupted_at == 2.0
    status.release("it refuses to arm")
    status.link("connected", 3.0)
    assert status.unavailable == "it refuses to arm"  # a heartbeat is not enough to fly again
    status.link("reconnected", 4.0)
    assert status.unavailable is None
    status.release("it refuses to arm")
    status.rebooted(5.0)
    assert status.unavailable is None and status.interrupted and status.reboots == 1
    status.attempt()
    status.disarmed(6.0)
    assert status.interrupted and status.interrupted_at == 6.0 and (status.reboots, status.losses) == (1, 1)


def test_mission_progress_stands_for_reached_messages_that_were_lost() -> None:
    control, legs = turn()
    leg = legs[1]
    assert control.progress(1, 2, 99, active=True, complete=False, here=None, t_s=1.0) == []  # another mission
    assert leg.state is LegState.STARTING
    control.progress(1, 2, 3, active=True, complete=False, here=None, t_s=1.0)  # active at item 2: item 1 is past
    assert leg.state is LegState.FLYING and leg.reached == 0
    control.progress(1, 2, 3, active=False, complete=True, here=(4, 4), t_s=2.0)  # complete, but not over its end
    assert leg.open
    control.progress(1, 2, 3, active=False, complete=True, here=(0, 2), t_s=3.0)
    assert leg.state is LegState.DONE and [e.seq for e in leg.events if isinstance(e, ItemReached)] == [1, 2]


def test_a_complete_mission_reported_before_the_position_over_its_end_finishes_the_leg_when_the_position_comes() -> None:
    """After a link loss the vehicle's MISSION_CURRENT (complete) may come before its first new position: the leg
    is flown once the position shows the vehicle over its end, not uploaded again."""
    control, legs = turn()
    leg = legs[1]
    control.reached(1, 1, 1.0)  # it flew this upload: over its first cell
    assert control.progress(1, 2, 3, active=False, complete=True, here=(0, 0), t_s=2.0) == []  # the old position
    assert leg.open
    assert control.position(1, (0, 0), 2.1) == [] and leg.open  # elsewhere: not yet
    control.position(1, (0, 2), 2.2)
    assert leg.state is LegState.DONE and [e.seq for e in leg.events if isinstance(e, ItemReached)] == [1, 2]


def test_a_complete_report_before_the_vehicle_flew_the_upload_is_not_taken_for_it() -> None:
    """A vehicle that has not shown it flies the new upload may still report the previous mission complete (same
    item count): passing over the leg's end later is not its end."""
    control, legs = turn()
    leg = legs[1]
    control.progress(1, 2, 3, active=False, complete=True, here=(5, 5), t_s=1.0)
    control.position(1, (0, 2), 1.5)
    assert leg.open and leg.reached == -1


def test_a_turn_ends_at_its_deadline_without_the_legs_still_flying() -> None:
    stats: dict[str, int] = {}
    control, legs = turn(stats)
    control.reached(2, 1, 101.0)
    assert control.tick(159.9) == []
    (end,) = control.tick(160.0)
    assert isinstance(end, SubmitBatch) and end.plan == "guidance" and end.timed_out == (1,)
    assert legs[1].state is LegState.TIMED_OUT and legs[1].timed_out and not legs[1].done
    assert control.reached(1, 1, 161.0) == [] and legs[1].events == []  # the turn went on: too late to count
    assert control.tick(500.0) == []  # ends once
    assert stats["leg_timeouts"] == 1


def test_an_action_during_the_flight_is_flown_as_the_next_turn() -> None:
    control, _ = turn()
    assert control.plan("legs", {1: [(1, 1)]}, now_s=105.0) == []  # queued
    assert control.plan("guidance", {}, now_s=106.0) == []  # a guidance plan never starts a turn
    control.reached(1, 1, 107.0)
    control.reached(1, 2, 107.5)
    (end,) = control.reached(2, 1, 108.0)
    assert isinstance(end, SubmitBatch) and end.plan == "legs" and end.turn_over
    assert control.phase == "person"  # so the listener's legs plan starts the next turn
    assert [type(c) for c in control.plan("legs", {1: [(1, 1)]}, now_s=109.0)] == [FlyLeg]
    assert control.turns == 2 and control.legs[2].state is LegState.DONE  # drone 2 had nothing to fly


def test_a_vehicle_that_cannot_fly_is_released_and_the_turn_does_not_wait_for_it() -> None:
    stats: dict[str, int] = {}
    control, legs = turn(stats)
    control.reached(2, 1, 101.0)
    release, end = control.cannot_fly(legs[1], "it refuses to arm")
    assert release == Release(1, "it refuses to arm")
    assert isinstance(end, SubmitBatch) and end.plan == "guidance" and end.timed_out == ()
    assert legs[1].state is LegState.RELEASED and legs[1].done and legs[1].timed_out
    assert control.cannot_fly(legs[1], "again") == []
    control.turn_stored()
    commands = control.plan("legs", LEGS, unavailable={1}, now_s=200.0)  # still released: no flight for it
    assert [c.drone_id for c in commands if isinstance(c, FlyLeg)] == [2]
    assert control.legs[1].state is LegState.RELEASED and stats["released"] == 1


def test_a_turn_with_nothing_to_fly_ends_at_once() -> None:
    control = TurnControl("turns", [1, 2], leg_timeout_s=60.0)
    (end,) = control.start_turn({}, now_s=0.0)
    assert isinstance(end, SubmitBatch) and end.plan == "guidance" and leg_events(end.legs, {}, 1.0) == []


def test_a_resumed_leg_skips_what_the_vehicle_flew_while_the_service_was_down() -> None:
    control = TurnControl("turns", [1], leg_timeout_s=60.0)
    (fly,) = control.start_turn({1: [(0, 0), (0, 1), (0, 2)]}, now_s=0.0, resumed=True)
    assert isinstance(fly, FlyLeg) and fly.leg.resumed
    leg = fly.leg
    assert not leg.skip_to((4, 4), 7, 1.0) and leg.reached == -1  # not over a cell of the leg
    assert leg.skip_to((0, 1), 7, 1.0) and leg.rest == ((0, 2),) and leg.events == []
    assert leg.skip_to((0, 2), 7, 2.0) and leg.rest == () and leg.events == [ItemReached(2.0, 1, 7)]
    (end,) = control.flown(leg)
    assert isinstance(end, SubmitBatch) and leg.state is LegState.DONE and control.flown(leg) == []


def test_live_legs_end_one_by_one_and_each_drone_flies_its_leg_of_the_newest_plan() -> None:
    control = TurnControl("live", [1, 2], leg_timeout_s=60.0)
    commands = control.plan("legs", {1: [(0, 1)]}, now_s=0.0)  # drone 2 has nothing to fly yet
    (fly,) = commands
    assert isinstance(fly, FlyLeg) and fly.drone_id == 1 and control.phase == "person"
    assert control.plan("legs", {1: [(2, 2)]}, now_s=1.0) == []  # drone 1 flies its leg to its end first
    flying(fly.leg)
    (end,) = control.reached(1, 1, 2.0)
    assert isinstance(end, SubmitBatch) and end.plan == "legs" and end.next_leg == 1 and not end.turn_over
    (nxt,) = control.next_leg(fly.leg, [(2, 2)], ended=False)
    assert isinstance(nxt, FlyLeg) and nxt.leg.cells == ((2, 2),)
    assert control.next_leg(fly.leg, [(3, 3)], ended=False) == []  # replaced already
    flying(nxt.leg)
    control.reached(1, 1, 3.0)
    assert control.next_leg(nxt.leg, [], ended=False) == [] and 1 not in control.legs  # nothing to fly: no leg
    assert [c.drone_id for c in control.plan("legs", {1: [(1, 1)], 2: [(4, 4)]}, now_s=4.0)
            if isinstance(c, FlyLeg)] == [1, 2]
    assert control.next_leg(control.legs[2], [(4, 3)], ended=True) == []


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["reached", "progress", "tick", "release", "lost"]),
                          st.sampled_from([1, 2]), st.integers(0, 4)), max_size=30))
def test_whatever_the_vehicles_say_a_turn_ends_exactly_once(inputs: list[tuple[str, int, int]]) -> None:
    control, legs = turn()
    ends: list[SubmitBatch] = []
    t = 100.0
    for kind, did, n in inputs:
        t += 5.0
        if kind == "reached":
            out = control.reached(did, n, t)
        elif kind == "progress":
            out = control.progress(did, n, n + 1, active=n % 2 == 0, complete=n % 2 == 1,
                                   here=LEGS[did][-1], t_s=t)
        elif kind == "tick":
            out = control.tick(t)
        elif kind == "release":
            out = control.cannot_fly(legs[did], "test")
        else:  # the pilot starts over after a loss
            if legs[did].open:
                flying(legs[did], first_seq=n)
            out = []
        ends += [c for c in out if isinstance(c, SubmitBatch)]
    ends += [c for c in control.tick(t + 1000.0) if isinstance(c, SubmitBatch)]
    assert len(ends) == 1 and ends[0].turn_over
    assert all(not leg.open for leg in legs.values())
    assert set(ends[0].timed_out) == {did for did, leg in legs.items() if leg.state is LegState.TIMED_OUT}
