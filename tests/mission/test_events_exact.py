"""The events as they are stored: the exact JSON of each kind, the defaults a stored event may leave out, and the
refusals (what a corrupt or foreign log says when it is loaded)."""

from __future__ import annotations

import json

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
    event_from_dict,
    event_to_dict,
)
from mission.events import DIRECTIONS, EVENT_TYPES


def test_each_event_is_stored_as_its_type_and_fields() -> None:
    assert event_to_dict(Reading(1.5, 2, 3, True, source="http", system_id=4, seq=7, confidence=0.5)) == {
        "type": "Reading", "t_s": 1.5, "row": 2, "col": 3, "present": True, "source": "http", "system_id": 4,
        "seq": 7, "confidence": 0.5, "contradicts": False}  # fmt: skip
    assert event_to_dict(LegAssigned(2.0, 1, ((0, 1), (2, 3)))) == {
        "type": "LegAssigned", "t_s": 2.0, "system_id": 1, "cells": [[0, 1], [2, 3]]}  # fmt: skip
    assert event_to_dict(PersonMoved(3.0, "S", 1, 0, "S")) == {
        "type": "PersonMoved", "t_s": 3.0, "direction": "S", "row": 1, "col": 0, "recommended": "S"}  # fmt: skip
    assert event_to_dict(BatteryStatus(4.0, 1, None, 15.5)) == {
        "type": "BatteryStatus", "t_s": 4.0, "system_id": 1, "remaining_pct": None, "voltage_v": 15.5}  # fmt: skip
    assert event_to_dict(GuidancePlanned(5.0)) == {"type": "GuidancePlanned", "t_s": 5.0}
    created = MissionCreated(0.0, MissionConfig(mission_id="m", grid=STUDY_GRID))
    stored = event_to_dict(created)
    assert stored["type"] == "MissionCreated" and stored["config"] == created.config.to_dict()
    assert json.loads(json.dumps(stored)) == stored  # JSON-ready as it is


@pytest.mark.parametrize(
    "event",
    [
        Reading(1.0, 0, 0, True),
        DroneMoved(1.0, 2, 3, 4),
        PersonMoved(1.0, "W", 0, 0),
        PersonActed(1.0, 0, 0, "target", recommended="act"),
        Detonation(1.0, 4, 8),
        LegAssigned(1.0, 2, ((4, 8), (4, 7), (3, 7))),
        GuidancePlanned(1.0),
        ItemReached(1.0, 1, 3),
        BatteryStatus(1.0, 1, 55.5, None),
        LinkStateChanged(1.0, 1, "lost"),
        OperatorCommand(1.0, "set_condition", "arrow"),
        MissionEnded(1.0, "all targets resolved"),
        MissionCreated(
            1.0,
            MissionConfig(mission_id="m", grid=STUDY_GRID, drone_ids=(1, 2), drone_starts=((4, 8), (4, 0))),
        ),
    ],
)
def test_every_kind_survives_json_and_back_exactly(event: object) -> None:
    back = event_from_dict(json.loads(json.dumps(event_to_dict(event))))  # type: ignore[arg-type]
    assert back == event and type(back) is type(event)
    if isinstance(event, LegAssigned):
        assert isinstance(back, LegAssigned) and back.cells == ((4, 8), (4, 7), (3, 7))
        assert all(type(c) is tuple for c in back.cells)


def test_the_thirteen_kinds_and_four_directions() -> None:
    assert sorted(EVENT_TYPES) == sorted([
        "MissionCreated", "Reading", "DroneMoved", "PersonMoved", "PersonActed", "Detonation", "LegAssigned",
        "GuidancePlanned", "ItemReached", "BatteryStatus", "LinkStateChanged", "OperatorCommand", "MissionEnded"])  # fmt: skip
    assert all(EVENT_TYPES[name].__name__ == name for name in EVENT_TYPES)
    assert DIRECTIONS == {"N": (-1, 0), "S": (1, 0), "E": (0, 1), "W": (0, -1)}


def test_a_stored_event_may_leave_out_its_defaults() -> None:
    assert event_from_dict({"type": "Reading", "t_s": 1.0, "row": 0, "col": 1, "present": False}) == Reading(
        1.0, 0, 1, False, source="mavlink", system_id=0, seq=None, confidence=1.0, contradicts=False
    )
    assert event_from_dict({"type": "MissionEnded", "t_s": 2.0}) == MissionEnded(2.0, "operator")
    # a default left out does not drop the fields after it
    assert event_from_dict(
        {
            "type": "Reading",
            "t_s": 1.0,
            "row": 0,
            "col": 1,
            "present": True,
            "system_id": 2,
            "contradicts": True,
        }
    ) == Reading(1.0, 0, 1, True, system_id=2, contradicts=True)
    assert event_from_dict(
        {"type": "LegAssigned", "t_s": 2.0, "system_id": 1, "cells": [["1", 2.0]]}
    ).cells == ((1, 2),)  # type: ignore[union-attr]


def test_a_corrupt_or_foreign_event_is_refused_in_words() -> None:
    for data, message in [
        ({"type": "Teleport"}, "unknown event type 'Teleport'"),
        ({"t_s": 1.0}, "unknown event type None"),
        (["Reading"], "unknown event type ['Reading']"),
        ({"type": "Reading", "t_s": 1.0, "row": 0, "present": True}, "Reading lacks field 'col'"),
        ({"type": "MissionCreated", "t_s": 1.0}, "MissionCreated lacks field 'config'"),
    ]:
        with pytest.raises(EventError) as err:
            event_from_dict(data)  # type: ignore[arg-type]
        assert str(err.value) == message


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf")])
def test_a_non_finite_number_is_refused_before_it_is_stored(value: float) -> None:
    with pytest.raises(EventError) as err:
        event_to_dict(Reading(value, 0, 0, True))
    assert str(err.value) == f"Reading.t_s is not finite: {value!r}"
    with pytest.raises(EventError) as err:
        event_to_dict(BatteryStatus(1.0, 1, 50.0, value))
    assert str(err.value) == f"BatteryStatus.voltage_v is not finite: {value!r}"
