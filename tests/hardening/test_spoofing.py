"""A spoofer on loopback sends HEARTBEAT and 35 MARS_DETECTION "present" as system 1 to the service's vehicle
link, while the genuine vehicle 1 reports the cell absent. Before: all 35 were stored and the cell's probability
went to 1.0. Now: without signing, system 1 is pinned to the genuine vehicle's address and the spoofer's frames
are refused (logged once); with signing, unsigned, wrongly signed and replayed frames are refused and counted."""

from __future__ import annotations

import asyncio
import logging
from pathlib import Path

import pytest

from tests.hardening.spoofer import CELL, GENUINE_SEQS, spoof_round

pytestmark = pytest.mark.integration
KEY = bytes(range(32))
N = 35


def _refusal_lines(caplog: pytest.LogCaptureFixture) -> list[str]:
    return [r.getMessage() for r in caplog.records if "refused a frame" in r.getMessage()]


def test_without_signing_a_spoofer_from_another_address_is_refused(tmp_path: Path,
                                                                   caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.WARNING)
    r = asyncio.run(spoof_round(tmp_path / "s.db", n=N))
    print(f"\nspoofer, pinned: stored {r.spoofed_stored} of {N}; genuine {r.genuine_stored}; "
          f"P{CELL} = {r.p_cell:.6f}; refused {r.link.refused}")
    assert r.spoofed_stored == 0
    assert r.genuine_stored == len(GENUINE_SEQS) + 1
    assert r.p_cell < 0.01  # the genuine "absent" readings, not the spoofer's "present" ones
    assert r.link.refused["spoofed"] == N + 1  # the heartbeat too
    lines = _refusal_lines(caplog)
    assert len(lines) == 1 and "pinned to" in lines[0]  # once per burst


@pytest.mark.parametrize(("spoofer_key", "replay", "why"), [
    (None, False, "unsigned"),
    (bytes(range(1, 33)), False, "bad signature"),
    (None, True, "old timestamp"),
])
def test_with_signing_unsigned_wrongly_signed_and_replayed_frames_are_refused(
        tmp_path: Path, caplog: pytest.LogCaptureFixture, spoofer_key: bytes | None, replay: bool, why: str) -> None:
    caplog.set_level(logging.WARNING)
    r = asyncio.run(spoof_round(tmp_path / "s.db", n=N, adapter_key=KEY, genuine_key=KEY, spoofer_key=spoofer_key,
                                replay=replay))
    print(f"\nspoofer, signed link ({why}): stored {r.spoofed_stored} of {N}; genuine {r.genuine_stored}; "
          f"refused {r.link.refused}")
    assert r.spoofed_stored == 0
    assert r.genuine_stored == len(GENUINE_SEQS) + 1
    if replay:  # the heartbeat and the three readings sent again; the spoofer's own frames are unsigned
        assert r.link.refused["old timestamp"] == 1 + len(GENUINE_SEQS)
        assert r.link.refused["unsigned"] == N
    else:
        assert r.link.refused[why] == N + 1
    assert r.link.refused["spoofed"] == 0  # with signing the key decides, not the address
    assert len(_refusal_lines(caplog)) == 1
