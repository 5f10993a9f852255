"""Wire <-> domain conversions: the only module that knows MAVLink's integer units.

Everything outside this module speaks SI units with the unit in the name (``lat_deg``, ``alt_m``, ``t_s``).
Here they become the wire's degE7, millimetres, centidegrees and microseconds, and back.

* :class:`Codec` packs messages with one identity (system id, component id, a rolling sequence number) and
  parses datagrams (each UDP datagram is parsed on its own, so one corrupt datagram never desynchronises the
  next one).
* :func:`item_to_int`/:func:`item_to_legacy` and :func:`item_from_wire` convert :class:`MissionItem` to and from
  ``MISSION_ITEM_INT`` and the deprecated ``MISSION_ITEM``.
* :class:`Detection`, :class:`Position` and :class:`Battery` are the SI views of ``MARS_DETECTION``,
  ``GLOBAL_POSITION_INT`` and ``SYS_STATUS``/``BATTERY_STATUS``, with encoders for the vehicle side.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from typing import Any, TypeAlias

from mavlink_io.dialect import mars as mavlink
from mavlink_io.framing import frame_size
from mavlink_io.items import MissionItem

INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1

#: A decoded or to-be-packed pymavlink message. Typed ``Any`` because the generated classes carry their fields
#: as dynamic attributes (``msg.seq``, ``msg.lat``) that a type checker cannot see.
Message: TypeAlias = Any


# --- unit helpers -------------------------------------------------------------------------------------------

def deg_to_e7(deg: float) -> int:
    """Degrees to the wire's degE7 (rounded, clamped to int32; NaN becomes 0)."""
    if not math.isfinite(deg):
        return 0
    return max(INT32_MIN, min(INT32_MAX, round(deg * 1e7)))


def e7_to_deg(value: int) -> float:
    return float(value) / 1e7


def m_to_mm(m: float) -> int:
    """Metres to millimetres (rounded, clamped to int32; NaN becomes 0)."""
    if not math.isfinite(m):
        return 0
    return max(INT32_MIN, min(INT32_MAX, round(m * 1000.0)))


def mm_to_m(value: int) -> float:
    return float(value) / 1000.0


def cdeg_to_deg(value: int) -> float:
    return float(value) / 100.0


def deg_to_cdeg(deg: float) -> int:
    return round(deg * 100.0)


def usec_to_s(value: int) -> float:
    return float(value) / 1e6


def s_to_usec(t_s: float) -> int:
    return max(0, round(t_s * 1e6))


# --- packing and parsing ------------------------------------------------------------------------------------

class Codec:
    """One MAVLink 2 identity: encodes with ``system_id``/``component_id`` and parses datagrams.

    ``codec.mav`` is the generated :class:`mavlink.MAVLink` object; use its ``*_encode`` methods to build
    messages and :meth:`pack` to turn them into bytes (the sequence number advances on every pack).
    """

    def __init__(self, system_id: int, component_id: int) -> None:
        if not (0 <= system_id <= 255 and 0 <= component_id <= 255):
            raise ValueError(f"system/component id must be 0..255, got {system_id}/{component_id}")
        self.mav = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self.system_id = system_id
        self.component_id = component_id
        self._parser: mavlink.MAVLink | None = None

    def pack(self, msg: Message) -> bytes:
        data: bytes = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        return data

    @staticmethod
    def parse(datagram: bytes) -> list[Message]:
        """All valid messages in one datagram (bad bytes and unknown messages are skipped)."""
        return _decode(_new_parser(), datagram)

    def decode(self, datagram: bytes) -> list[Message]:
        """Like :meth:`parse`, with a parser kept between calls (faster); a partial message left at the end
        of a datagram is discarded, so one datagram never affects the next."""
        return self.decode_checked(datagram)[0]

    def decode_checked(self, datagram: bytes) -> tuple[list[Message], bool]:
        """:meth:`decode`, and whether the datagram held anything that is not a valid, known message (junk
        bytes, a bad CRC, a truncated frame, an unknown id, or nothing at all)."""
        if self._parser is None:
            self._parser = _new_parser()
        return _decode_checked(self._parser, datagram)


def _new_parser() -> mavlink.MAVLink:
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    return parser


def _decode(parser: mavlink.MAVLink, datagram: bytes) -> list[Message]:
    return _decode_checked(parser, datagram)[0]


