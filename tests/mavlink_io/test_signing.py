"""MAVLink 2 signing: keys from files and the environment (never echoed), the frame check (signature before the
timestamp rules, replays refused), and the simulated vehicle signing, refusing and taking a key by SETUP_SIGNING."""

from __future__ import annotations

import asyncio
import hashlib
import os
from pathlib import Path

import pytest

from mavlink_io.client import MavlinkClient, connect
from mavlink_io.codec import Codec
from mavlink_io.dialect import mars as mavlink
from mavlink_io.errors import MissionTimeoutError, SigningKeyError
from mavlink_io.key_setup import setup_signing
from mavlink_io.link import Link
from mavlink_io.mission_protocol import Timeouts
from mavlink_io.signing import (
    FrameVerifier,
    Verdict,
    key_from_text,
    load_key,
    sign_outgoing,
    signing_timestamp,
)
from mavlink_io.waypoints import build_plan
from mission.grid import Grid
from mission.scenario import STUDY_GRID
from sim_vehicle import SimFleet

KEY = bytes(range(32))
OTHER = bytes(range(1, 33))
PLAN = build_plan(Grid(STUDY_GRID), [(0, 0), (0, 1), (1, 1)], alt_m=10.0, speed_m_s=5.0)


def _key_file(tmp_path: Path, text: str, mode: int = 0o600) -> Path:
    path = tmp_path / "fleet.key"
    path.write_text(text)
    os.chmod(path, mode)
    return path


def test_keys_from_hex_passphrase_file_and_env(tmp_path: Path) -> None:
    assert key_from_text(KEY.hex()) == KEY
    assert key_from_text(" field team 7\n") == hashlib.sha256(b"field team 7").digest()  # MAVProxy's derivation
    assert load_key(str(_key_file(tmp_path, KEY.hex() + "\n"))) == KEY
    assert load_key("env:MARS_TEST_KEY", environ={"MARS_TEST_KEY": "pass phrase"}) == \
        hashlib.sha256(b"pass phrase").digest()


@pytest.mark.parametrize(("spec", "needle"), [
    ("env:", "needs a variable name"),
    ("env:MARS_NOT_SET_ANYWHERE", "is not set"),
    (KEY.hex(), "never the key itself"),
    ("correct horse battery", "never the key itself"),
])
def test_bad_key_specs_are_clear_and_never_echo_a_key(spec: str, needle: str) -> None:
    with pytest.raises(SigningKeyError, match=needle) as err:
        load_key(spec, environ={})
    if not spec.startswith("env:"):
        assert spec not in str(err.value)


def test_a_key_file_others_can_read_is_refused(tmp_path: Path) -> None:
    path = _key_file(tmp_path, "secret words", 0o644)
    with pytest.raises(SigningKeyError, match="readable by others") as err:
        load_key(str(path))
    assert "secret words" not in str(err.value)
    with pytest.raises(SigningKeyError, match="empty"):
        load_key(str(_key_file(tmp_path, "  \n")))


def _signed(key: bytes | None, n: int = 3, *, system_id: int = 1) -> list[bytes]:
    codec = Codec(system_id, 1)
    sign_outgoing(codec.mav, key)
    return [codec.pack(codec.mav.heartbeat_encode(2, 12, 0, 0, 4)) for _ in range(n)]


def test_verifier_accepts_good_frames_and_refuses_the_rest() -> None:
    verifier = FrameVerifier(KEY)
    good = _signed(KEY)
    assert [verifier.check(f) for f in good] == [Verdict.OK] * 3
    assert verifier.check(good[1]) is Verdict.REPLAY  # the same frame again
    assert verifier.check(_signed(None)[0]) is Verdict.UNSIGNED
    assert verifier.check(_signed(OTHER)[0]) is Verdict.BAD_SIGNATURE
    tampered = bytearray(_signed(KEY)[0])
    tampered[10] ^= 1
    assert verifier.check(bytes(tampered)) is Verdict.BAD_SIGNATURE
    assert verifier.refused == {Verdict.REPLAY: 1, Verdict.UNSIGNED: 1, Verdict.BAD_SIGNATURE: 2}


