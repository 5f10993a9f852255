"""Frames cut out of a byte stream: however reads split the bytes and whatever noise lies between frames, every
whole frame comes out once, in order, and noise costs nothing but itself."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from mavlink_io.codec import Codec
from mavlink_io.dialect import mars as mavlink
from mavlink_io.framing import StreamFramer, frame_ok
from mavlink_io.signing import sign_outgoing

VEHICLE = Codec(1, 1)
m = VEHICLE.mav


def _frames(n: int, *, signed: bool = False) -> list[bytes]:
    codec = Codec(1, 1)
    if signed:
        sign_outgoing(codec.mav, bytes(range(32)))
    out = []
    for i in range(n):
        msg = [codec.mav.heartbeat_encode(2, 12, 0, 0, 4),
               codec.mav.mars_detection_encode(250, 190, i, i * 1000, 473977000, 85458000, 500000, 1, 2, 1, 90),
               codec.mav.mission_item_reached_encode(i),
               codec.mav.statustext_encode(4, f"status {i}".encode())][i % 4]
        out.append(codec.pack(msg))
    return out


def _split(data: bytes, cuts: list[int]) -> list[bytes]:
    points = sorted({c % (len(data) + 1) for c in cuts})
    pieces, last = [], 0
    for p in [*points, len(data)]:
        pieces.append(data[last:p])
        last = p
    return pieces


@settings(max_examples=150, deadline=None)
@given(n=st.integers(1, 12), signed=st.booleans(), cuts=st.lists(st.integers(0, 10**6), max_size=40))
def test_any_split_gives_back_every_frame_in_order(n: int, signed: bool, cuts: list[int]) -> None:
    frames = _frames(n, signed=signed)
    framer = StreamFramer()
    got: list[bytes] = []
    for piece in _split(b"".join(frames), cuts):
        got += framer.feed(piece)
    assert got == frames
    assert framer.junk_bytes == 0 and framer.pending == 0


@settings(max_examples=150, deadline=None)
@given(n=st.integers(2, 10), noise=st.lists(st.binary(min_size=1, max_size=40), min_size=1, max_size=10),
       where=st.lists(st.integers(0, 100), min_size=1, max_size=10), cuts=st.lists(st.integers(0, 10**6), max_size=20))
def test_noise_between_frames_costs_only_itself(n: int, noise: list[bytes], where: list[int],
                                                cuts: list[int]) -> None:
    frames = _frames(n)
    stream: list[bytes] = []
    gaps = {w % (n + 1): noise[i % len(noise)] for i, w in enumerate(where)}
    for i, frame in enumerate(frames):
        stream.append(gaps.get(i, b""))
        stream.append(frame)
    stream.append(gaps.get(n, b""))
    stream.append(frames[0])  # a frame after trailing noise flushes a noise "start byte" that waits for more
    framer = StreamFramer()
    got: list[bytes] = []
    for piece in _split(b"".join(stream), cuts):
        got += framer.feed(piece)
    # noise can only ever add a frame if it holds a whole valid one (16-bit CRC plus a known id): not from these
    assert [f for f in got if f in frames] == [*frames, frames[0]]
    assert framer.junk_bytes >= 1


def test_a_corrupt_frame_is_skipped_and_the_next_one_kept() -> None:
    a, b, c = _frames(3)
    broken = bytearray(b)
    broken[12] ^= 0xFF  # a payload byte: the CRC no longer matches
    assert not frame_ok(bytes(broken)) and frame_ok(b)
    framer = StreamFramer()
    assert framer.feed(a + bytes(broken) + c) == [a, c]
    assert framer.junk_bytes >= 1


def test_unknown_message_ids_are_not_frames() -> None:
    frame = bytearray(_frames(1)[0])
    frame[7] = 0xEE  # message id 0xEE (238) is not in common.xml
    frame[8] = 0xEE
    assert mavlink.mavlink_map.get(0xEEEE) is None
    assert not frame_ok(bytes(frame))
