"""One Cursor on Target event and its two encodings: TAK protocol version 0 (XML) and version 1 (protobuf).

:class:`Cot` holds what the TAK ``Detail`` protobuf types (contact, group, status, takv, track) and keeps every
other detail element as an XML fragment (``xml_detail``, as the protobuf's ``xmlDetail`` field does), so the
two encodings carry the same content. Pure: no sockets, no clock (times are arguments, UNIX seconds).
"""

from __future__ import annotations

import math
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from xml.sax.saxutils import quoteattr

from takproto.proto import TakMessage

#: CoT's "unknown" for hae, ce and le.
UNKNOWN = 9999999.0
XML_DECLARATION = b'<?xml version="1.0" encoding="UTF-8" standalone="yes"?>'
PROTO_MAGIC = 0xBF
MESH_HEADER = bytes((PROTO_MAGIC, 0x01, PROTO_MAGIC))


def iso_time(t_s: float) -> str:
    """CoT time text of UNIX seconds ``t_s``: ``2026-12-15T17:52:13.123Z`` (UTC, milliseconds)."""
    stamp = datetime.fromtimestamp(round(t_s * 1000) / 1000, tz=UTC)
    return stamp.strftime("%Y-%m-%dT%H:%M:%S.") + f"{stamp.microsecond // 1000:03d}Z"


def parse_time(text: str) -> float:
    """UNIX seconds of a CoT time (``...Z``, with or without fractional seconds); ``ValueError`` if not one."""
    if not text.endswith("Z") or len(text) > 40:
        raise ValueError(f"not a CoT UTC time: {text[:40]!r}")
    body = text[:-1]
    fmt = "%Y-%m-%dT%H:%M:%S.%f" if "." in body else "%Y-%m-%dT%H:%M:%S"
    return datetime.strptime(body, fmt).replace(tzinfo=UTC).timestamp()


def attr(name: str, value: object) -> str:
    """`` name="value"`` with the value escaped for an XML attribute."""
    return f" {name}={quoteattr(str(value))}"


def element(tag: str, attrs: dict[str, object] | None = None, text: str | None = None, *, inner: str = "") -> str:
    """An XML element as text, serialised as ``ElementTree`` does (so a parsed and re-serialised detail is equal);
    ``inner``: child elements, already serialised."""
    el = ET.Element(tag, {k: str(v) for k, v in (attrs or {}).items()})
    el.text = text
    out = ET.tostring(el, encoding="unicode")
    if inner:
        head = out[:-3] if out.endswith(" />") else out[:out.rindex("</")]
        out = (f"{head}>{inner}</{tag}>" if out.endswith(" />") else f"{head}{inner}</{tag}>")
    return out


def argb(rgb: tuple[int, int, int], alpha: int = 255) -> int:
    """ATAK's colour value: ARGB packed in a *signed* 32-bit integer (opaque white is -1)."""
    value = (alpha & 255) << 24 | (rgb[0] & 255) << 16 | (rgb[1] & 255) << 8 | (rgb[2] & 255)
    return value - (1 << 32) if value >= 1 << 31 else value


def rgb_of(value: int) -> tuple[int, int, int, int]:
    """``(a, r, g, b)`` of an ATAK colour value (inverse of :func:`argb`)."""
    v = value & 0xFFFFFFFF
    return (v >> 24 & 255, v >> 16 & 255, v >> 8 & 255, v & 255)


@dataclass(frozen=True, slots=True)
class Cot:
    """A CoT event. Times are UNIX seconds; ``hae_m`` is metres above the ellipsoid (``UNKNOWN`` if not known)."""

    uid: str
    type: str
    lat_deg: float
    lon_deg: float
    time_s: float
    stale_s: float
    how: str = "m-g"
    hae_m: float = UNKNOWN
    ce_m: float = UNKNOWN
    le_m: float = UNKNOWN
    start_s: float | None = None
    callsign: str = ""
    endpoint: str = ""
    group_name: str = ""
    group_role: str = ""
    battery: int | None = None
    course_deg: float | None = None
    speed_m_s: float | None = None
    takv: tuple[str, str, str, str] | None = None  # device, platform, os, version
    xml_detail: str = ""

    def restamped(self, now_s: float, stale_after_s: float) -> Cot:
        """The same event sent again at ``now_s``, stale ``stale_after_s`` later."""
        return replace(self, time_s=now_s, start_s=now_s, stale_s=now_s + stale_after_s)

    def content_key(self) -> Cot:
        """This event with its times zeroed: equal keys mean an update would change nothing on the map."""
        return replace(self, time_s=0.0, start_s=None, stale_s=0.0)