def split_frames(datagram: bytes) -> list[bytes] | None:
    """Split a datagram of whole MAVLink frames (v2 0xFD, v1 0xFE) by their length bytes; ``None`` if it is not
    exactly that (junk, a truncated frame), for the byte-by-byte parser to sort out."""
    out: list[bytes] = []
    i, n = 0, len(datagram)
    while i < n:
        if datagram[i] not in (mavlink.PROTOCOL_MARKER_V2, mavlink.PROTOCOL_MARKER_V1):
            return None
        size = frame_size(datagram, i)
        if size is None or i + size > n:
            return None
        out.append(datagram[i:i + size])
        i += size
    return out


def _decode_checked(parser: mavlink.MAVLink, datagram: bytes) -> tuple[list[Message], bool]:
    frames = split_frames(datagram)
    if frames:
        # Fast path: the generated codec's own decode() (CRC check, unpack) frame by frame, skipping the
        # byte-at-a-time stream parser, which is most of the cost of a datagram.
        good: list[Message] = []
        bad = False
        for frame in frames:
            try:
                good.append(parser.decode(bytearray(frame)))
            except (mavlink.MAVError, struct.error, IndexError):
                bad = True
        return good, bad
    bad = False
    try:
        msgs = parser.parse_buffer(datagram) or []
    except mavlink.MAVError:
        msgs, bad = [], True
    if parser.buf_len() or parser.have_prefix_error:
        bad = True
        parser.buf = bytearray()
        parser.buf_index = 0
        parser.expected_length = mavlink.HEADER_LEN_V1 + 2
        parser.have_prefix_error = False
    good = [m for m in msgs if not isinstance(m, mavlink.MAVLink_bad_data)]
    return good, bad or not good or len(good) != len(msgs)


# --- mission items ------------------------------------------------------------------------------------------

def item_to_int(mav: mavlink.MAVLink, item: MissionItem, *, target_system: int,
                target_component: int) -> mavlink.MAVLink_mission_item_int_message:
    """``MISSION_ITEM_INT`` for ``item`` (positions in degE7, altitude in metres as float32).

    MARS writes only global frames; x/y of any other frame are carried with the same degE7 scale so that
    round trips are exact.
    """
    x, y = deg_to_e7(item.lat_deg), deg_to_e7(item.lon_deg)
    return mav.mission_item_int_encode(
        target_system, target_component, item.seq, int(item.frame), int(item.command), int(bool(item.current)),
        int(bool(item.autocontinue)), item.param1, item.param2, item.param3, item.param4, x, y, item.alt_m,
        int(item.mission_type),
    )


def item_to_legacy(mav: mavlink.MAVLink, item: MissionItem, *, target_system: int,
                   target_component: int) -> mavlink.MAVLink_mission_item_message:
    """The deprecated ``MISSION_ITEM`` (positions as float32 degrees: about 0.4 m precision)."""
    return mav.mission_item_encode(
        target_system, target_component, item.seq, int(item.frame), int(item.command), int(bool(item.current)),
        int(bool(item.autocontinue)), item.param1, item.param2, item.param3, item.param4, item.lat_deg,
        item.lon_deg, item.alt_m, int(item.mission_type),
    )


def item_from_wire(msg: Message) -> MissionItem:
    """A :class:`MissionItem` from ``MISSION_ITEM_INT`` or the legacy ``MISSION_ITEM``."""
    name = msg.get_type()
    if name == "MISSION_ITEM_INT":
        lat, lon = e7_to_deg(msg.x), e7_to_deg(msg.y)
    elif name == "MISSION_ITEM":
        lat, lon = float(msg.x), float(msg.y)
    else:
        raise ValueError(f"expected MISSION_ITEM_INT or MISSION_ITEM, got {name}")
    return MissionItem(
        seq=int(msg.seq), command=int(msg.command), frame=int(msg.frame), current=bool(msg.current),
        autocontinue=bool(msg.autocontinue), param1=float(msg.param1), param2=float(msg.param2),
        param3=float(msg.param3), param4=float(msg.param4), lat_deg=lat, lon_deg=lon, alt_m=float(msg.z),
        mission_type=int(getattr(msg, "mission_type", 0)),
    )


# --- telemetry views ----------------------------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class Detection:
    """``MARS_DETECTION`` in SI units. ``row``/``col`` are -1 when the sender did not know the cell."""

    seq: int
    time_s: float
    lat_deg: float
    lon_deg: float
    alt_m: float
    row: int
    col: int
    present: bool
    confidence: float  # 0..1


