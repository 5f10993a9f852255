"""Connection URLs in MAVSDK's form, and MAVProxy's spellings read with a hint.

* ``udpin://HOST:PORT`` binds and waits for peers; ``udpout://HOST:PORT`` sends from an ephemeral port.
* ``tcpin://HOST:PORT`` listens for TCP connections; ``tcpout://HOST:PORT`` (MAVSDK's older ``tcp://``) connects,
  and reconnects when the peer goes away.
* ``serial:///dev/ttyUSB0:57600`` opens a serial device at a baud rate (57600 when left out);
  ``serial_flowcontrol://`` also turns on RTS/CTS flow control.

MAVProxy's ``udp:HOST:PORT`` (listen), ``udpin:``, ``udpout:``, ``tcp:HOST:PORT`` (connect), ``tcpin:`` and a bare
device (``/dev/ttyUSB0,57600``) are accepted too; :attr:`LinkUrl.note` then says how they were read. IPv6 hosts
go in brackets (``udpin://[::1]:14550``). The meaning of each form is in docs/mavlink.md.
"""

from __future__ import annotations

import ipaddress
import re
from dataclasses import dataclass, field
from enum import Enum
from urllib.parse import urlsplit

from mavlink_io.errors import UrlError


class Scheme(str, Enum):
    UDPIN = "udpin"
    UDPOUT = "udpout"
    TCPIN = "tcpin"
    TCPOUT = "tcpout"
    SERIAL = "serial"


DEFAULT_BAUD = 57600
BAUD_RANGE = (300, 4_000_000)
_LOCAL_NAMES = {"localhost"}
# MAVSDK's deprecated spellings, read as the current one
_ALIASES = {"tcp": Scheme.TCPOUT, "udp": Scheme.UDPIN}
# MAVProxy (pymavlink's mavutil) spellings: SCHEME:HOST:PORT, no slashes; what each one does there
_MAVPROXY = {"udp": Scheme.UDPIN, "udpin": Scheme.UDPIN, "udpout": Scheme.UDPOUT, "tcp": Scheme.TCPOUT,
             "tcpin": Scheme.TCPIN}
_EXPECTED = ("expected udpin://HOST:PORT, udpout://HOST:PORT, tcpin://HOST:PORT, tcpout://HOST:PORT or "
             "serial:///dev/DEVICE:BAUD")


@dataclass(frozen=True, slots=True)
class LinkUrl:
    """A parsed connection URL: ``host``/``port`` for UDP and TCP, ``device``/``baud`` for serial."""

    scheme: Scheme
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 0
    flow_control: bool = False
    #: how a URL in another tool's spelling was read (None for MAVSDK's own form)
    note: str | None = field(default=None, compare=False)

    def __str__(self) -> str:
        if self.scheme is Scheme.SERIAL:
            scheme = "serial_flowcontrol" if self.flow_control else "serial"
            return f"{scheme}://{self.device}:{self.baud}"
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"{self.scheme.value}://{host}:{self.port}"

    @property
    def kind(self) -> str:
        """``udp``, ``tcp`` or ``serial``."""
        return "serial" if self.scheme is Scheme.SERIAL else self.scheme.value[:3]

    @property
    def listens(self) -> bool:
        """Binds a local address and learns its peers (udpin, tcpin)."""
        return self.scheme in (Scheme.UDPIN, Scheme.TCPIN)

    @property
    def is_stream(self) -> bool:
        """A byte stream (TCP, serial) rather than datagrams: frames are cut out of it, wherever reads split."""
        return self.kind != "udp"

    @property
    def is_ipv6(self) -> bool:
        return ":" in self.host

    @property
    def address(self) -> tuple[str, int]:
        return (self.host, self.port)

    def is_local(self) -> bool:
        """Loopback (127/8, ::1, localhost), the "any" address (0.0.0.0, ::), or a serial device."""
        if self.scheme is Scheme.SERIAL or self.host.lower() in _LOCAL_NAMES:
            return True
        try:
            ip = ipaddress.ip_address(self.host)
        except ValueError:
            return False
        return ip.is_loopback or ip.is_unspecified

    def require_local(self) -> LinkUrl:
        if not self.is_local():
            raise UrlError(str(self), f"host {self.host!r} is not a loopback or any-address")
        return self