def _num(value: float) -> str:
    return repr(float(value)) if math.isfinite(value) else repr(UNKNOWN)


def _typed_detail(cot: Cot) -> str:
    parts = []
    if cot.takv is not None:
        device, platform, os_, version = cot.takv
        parts.append(element("takv", {"device": device, "platform": platform, "os": os_, "version": version}))
    if cot.callsign or cot.endpoint:
        attrs: dict[str, object] = {"callsign": cot.callsign} if cot.callsign else {}
        if cot.endpoint:
            attrs["endpoint"] = cot.endpoint
        parts.append(element("contact", attrs))
    if cot.group_name or cot.group_role:
        parts.append(element("__group", {"name": cot.group_name, "role": cot.group_role}))
    if cot.battery is not None:
        parts.append(element("status", {"battery": int(cot.battery)}))
    if cot.course_deg is not None or cot.speed_m_s is not None:
        parts.append(element("track", {"course": _num(cot.course_deg or 0.0), "speed": _num(cot.speed_m_s or 0.0)}))
    return "".join(parts)


def to_xml(cot: Cot) -> bytes:
    """TAK protocol version 0: the event as UTF-8 XML with its declaration."""
    start = cot.time_s if cot.start_s is None else cot.start_s
    head = (f"<event version=\"2.0\"{attr('uid', cot.uid)}{attr('type', cot.type)}{attr('how', cot.how)}"
            f"{attr('time', iso_time(cot.time_s))}{attr('start', iso_time(start))}{attr('stale', iso_time(cot.stale_s))}>")
    point = element("point", {"lat": _num(cot.lat_deg), "lon": _num(cot.lon_deg), "hae": _num(cot.hae_m),
                              "ce": _num(cot.ce_m), "le": _num(cot.le_m)})
    body = f"{head}{point}<detail>{_typed_detail(cot)}{cot.xml_detail}</detail></event>"
    return XML_DECLARATION + body.encode("utf-8")


def to_message(cot: Cot) -> TakMessage:
    """The event as a ``takproto`` ``TakMessage`` (times in milliseconds, as TAK protocol version 1 has them)."""
    msg = TakMessage()
    ev = msg.cotEvent
    ev.type, ev.uid, ev.how = cot.type, cot.uid, cot.how
    ev.sendTime = round(cot.time_s * 1000)
    ev.startTime = round((cot.time_s if cot.start_s is None else cot.start_s) * 1000)
    ev.staleTime = round(cot.stale_s * 1000)
    ev.lat, ev.lon, ev.hae, ev.ce, ev.le = cot.lat_deg, cot.lon_deg, cot.hae_m, cot.ce_m, cot.le_m
    d = ev.detail
    d.xmlDetail = cot.xml_detail
    if cot.callsign or cot.endpoint:
        d.contact.callsign = cot.callsign
        d.contact.endpoint = cot.endpoint
    if cot.group_name or cot.group_role:
        d.group.name, d.group.role = cot.group_name, cot.group_role
    if cot.battery is not None:
        d.status.battery = int(cot.battery)
    if cot.takv is not None:
        d.takv.device, d.takv.platform, d.takv.os, d.takv.version = cot.takv
    if cot.course_deg is not None or cot.speed_m_s is not None:
        d.track.course = float(cot.course_deg or 0.0)
        d.track.speed = float(cot.speed_m_s or 0.0)
    return msg


def _varint(n: int) -> bytes:
    out = bytearray()
    while True:
        byte, n = n & 0x7F, n >> 7
        out.append(byte | (0x80 if n else 0))
        if not n:
            return bytes(out)


def to_stream(cot: Cot) -> bytes:
    """TAK protocol version 1, stream framing (TCP/TLS): ``0xbf``, the payload's length as a varint, the payload."""
    payload: bytes = to_message(cot).SerializeToString()
    return bytes((PROTO_MAGIC,)) + _varint(len(payload)) + payload


def to_mesh(cot: Cot) -> bytes:
    """TAK protocol version 1, mesh framing (one UDP datagram): ``0xbf 0x01 0xbf`` then the payload."""
    payload: bytes = to_message(cot).SerializeToString()
    return MESH_HEADER + payload


def encode(cot: Cot, proto: int, *, datagram: bool) -> bytes:
    """The bytes to send: XML for ``proto`` 0, else protobuf in mesh (``datagram``) or stream framing."""
    if proto == 0:
        return to_xml(cot)
    return to_mesh(cot) if datagram else to_stream(cot)


def now() -> float:
    return time.time()
