"""The command machine without sockets: retries with an incremented confirmation, IN_PROGRESS, typed errors."""

from __future__ import annotations

import math

import pytest

from mavlink_io import command as cmd
from mavlink_io.codec import Codec
from mavlink_io.errors import CommandRejectedError, CommandResult, CommandTimeoutError

GCS = Codec(250, 190)
V = Codec(1, 1)


def ack(command: int, result: int, progress: int = 0, sender: Codec = V) -> object:
    (msg,) = Codec.parse(sender.pack(sender.mav.command_ack_encode(command, result, progress, 0, 250, 190)))
    return msg


def test_resends_increment_confirmation_then_time_out() -> None:
    tx = cmd.CommandTransaction(GCS.mav, cmd.arm(), target_system=1, timeout_s=0.5, retries=2)
    (first,) = tx.start(0.0)
    assert (first.get_type(), first.command, first.confirmation, first.param1) == ("COMMAND_LONG", 400, 0, 1.0)
    assert tx.on_timeout(0.4) == []
    (second,) = tx.on_timeout(0.5)
    (third,) = tx.on_timeout(1.0)
    assert (second.confirmation, third.confirmation) == (1, 2)
    with pytest.raises(CommandTimeoutError) as info:
        tx.on_timeout(1.5)
    assert info.value.command == 400 and info.value.attempts == 3 and isinstance(info.value, TimeoutError)


def test_accepted_ack_completes_and_foreign_acks_are_ignored() -> None:
    tx = cmd.CommandTransaction(GCS.mav, cmd.mission_start(), target_system=1)
    tx.start(0.0)
    assert tx.on_message(ack(400, 0), 0.1) == []               # another command's ack
    assert tx.on_message(ack(300, 0, sender=Codec(2, 1)), 0.1) == []  # another vehicle
    assert not tx.done
    tx.on_message(ack(300, 0), 0.2)
    assert tx.done and tx.result is CommandResult.ACCEPTED


def test_in_progress_stops_resends_and_waits_for_the_final_result() -> None:
    tx = cmd.CommandTransaction(GCS.mav, cmd.takeoff(10.0, ardupilot=True), target_system=1, timeout_s=0.5,
                                in_progress_timeout_s=5.0)
    tx.start(0.0)
    tx.on_message(ack(22, CommandResult.IN_PROGRESS, 40), 0.1)
    assert tx.progress == 40 and tx.on_timeout(1.0) == [] and not tx.done
    tx.on_message(ack(22, CommandResult.ACCEPTED), 3.0)
    assert tx.done


def test_in_progress_that_never_finishes_times_out() -> None:
    tx = cmd.CommandTransaction(GCS.mav, cmd.arm(), target_system=1, in_progress_timeout_s=2.0)
    tx.start(0.0)
    tx.on_message(ack(400, CommandResult.IN_PROGRESS), 0.1)
    with pytest.raises(CommandTimeoutError):
        tx.on_timeout(2.2)


@pytest.mark.parametrize("result", [CommandResult.DENIED, CommandResult.UNSUPPORTED, CommandResult.FAILED,
                                    CommandResult.TEMPORARILY_REJECTED])
def test_rejection_carries_the_result(result: CommandResult) -> None:
    tx = cmd.CommandTransaction(GCS.mav, cmd.arm(), target_system=1)
    tx.start(0.0)
    with pytest.raises(CommandRejectedError) as info:
        tx.on_message(ack(400, result), 0.1)
    assert info.value.result is result and result.name in str(info.value)


def test_reposition_goes_as_command_int_in_dege7() -> None:
    tx = cmd.CommandTransaction(GCS.mav, cmd.reposition(47.3977419, 8.5455938, 15.0), target_system=3)
    (msg,) = tx.start(0.0)
    assert msg.get_type() == "COMMAND_INT" and msg.command == 192 and msg.frame == 3
    assert (msg.x, msg.y, msg.z) == (473977419, 85455938, 15.0) and math.isnan(msg.param4)


def test_mode_encodings() -> None:
    assert cmd.Px4Mode.AUTO_MISSION.custom_mode == (4 << 16) | (4 << 24)
    px4 = cmd.set_mode_px4(cmd.Px4Mode.AUTO_MISSION)
    assert px4.command == 176 and px4.params[:3] == (1.0, 4.0, 4.0)
    apm = cmd.set_mode_ardupilot(cmd.ArduCopterMode.GUIDED)
    assert apm.params[:2] == (1.0, 4.0)
    assert cmd.takeoff(12.0, ardupilot=False, home_amsl_m=400.0).params[6] == 412.0
    assert math.isnan(cmd.takeoff(12.0, ardupilot=False).params[6])
    assert cmd.set_current(7).params[0] == 7.0