def test_a_new_stream_more_than_a_minute_old_is_a_replay() -> None:
    codec = Codec(1, 1)
    sign_outgoing(codec.mav, KEY)
    codec.mav.signing.timestamp = signing_timestamp() - 61 * 100_000  # a recording from 61 s ago
    old = codec.pack(codec.mav.heartbeat_encode(2, 12, 0, 0, 4))
    assert FrameVerifier(KEY).check(old) is Verdict.REPLAY


def test_a_forged_frame_with_a_future_timestamp_does_not_lock_out_the_genuine_sender() -> None:
    forger = Codec(1, 1)
    sign_outgoing(forger.mav, OTHER)
    forger.mav.signing.timestamp = signing_timestamp() + 10**12  # far in the future, wrong key
    forged = forger.pack(forger.mav.heartbeat_encode(2, 12, 0, 0, 4))
    genuine = _signed(KEY, 1)[0]
    # pymavlink alone records the forged timestamp before it compares the signature: the genuine frame then fails
    alone = mavlink.MAVLink(None)
    alone.signing.secret_key = KEY
    alone.signing.timestamp = signing_timestamp()
    assert not alone.check_signature(bytearray(forged), 1, 1)
    assert not alone.check_signature(bytearray(genuine), 1, 1)
    verifier = FrameVerifier(KEY)
    assert verifier.check(forged) is Verdict.BAD_SIGNATURE
    assert verifier.check(genuine) is Verdict.OK


def test_signed_vehicle_flies_with_the_key_and_refuses_a_ground_station_without_it() -> None:
    async def go() -> tuple[dict[str, int], dict[str, int]]:
        async with SimFleet(None, "udpin://127.0.0.1:0", seed=3, signing_key=KEY) as fleet:
            client = await connect(fleet.gcs_url(), timeout_s=10, signing_key=KEY)
            assert isinstance(client, MavlinkClient)
            try:
                await client.upload(list(PLAN.mission), verify=True)
                assert client.link.verifier is not None and client.link.verifier.accepted > 0
                ours = dict(client.link.refused)
            finally:
                await client.close()
            assert not any(fleet.refused.values())
            unsigned = await connect(fleet.gcs_url(), timeout_s=10, timeouts=Timeouts(step_s=0.2, retries=2))
            try:
                with pytest.raises(MissionTimeoutError):
                    await unsigned.upload(list(PLAN.mission), verify=False)
            finally:
                await unsigned.close()
            return ours, dict(fleet.refused)

    ours, vehicle = asyncio.run(go())
    assert not any(ours.values())
    assert vehicle["unsigned"] >= 3  # the unsigned MISSION_COUNTs (and heartbeats) were refused


def test_setup_signing_provisions_a_vehicle_and_it_then_refuses_unsigned_frames() -> None:
    async def go() -> tuple[bytes | None, dict[str, int]]:
        async with SimFleet(None, "udpin://127.0.0.1:0", seed=3) as fleet:
            link = await Link.open(fleet.gcs_url())
            try:
                await link.wait_vehicle(1, timeout_s=10)
                await setup_signing(link, 1, KEY, timeout_s=5)
                assert fleet.signing_key(1) == KEY
                client = MavlinkClient(link, link.vehicles[1], owns_link=False)
                await client.upload(list(PLAN.mission), verify=True)  # signed both ways now
            finally:
                await link.close()
            plain = await Link.open(fleet.gcs_url())
            try:
                await plain.wait_vehicle(1, timeout_s=10)  # it hears the vehicle (signed frames pass a plain link)
                start = fleet.refused["unsigned"]
                loop = asyncio.get_running_loop()
                deadline = loop.time() + 30  # a hang bound: one heartbeat a second
                while fleet.refused["unsigned"] <= start and loop.time() < deadline:
                    await asyncio.sleep(0.05)  # our unsigned heartbeats reach the vehicle and are refused
            finally:
                await plain.close()
            return fleet.signing_key(1), dict(fleet.refused)

    key, refused = asyncio.run(go())
    assert key == KEY and refused["unsigned"] >= 1
