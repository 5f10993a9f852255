"""Hostile and malformed CoT: each is refused with a reason, and the stream splitter stays bounded."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from api.tak.cot import Cot, to_mesh, to_stream, to_xml
from api.tak.parse import MAX_FRAME_BYTES, CotError, FrameSplitter, parse_frame

T = 1_797_000_000.0
GOOD = Cot(uid="ANDROID-1", type="a-f-G-U-C", lat_deg=47.3978, lon_deg=8.5457, time_s=T, stale_s=T + 60,
           callsign="Alpha", group_name="Cyan", group_role="Team Member")
EVENT = ('<event version="2.0" uid="{uid}" type="{type}" how="m-g" time="2026-12-15T17:00:00Z" '
         'start="2026-12-15T17:00:00Z" stale="2026-12-15T17:05:00Z"><point lat="{lat}" lon="{lon}" hae="0" ce="5" '
         'le="5"/><detail/></event>')


def _event(**fields: str) -> bytes:
    values = {"uid": "u1", "type": "a-h-G", "lat": "47.39", "lon": "8.54", **fields}
    return EVENT.format(**values).encode()


HOSTILE = {
    "billion laughs": ((b'<?xml version="1.0"?><!DOCTYPE lolz [<!ENTITY lol "lol"><!ENTITY lol2 "&lol;&lol;&lol;">]>'
                       b'<event uid="x" type="a-h-G"><point lat="1" lon="1"/>&lol2;</event>'), "hostile"),
    "external entity": ((b'<?xml version="1.0"?><!DOCTYPE e [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
                        b'<event uid="&x;" type="a-h-G"></event>'), "hostile"),
    "not xml": (b"<event uid='x' <<<</event>", "malformed"),
    "wrong root": (b"<evil><point lat='1' lon='1'/></evil></event>", "malformed"),
    "no point": ((b'<event version="2.0" uid="u" type="a-h-G" time="2026-12-15T17:00:00Z" '
                 b'stale="2026-12-15T17:00:00Z"></event>'), "malformed"),
    "lat not a number": (_event(lat="north"), "malformed"),
    "lat out of range": (_event(lat="91"), "malformed"),
    "lon is nan": (_event(lon="nan"), "malformed"),
    "bad type": (_event(type="a h G; drop"), "malformed"),
    "empty uid": (_event(uid=""), "malformed"),
    "control chars in uid": (_event(uid="a&#1;b"), "malformed"),
    "bad time": (_event().replace(b'time="2026-12-15T17:00:00Z"', b'time="yesterday"'), "malformed"),
    "huge": (_event(uid="u" * 10).replace(b"<detail/>", b"<detail>" + b"x" * MAX_FRAME_BYTES + b"</detail>"),
             "oversize"),
    "protobuf garbage": (b"\xbf\x05\xff\xff\xff\xff\xff", "malformed"),
    "mesh garbage": (b"\xbf\x01\xbf\xff\xff\xff", "malformed"),
    "neither": (b"\x00\x01binary", "malformed"),
}


@pytest.mark.parametrize("name", sorted(HOSTILE))
def test_hostile_frames_are_refused_with_a_reason(name: str) -> None:
    frame, reason = HOSTILE[name]
    with pytest.raises(CotError) as info:
        parse_frame(frame)
    assert info.value.reason == reason


def test_protobuf_with_hostile_xml_detail_is_refused() -> None:
    bomb = '<!DOCTYPE d [<!ENTITY a "aaaa">]><x>&a;</x>'
    with pytest.raises(CotError) as info:
        parse_frame(to_stream(Cot(**{**_fields(GOOD), "xml_detail": bomb})))
    assert info.value.reason in ("hostile", "malformed")


def _fields(cot: Cot) -> dict[str, object]:
    return {f: getattr(cot, f) for f in cot.__slots__}  # type: ignore[attr-defined]


def test_good_frames_in_every_encoding() -> None:
    for frame in (to_xml(GOOD), to_stream(GOOD), to_mesh(GOOD)):
        cot = parse_frame(frame)
        assert (cot.uid, cot.type, cot.callsign, cot.group_name) == ("ANDROID-1", "a-f-G-U-C", "Alpha", "Cyan")


@given(st.lists(st.sampled_from(["xml", "proto"]), min_size=1, max_size=8), st.integers(1, 97))
def test_splitter_finds_every_frame_whatever_the_chunking(kinds: list[str], chunk: int) -> None:
    frames = [to_xml(GOOD) if k == "xml" else to_stream(GOOD) for k in kinds]
    data = b"\n".join(frames)
    splitter = FrameSplitter()
    got: list[bytes] = []
    for i in range(0, len(data), chunk):
        got.extend(splitter.feed(data[i:i + chunk]))
    assert got == frames


def test_splitter_refuses_an_endless_frame_instead_of_growing() -> None:
    splitter = FrameSplitter(max_frame=4096)
    splitter.feed(b"<event uid='x'>")
    with pytest.raises(CotError) as info:
        for _ in range(10):
            splitter.feed(b"y" * 1000)
    assert info.value.reason == "oversize"
    with pytest.raises(CotError):
        FrameSplitter(max_frame=4096).feed(b"\xbf\xff\xff\x01")  # announces 32 kB


def test_splitter_refuses_a_stream_of_junk() -> None:
    with pytest.raises(CotError):
        FrameSplitter().feed(b"GET / HTTP/1.1\r\n")