def parse_url(text: str) -> LinkUrl:
    """Parse a connection URL (see the module docstring); raises :class:`UrlError` naming the problem."""
    if not isinstance(text, str) or not text.strip():
        raise UrlError(str(text), "empty connection URL")
    raw = text.strip()
    if "://" not in raw:
        return _parse_mavproxy(raw)
    scheme_text, rest = raw.split("://", 1)
    scheme_text = scheme_text.lower()
    if scheme_text in ("serial", "serial_flowcontrol"):
        return _parse_serial(raw, rest, flow_control=scheme_text == "serial_flowcontrol")
    note = None
    if scheme_text in _ALIASES:
        scheme = _ALIASES[scheme_text]
        note = f"{scheme_text}:// is MAVSDK's older spelling; read as {scheme.value}://"
    else:
        try:
            scheme = Scheme(scheme_text)
        except ValueError:
            raise UrlError(raw, f"unsupported scheme {scheme_text!r}: {_EXPECTED}") from None
    url = _parse_host_port(raw, scheme, f"{scheme.value}://{rest}")
    return url if note is None else _with_note(url, note)


def _parse_host_port(raw: str, scheme: Scheme, canonical: str) -> LinkUrl:
    parts = urlsplit(canonical)
    if parts.path not in ("", "/") or parts.query or parts.fragment or parts.username or parts.password:
        raise UrlError(raw, "only HOST:PORT may follow the scheme")
    host = parts.hostname
    if not host:
        raise UrlError(raw, "missing host")
    try:
        port = parts.port
    except ValueError:
        raise UrlError(raw, "port must be an integer in 0..65535") from None
    if port is None:
        raise UrlError(raw, "missing port")
    if not scheme.value.endswith("in") and port == 0:
        raise UrlError(raw, f"{scheme.value} needs a destination port other than 0")
    if ":" in host:
        try:
            ipaddress.IPv6Address(host)
        except ValueError:
            raise UrlError(raw, f"invalid IPv6 address {host!r}") from None
    return LinkUrl(scheme, host=host, port=port)


def _parse_serial(raw: str, rest: str, *, flow_control: bool) -> LinkUrl:
    device, baud = rest, DEFAULT_BAUD
    m = re.fullmatch(r"(.+?)[:,](\d+)", rest)
    if m:
        device, baud = m.group(1), int(m.group(2))
    elif re.search(r"[:,][^/\\]*$", rest):
        raise UrlError(raw, "the baud rate after the device must be a whole number (serial:///dev/ttyUSB0:57600)")
    if not device or device.endswith("/"):
        raise UrlError(raw, "missing serial device (serial:///dev/ttyUSB0:57600)")
    if not BAUD_RANGE[0] <= baud <= BAUD_RANGE[1]:
        raise UrlError(raw, f"baud rate must be in {BAUD_RANGE[0]}..{BAUD_RANGE[1]}, got {baud}")
    return LinkUrl(Scheme.SERIAL, device=device, baud=baud, flow_control=flow_control)


def _parse_mavproxy(raw: str) -> LinkUrl:
    head, _, rest = raw.partition(":")
    key = head.lower()
    if raw.startswith("/") or re.fullmatch(r"COM\d+(,\d+)?", raw, re.IGNORECASE):
        url = _parse_serial(raw, raw, flow_control=False)
        return _with_note(url, f"{raw!r} is MAVProxy's spelling of a serial port; read as {url} (MAVSDK's form)")
    if key in _MAVPROXY and rest:
        scheme = _MAVPROXY[key]
        url = _parse_host_port(raw, scheme, f"{scheme.value}://{rest}")
        return _with_note(url, f"{raw!r} is MAVProxy's spelling; read as {url} (MAVSDK's form)")
    raise UrlError(raw, _EXPECTED)


def _with_note(url: LinkUrl, note: str) -> LinkUrl:
    return LinkUrl(url.scheme, host=url.host, port=url.port, device=url.device, baud=url.baud,
                   flow_control=url.flow_control, note=note)