def detection_to_wire(mav: mavlink.MAVLink, det: Detection, *, target_system: int = 0,
                      target_component: int = 0) -> mavlink.MAVLink_mars_detection_message:
    confidence = max(0, min(100, round(det.confidence * 100.0)))
    result = mavlink.MARS_DETECTION_RESULT_PRESENT if det.present else mavlink.MARS_DETECTION_RESULT_ABSENT
    return mav.mars_detection_encode(
        target_system, target_component, det.seq, s_to_usec(det.time_s), deg_to_e7(det.lat_deg),
        deg_to_e7(det.lon_deg), m_to_mm(det.alt_m), det.row, det.col, result, confidence,
    )


def detection_from_wire(msg: Message) -> Detection:
    return Detection(
        seq=int(msg.seq), time_s=usec_to_s(msg.time_usec), lat_deg=e7_to_deg(msg.lat), lon_deg=e7_to_deg(msg.lon),
        alt_m=mm_to_m(msg.alt), row=int(msg.row), col=int(msg.col),
        present=msg.result == mavlink.MARS_DETECTION_RESULT_PRESENT,
        confidence=min(int(msg.confidence), 100) / 100.0,  # the field is 0-100 %; more is a corrupt sender
    )


def detection_ack_to_wire(mav: mavlink.MAVLink, seq: int, *, target_system: int,
                          target_component: int) -> mavlink.MAVLink_mars_detection_ack_message:
    return mav.mars_detection_ack_encode(target_system, target_component, seq)


@dataclass(frozen=True, slots=True)
class Position:
    """``GLOBAL_POSITION_INT`` in SI units: ``alt_m`` above mean sea level, ``relative_alt_m`` above home,
    velocities north/east/down in m/s, ``heading_deg`` in [0, 360) or NaN when unknown."""

    time_s: float
    lat_deg: float
    lon_deg: float
    alt_m: float
    relative_alt_m: float
    vn_m_s: float = 0.0
    ve_m_s: float = 0.0
    vd_m_s: float = 0.0
    heading_deg: float = math.nan


def position_to_wire(mav: mavlink.MAVLink, pos: Position) -> mavlink.MAVLink_global_position_int_message:
    hdg = 65535 if math.isnan(pos.heading_deg) else deg_to_cdeg(pos.heading_deg % 360.0) % 36000
    return mav.global_position_int_encode(
        round(pos.time_s * 1000.0) & 0xFFFFFFFF, deg_to_e7(pos.lat_deg), deg_to_e7(pos.lon_deg),
        m_to_mm(pos.alt_m), m_to_mm(pos.relative_alt_m), round(pos.vn_m_s * 100),
        round(pos.ve_m_s * 100), round(pos.vd_m_s * 100), hdg,
    )


def position_from_wire(msg: Message) -> Position:
    hdg = math.nan if msg.hdg == 65535 else cdeg_to_deg(msg.hdg)
    return Position(
        time_s=msg.time_boot_ms / 1000.0, lat_deg=e7_to_deg(msg.lat), lon_deg=e7_to_deg(msg.lon),
        alt_m=mm_to_m(msg.alt), relative_alt_m=mm_to_m(msg.relative_alt), vn_m_s=msg.vx / 100.0,
        ve_m_s=msg.vy / 100.0, vd_m_s=msg.vz / 100.0, heading_deg=hdg,
    )


@dataclass(frozen=True, slots=True)
class Battery:
    """Battery state: ``remaining_pct`` in 0..100 (NaN when unknown), ``voltage_v`` (NaN when unknown)."""

    remaining_pct: float
    voltage_v: float


def battery_from_wire(msg: Message) -> Battery:
    """From ``SYS_STATUS`` (battery_remaining %, voltage_battery mV) or ``BATTERY_STATUS`` (voltages mV)."""
    name = msg.get_type()
    if name == "SYS_STATUS":  # battery_remaining: -1 unknown, 0-100 %; anything else is not a percentage
        pct = float(msg.battery_remaining) if 0 <= msg.battery_remaining <= 100 else math.nan
        volt = math.nan if msg.voltage_battery == 65535 else msg.voltage_battery / 1000.0
        return Battery(pct, volt)
    if name == "BATTERY_STATUS":
        pct = float(msg.battery_remaining) if 0 <= msg.battery_remaining <= 100 else math.nan
        cells = [v for v in msg.voltages if v != 65535]
        volt = sum(cells) / 1000.0 if cells else math.nan
        return Battery(pct, volt)
    raise ValueError(f"expected SYS_STATUS or BATTERY_STATUS, got {name}")


def fields(msg: Message) -> dict[str, Any]:
    """The message as a plain dict (for logs and tests)."""
    out: dict[str, Any] = msg.to_dict()
    return out
