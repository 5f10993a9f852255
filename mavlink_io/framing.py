"""Cutting MAVLink frames out of a byte stream (TCP, serial), wherever the reads split them.

A datagram is one or more whole frames; a stream is not: a read may end in the middle of a frame, and a radio
may insert noise. :class:`StreamFramer` keeps the unfinished tail between reads, checks each candidate frame's
CRC (with the message's CRC extra) and, on a bad or unknown frame, moves one byte on and looks for the next
start byte, so noise costs the frames it touches and nothing after them; a noise start byte announcing a long
frame does not hold back whole frames already received behind it. Sans-IO: bytes in, frames out.
"""

from __future__ import annotations

from mavlink_io.dialect import mars as mavlink

#: Longest frame: a v2 header (10), 255 payload bytes, CRC (2) and the signature (13).
MAX_FRAME = 10 + 255 + 2 + 13
_MAGICS = (mavlink.PROTOCOL_MARKER_V2, mavlink.PROTOCOL_MARKER_V1)


def frame_size(buf: bytes | bytearray, i: int = 0) -> int | None:
    """The length of the frame starting at ``buf[i]`` (a start byte), or ``None`` if its header is not all here."""
    magic = buf[i]
    if magic == mavlink.PROTOCOL_MARKER_V2:
        if len(buf) - i < 3:
            return None
        return 12 + buf[i + 1] + (13 if buf[i + 2] & mavlink.MAVLINK_IFLAG_SIGNED else 0)
    if len(buf) - i < 2:
        return None
    return 8 + buf[i + 1]


def frame_ok(frame: bytes | bytearray) -> bool:
    """Whether ``frame`` is a whole frame of a known message with a good CRC (the signature is not checked)."""
    if frame[0] == mavlink.PROTOCOL_MARKER_V2:
        if len(frame) < 12:
            return False
        msg_id = frame[7] | (frame[8] << 8) | (frame[9] << 16)
        body_end = 10 + frame[1]
    else:
        if len(frame) < 8:
            return False
        msg_id = frame[5]
        body_end = 6 + frame[1]
    msgtype = mavlink.mavlink_map.get(msg_id)
    if msgtype is None or len(frame) < body_end + 2:
        return False
    crc = mavlink.x25crc(bytes(frame[1:body_end]))
    crc.accumulate(bytes([msgtype.crc_extra]))
    return crc.crc == frame[body_end] | (frame[body_end + 1] << 8)


def _next_whole_frame(buf: bytearray, start: int) -> int | None:
    """Where the first whole, valid frame at or after ``start`` begins, if one is already in ``buf``."""
    n = len(buf)
    for k in range(start, n):
        if buf[k] in _MAGICS:
            size = frame_size(buf, k)
            if size is not None and k + size <= n and frame_ok(bytes(buf[k:k + size])):
                return k
    return None


class StreamFramer:
    """Feed bytes as they arrive; get the whole, CRC-valid frames completed by them. ``junk_bytes`` counts what
    was skipped (noise, broken or unknown frames)."""

    def __init__(self) -> None:
        self._buf = bytearray()
        self.junk_bytes = 0
        self.frames = 0

    @property
    def pending(self) -> int:
        """Bytes held for a frame not finished yet."""
        return len(self._buf)

    def feed(self, data: bytes) -> list[bytes]:
        buf = self._buf
        buf += data
        out: list[bytes] = []
        i = 0
        n = len(buf)
        while i < n:
            if buf[i] not in _MAGICS:
                j = min((k for k in (buf.find(m, i) for m in _MAGICS) if k >= 0), default=n)
                self.junk_bytes += j - i
                i = j
                continue
            size = frame_size(buf, i)
            if size is None or i + size > n:
                later = _next_whole_frame(buf, i + 1)
                if later is None:
                    break  # wait for the rest
                # a whole valid frame starts inside this unfinished one: the start byte here was noise (else
                # one noise byte announcing 255 bytes would hold back every frame behind it until they came)
                self.junk_bytes += later - i
                i = later
                continue
            frame = bytes(buf[i:i + size])
            if frame_ok(frame):
                out.append(frame)
                i += size
            else:  # not a frame after all (noise that looked like a start byte): resynchronise one byte on
                self.junk_bytes += 1
                i += 1
        del buf[:i]
        self.frames += len(out)
        return out
