"""Every command builder on the wire, field by field, against the MAVLink definitions; and the transaction's
defaults (1 s, 3 resends, 30 s in progress), its targets and its lifecycle. Closed-form: no sockets."""

from __future__ import annotations

import math
from collections.abc import Callable

import pytest

from mavlink_io import command as cmd
from mavlink_io.codec import Codec
from mavlink_io.dialect import mars as mavlink
from mavlink_io.errors import CommandTimeoutError

GCS = Codec(250, 190)
NAN = math.nan
CUSTOM = float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)

# builder, called inside the test (so a coverage run ties it to the test) -> (command id, param1..7); NaN == NaN
LONG = [
    (lambda: cmd.arm(), 400, (1, 0, 0, 0, 0, 0, 0)),
    (lambda: cmd.arm(force=True), 400, (1, 21196, 0, 0, 0, 0, 0)),
    (lambda: cmd.disarm(), 400, (0, 0, 0, 0, 0, 0, 0)),
    (lambda: cmd.disarm(force=True), 400, (0, 21196, 0, 0, 0, 0, 0)),
    (lambda: cmd.takeoff(12.0, ardupilot=True), 22, (0, 0, 0, NAN, NAN, NAN, 12)),
    (lambda: cmd.takeoff(12.0, ardupilot=False, home_amsl_m=488.0), 22, (0, 0, 0, NAN, NAN, NAN, 500)),
    (lambda: cmd.takeoff(12.0, ardupilot=False), 22, (0, 0, 0, NAN, NAN, NAN, NAN)),
    (lambda: cmd.mission_start(), 300, (0, 0, 0, 0, 0, 0, 0)),
    (lambda: cmd.mission_start(2, 5), 300, (2, 5, 0, 0, 0, 0, 0)),
    (lambda: cmd.set_current(4), 224, (4, 0, 0, 0, 0, 0, 0)),
    (lambda: cmd.request_message(148), 512, (148, 0, 0, 0, 0, 0, 0)),
    (lambda: cmd.set_mode_ardupilot(cmd.ArduCopterMode.GUIDED), 176, (CUSTOM, 4, 0, 0, 0, 0, 0)),
]


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


@pytest.mark.parametrize(("build", "command", "params"), LONG, ids=[f"{c}-{i}" for i, (_, c, _) in enumerate(LONG)])
def test_each_builder_sends_its_command_long(build: Callable[[], cmd.CommandSpec], command: int,
                                            params: tuple[float, ...]) -> None:
    tx = cmd.CommandTransaction(GCS.mav, build(), target_system=7, target_component=3)
    (msg,) = tx.start(0.0)
    (wire,) = Codec.parse(GCS.pack(msg))  # through the codec: what a vehicle reads
    assert wire.get_type() == "COMMAND_LONG" and (wire.target_system, wire.target_component) == (7, 3)
    assert wire.command == command and wire.confirmation == 0
    got = (wire.param1, wire.param2, wire.param3, wire.param4, wire.param5, wire.param6, wire.param7)
    assert all(_same(float(g), float(p)) for g, p in zip(got, params, strict=True)), got


def test_reposition_is_a_command_int_relative_to_home_that_changes_mode() -> None:
    tx = cmd.CommandTransaction(GCS.mav, cmd.reposition(47.5, -8.25, 15.0, speed_m_s=3.0), target_system=2)
    (wire,) = Codec.parse(GCS.pack(tx.start(0.0)[0]))
    assert wire.get_type() == "COMMAND_INT" and wire.command == 192 and (wire.target_system, wire.target_component) == (2, 1)
    assert wire.frame == mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
    assert (wire.param1, wire.param2, wire.param3) == (3.0, float(mavlink.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE), 0.0)
    assert math.isnan(wire.param4) and (wire.x, wire.y, wire.z) == (475000000, -82500000, 15.0)
    assert (wire.current, wire.autocontinue) == (0, 0)
    default = cmd.reposition(1.0, 2.0, 3.0)
    assert default.params[0] == -1.0 and math.isnan(default.params[3])  # speed unchanged, yaw unchanged


