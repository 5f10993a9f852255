"""The committed dialect module is exactly what mavgen makes of mars.xml, and its messages work on the wire."""

from __future__ import annotations

import pytest

from mavlink_io.dialect import generate
from mavlink_io.dialect import mars as mavlink


@pytest.mark.timeout(60)
def test_regeneration_matches_the_committed_module() -> None:
    assert generate.MODULE.read_text(encoding="utf-8") == generate.generate_source()
    assert generate.main(["--check"]) == 0


def test_detection_ids_are_private_and_round_trip() -> None:
    assert mavlink.MAVLINK_MSG_ID_MARS_DETECTION == 52000
    assert mavlink.MAVLINK_MSG_ID_MARS_DETECTION_ACK == 52001
    tx = mavlink.MAVLink(None, srcSystem=3, srcComponent=1)
    data = tx.mars_detection_ack_encode(250, 190, 77).pack(tx)
    rx = mavlink.MAVLink(None)
    (msg,) = rx.parse_buffer(data)
    assert (msg.get_type(), msg.target_system, msg.seq, msg.get_srcSystem()) == ("MARS_DETECTION_ACK", 250, 77, 3)
