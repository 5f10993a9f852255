"""Reading CoT from the wire, assuming it is hostile: frame splitting and parsing to :class:`~api.tak.cot.Cot`.

:class:`FrameSplitter` is sans-IO: it is fed stream bytes and returns whole frames, XML (``...</event>``) or TAK
protocol version 1 stream frames (``0xbf``, varint length, payload), whichever each frame is, so one reader
serves both encodings. :func:`parse_frame` turns one frame (or one UDP datagram, also mesh-framed) into a
:class:`Cot`, or raises :class:`CotError` with a short ``reason``. XML goes through ``defusedxml`` with DTDs
forbidden: no entity expansion, no external entities.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET

from defusedxml import DefusedXmlException
from defusedxml.ElementTree import fromstring
from google.protobuf.message import DecodeError
from takproto.proto import TakMessage

from api.tak.cot import MESH_HEADER, PROTO_MAGIC, Cot, parse_time

#: The largest frame read (a CoT event is a few hundred bytes; a long route a few kB).
MAX_FRAME_BYTES = 64 * 1024
_TYPE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")
_MAX_UID = 256
_TYPED = {"contact", "__group", "status", "track", "takv", "precisionlocation"}
_END = b"</event>"


class CotError(ValueError):
    """A frame that is not a usable CoT event; ``reason`` is one of ``malformed``, ``hostile``, ``oversize``."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


def _read_varint(buf: bytes | bytearray, at: int) -> tuple[int, int] | None:
    """``(value, next index)`` of the varint at ``buf[at:]``, ``None`` if incomplete."""
    value = shift = 0
    for i in range(at, min(len(buf), at + 10)):
        value |= (buf[i] & 0x7F) << shift
        if not buf[i] & 0x80:
            return value, i + 1
        shift += 7
    if len(buf) - at >= 10:
        raise CotError("malformed", "protobuf frame length is not a varint")
    return None


class FrameSplitter:
    """Whole CoT frames out of a byte stream (``feed`` returns those completed by the new bytes)."""

    def __init__(self, max_frame: int = MAX_FRAME_BYTES) -> None:
        self.max_frame = max_frame
        self._buf = bytearray()

    def feed(self, data: bytes) -> list[bytes]:
        """Frames completed by ``data``; raises :class:`CotError` ("oversize", "malformed") when the stream cannot
        be split any more (the caller drops the connection: there is no safe place to resynchronise)."""
        self._buf += data
        frames: list[bytes] = []
        buf = self._buf
        while True:
            start = 0
            while start < len(buf) and buf[start] in b" \t\r\n\x00":
                start += 1
            del buf[:start]
            if not buf:
                return frames
            if buf[0] == PROTO_MAGIC:
                got = _read_varint(buf, 1)
                if got is None:
                    return frames
                size, at = got
                if size > self.max_frame:
                    raise CotError("oversize", f"protobuf frame of {size} bytes (limit {self.max_frame})")
                if len(buf) < at + size:
                    return frames
                frames.append(bytes(buf[:at + size]))
                del buf[:at + size]
            elif buf[0] == ord("<"):
                end = buf.find(_END)
                if end < 0:
                    if len(buf) > self.max_frame:
                        raise CotError("oversize", f"XML frame longer than {self.max_frame} bytes without </event>")
                    return frames
                stop = end + len(_END)
                if stop > self.max_frame:
                    raise CotError("oversize", f"XML frame of {stop} bytes (limit {self.max_frame})")
                frames.append(bytes(buf[:stop]))
                del buf[:stop]
            else:
                raise CotError("malformed", f"stream byte 0x{buf[0]:02x} starts neither XML nor a protobuf frame")


def _float(value: str | float | None, name: str, low: float, high: float) -> float:
    try:
        x = float(value) if value is not None else math.nan
    except (TypeError, ValueError):
        raise CotError("malformed", f"{name} is not a number: {str(value)[:40]!r}") from None
    if not math.isfinite(x) or not low <= x <= high:
        raise CotError("malformed", f"{name} = {x!r} is outside [{low}, {high}]")
    return x


def _check_ids(uid: str, kind: str) -> None:
    if not uid or len(uid) > _MAX_UID or any(ord(ch) < 32 for ch in uid):
        raise CotError("malformed", f"uid is missing, too long or has control characters: {uid[:40]!r}")
    if not _TYPE.match(kind):
        raise CotError("malformed", f"type {kind[:40]!r} is not a CoT type")