def test_transaction_defaults_one_second_three_resends_thirty_seconds_in_progress() -> None:
    tx = cmd.CommandTransaction(GCS.mav, cmd.arm(), target_system=1)
    assert (tx.timeout_s, tx.retries, tx.in_progress_timeout_s, tx.target_component) == (1.0, 3, 30.0, 1)
    assert (tx.deadline, tx.result, tx.confirmation, tx.attempts, tx.progress) == (None, None, 0, 0, None)
    assert not tx.in_progress and not tx.done
    tx.start(10.0)
    assert tx.deadline == 11.0 and tx.attempts == 1
    for k in range(1, 4):
        assert tx.on_timeout(10.0 + k - 0.01) == []
        (again,) = tx.on_timeout(10.0 + k)
        assert again.confirmation == k and tx.attempts == k + 1 and tx.deadline == 11.0 + k
    with pytest.raises(CommandTimeoutError) as info:
        tx.on_timeout(14.0)
    assert info.value.attempts == 4
    with pytest.raises(RuntimeError, match="expected a new transaction"):
        tx.start(20.0)


@pytest.mark.parametrize("bad", [{"timeout_s": 0.0}, {"retries": -1}, {"in_progress_timeout_s": 0.0}])
def test_bad_timeouts_are_refused(bad: dict[str, float]) -> None:
    with pytest.raises(ValueError, match="^timeouts must be positive and retries >= 0$"):
        cmd.CommandTransaction(GCS.mav, cmd.arm(), target_system=1, **bad)  # type: ignore[arg-type]


def test_the_smallest_valid_timeouts_and_no_resend_are_accepted() -> None:
    tx = cmd.CommandTransaction(GCS.mav, cmd.arm(), target_system=1, timeout_s=0.01, retries=0,
                                in_progress_timeout_s=0.5)
    tx.start(0.0)
    with pytest.raises(CommandTimeoutError):  # no resend at all
        tx.on_timeout(0.01)


V = Codec(1, 1)


def _ack(command: int, result: int) -> object:
    (msg,) = Codec.parse(V.pack(V.mav.command_ack_encode(command, result, 0, 0, 250, 190)))
    return msg


def test_once_done_later_acks_and_timeouts_change_nothing() -> None:
    tx = cmd.CommandTransaction(GCS.mav, cmd.arm(), target_system=1)
    assert tx.on_timeout(5.0) == []  # not started: nothing to resend
    tx.start(0.0)
    assert tx.on_message(_ack(400, 0), 0.1) == [] and tx.done and tx.deadline is None
    assert tx.on_message(_ack(400, 4), 0.2) == []  # a late duplicate, rejected: ignored, no error
    assert tx.result == 0 and tx.on_timeout(99.0) == []


def test_a_rejection_names_the_command() -> None:
    from mavlink_io.errors import CommandRejectedError

    tx = cmd.CommandTransaction(GCS.mav, cmd.mission_start(), target_system=1)
    tx.start(0.0)
    with pytest.raises(CommandRejectedError) as info:
        tx.on_message(_ack(300, 4), 0.1)
    assert info.value.command == 300 and tx.done


def test_the_confirmation_counter_stops_at_255() -> None:
    tx = cmd.CommandTransaction(GCS.mav, cmd.arm(), target_system=1, timeout_s=1.0, retries=300)
    tx.start(0.0)
    last = None
    for k in range(1, 260):
        (last,) = tx.on_timeout(float(k))
    assert last is not None and last.confirmation == 255


def test_a_second_start_is_refused_with_the_expected_state() -> None:
    tx = cmd.CommandTransaction(GCS.mav, cmd.arm(), target_system=1)
    tx.start(0.0)
    with pytest.raises(RuntimeError, match="^command: expected a new transaction, got one already started$"):
        tx.start(1.0)
