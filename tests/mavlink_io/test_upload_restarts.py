"""An upload the vehicle cancels mid-transfer (it timed out waiting for an item, e.g. over a slow radio on a busy
ground station) starts over, within the upload's restarts; a cancel before any item, or past the restarts,
is the vehicle's refusal."""

from __future__ import annotations

import pytest

from mavlink_io.errors import MissionRejectedError, MissionResult
from mavlink_io.mission_protocol import TransferPhase, Upload
from tests.mavlink_io.test_mission_protocol import GCS, ack, kinds, mission, req


def _upload(n: int = 4, restarts: int = 2) -> Upload:
    up = Upload(GCS.mav, mission(n), target_system=1, restarts=restarts)
    assert kinds(up.start(0.0)) == [("MISSION_COUNT", n)]
    return up


def test_a_cancel_mid_transfer_starts_the_upload_over_and_it_completes() -> None:
    up = _upload()
    assert kinds(up.on_message(req(0), 0.1)) == [("MISSION_ITEM_INT", 0)]
    assert kinds(up.on_message(req(1), 0.2)) == [("MISSION_ITEM_INT", 1)]
    assert kinds(up.on_message(ack(MissionResult.OPERATION_CANCELLED), 5.0)) == [("MISSION_COUNT", 4)]
    assert up.restarts == 1 and not up.done and up.phase is TransferPhase.AWAIT_REQUEST
    for seq in range(4):
        assert kinds(up.on_message(req(seq), 5.1 + seq / 10)) == [("MISSION_ITEM_INT", seq)]
    up.on_message(ack(MissionResult.ACCEPTED), 6.0)
    assert up.done and up.result == 4


def test_a_cancel_before_any_item_or_past_the_restarts_is_a_refusal() -> None:
    first = _upload()
    with pytest.raises(MissionRejectedError, match="OPERATION_CANCELLED"):  # it never asked for an item
        first.on_message(ack(MissionResult.OPERATION_CANCELLED), 0.1)
    up = _upload(restarts=1)
    up.on_message(req(0), 0.1)
    assert kinds(up.on_message(ack(MissionResult.OPERATION_CANCELLED), 1.0)) == [("MISSION_COUNT", 4)]
    up.on_message(req(0), 1.1)
    with pytest.raises(MissionRejectedError, match="OPERATION_CANCELLED") as info:
        up.on_message(ack(MissionResult.OPERATION_CANCELLED), 2.0)
    assert up.restarts == 1 and info.value.seq == 0