def _from_xml(frame: bytes) -> Cot:
    try:
        root = fromstring(frame, forbid_dtd=True, forbid_entities=True, forbid_external=True)
    except DefusedXmlException as exc:
        raise CotError("hostile", f"refused XML: {type(exc).__name__}") from None
    except ET.ParseError as exc:
        raise CotError("malformed", f"bad XML: {exc}") from None
    if root.tag != "event":
        raise CotError("malformed", f"root element is <{root.tag[:40]}>, not <event>")
    uid, kind = root.get("uid", ""), root.get("type", "")
    _check_ids(uid, kind)
    point = root.find("point")
    if point is None:
        raise CotError("malformed", "no <point>")
    try:
        t_s, stale_s = parse_time(root.get("time", "")), parse_time(root.get("stale", ""))
        start_s = parse_time(root.get("start", "")) if root.get("start") else None
    except ValueError as exc:
        raise CotError("malformed", str(exc)) from None
    fields: dict[str, object] = {}
    detail = root.find("detail")
    rest: list[str] = []
    if detail is not None:
        for child in detail:
            if child.tag == "contact":
                fields["callsign"] = child.get("callsign", "")[:128]
                fields["endpoint"] = child.get("endpoint", "")[:128]
            elif child.tag == "__group":
                fields["group_name"], fields["group_role"] = child.get("name", "")[:64], child.get("role", "")[:64]
            elif child.tag == "status" and child.get("battery") is not None:
                fields["battery"] = int(_float(child.get("battery"), "battery", 0, 100))
            elif child.tag == "track":
                fields["course_deg"] = _float(child.get("course", 0), "course", -360, 360)
                fields["speed_m_s"] = _float(child.get("speed", 0), "speed", -1e6, 1e6)
            elif child.tag == "takv":
                fields["takv"] = tuple(child.get(k, "")[:64] for k in ("device", "platform", "os", "version"))
            elif child.tag not in _TYPED:
                rest.append(ET.tostring(child, encoding="unicode"))
    return Cot(uid=uid, type=kind, how=root.get("how", "")[:16],
               lat_deg=_float(point.get("lat"), "lat", -90, 90), lon_deg=_float(point.get("lon"), "lon", -180, 180),
               hae_m=_float(point.get("hae", "9999999"), "hae", -1e7, 1e7),
               ce_m=_float(point.get("ce", "9999999"), "ce", 0, 1e7), le_m=_float(point.get("le", "9999999"), "le", 0, 1e7),
               time_s=t_s, start_s=start_s, stale_s=stale_s, xml_detail="".join(rest), **fields)  # type: ignore[arg-type]


def _from_message(payload: bytes) -> Cot:
    msg = TakMessage()
    try:
        msg.ParseFromString(payload)
    except DecodeError as exc:
        raise CotError("malformed", f"bad protobuf: {exc}") from None
    if not msg.HasField("cotEvent"):
        raise CotError("malformed", "protobuf frame without a cotEvent")
    ev = msg.cotEvent
    _check_ids(ev.uid, ev.type)
    d = ev.detail
    if d.xmlDetail:
        try:
            fromstring(f"<detail>{d.xmlDetail}</detail>", forbid_dtd=True, forbid_entities=True, forbid_external=True)
        except DefusedXmlException as exc:
            raise CotError("hostile", f"refused xmlDetail: {type(exc).__name__}") from None
        except ET.ParseError as exc:
            raise CotError("malformed", f"bad xmlDetail: {exc}") from None
    return Cot(
        uid=ev.uid, type=ev.type, how=ev.how[:16],
        lat_deg=_float(ev.lat, "lat", -90, 90), lon_deg=_float(ev.lon, "lon", -180, 180),
        hae_m=_float(ev.hae, "hae", -1e7, 1e7), ce_m=_float(ev.ce, "ce", 0, 1e7), le_m=_float(ev.le, "le", 0, 1e7),
        time_s=ev.sendTime / 1000, start_s=ev.startTime / 1000, stale_s=ev.staleTime / 1000,
        callsign=d.contact.callsign[:128] if d.HasField("contact") else "",
        endpoint=d.contact.endpoint[:128] if d.HasField("contact") else "",
        group_name=d.group.name[:64] if d.HasField("group") else "",
        group_role=d.group.role[:64] if d.HasField("group") else "",
        battery=int(d.status.battery) if d.HasField("status") else None,
        course_deg=_float(d.track.course, "course", -360, 360) if d.HasField("track") else None,
        speed_m_s=_float(d.track.speed, "speed", -1e6, 1e6) if d.HasField("track") else None,
        takv=(d.takv.device, d.takv.platform, d.takv.os, d.takv.version) if d.HasField("takv") else None,
        xml_detail=d.xmlDetail,
    )


def parse_frame(frame: bytes, *, max_frame: int = MAX_FRAME_BYTES) -> Cot:
    """One CoT event from an XML frame, a stream-framed or mesh-framed protobuf, or raise :class:`CotError`."""
    if len(frame) > max_frame:
        raise CotError("oversize", f"frame of {len(frame)} bytes (limit {max_frame})")
    if frame[:3] == MESH_HEADER:
        return _from_message(frame[3:])
    if frame[:1] == bytes((PROTO_MAGIC,)):
        got = _read_varint(frame, 1)
        if got is None or got[1] + got[0] != len(frame):
            raise CotError("malformed", "protobuf stream frame length does not match")
        return _from_message(frame[got[1]:])
    if frame.lstrip()[:1] == b"<":
        return _from_xml(frame)
    raise CotError("malformed", "neither XML nor TAK protobuf")


def detail_elements(cot: Cot) -> list[ET.Element]:
    """The untyped detail elements of ``cot`` (``xml_detail``), parsed (it was checked when ``cot`` was read)."""
    if not cot.xml_detail:
        return []
    try:
        root = fromstring(f"<detail>{cot.xml_detail}</detail>", forbid_dtd=True, forbid_entities=True,
                          forbid_external=True)
    except (DefusedXmlException, ET.ParseError):
        return []
    return list(root)
