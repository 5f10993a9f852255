"""Connection URLs in the MAVSDK form: ``udpin://HOST:PORT`` and ``udpout://HOST:PORT``.

* ``udpin://HOST:PORT``: bind ``HOST:PORT`` and wait for peers; replies go to each peer's source address.
  ``HOST`` may be ``0.0.0.0``/``::`` (any interface); ``PORT`` may be 0 (an ephemeral port).
* ``udpout://HOST:PORT``: send to ``HOST:PORT`` from an ephemeral local port; ``PORT`` must not be 0.

IPv6 hosts are written in brackets (``udpin://[::1]:14550``). Parsing accepts any host string;
:meth:`UdpUrl.require_local` restricts a URL to loopback or "any" addresses, which is what MARS's own tools use
on a test machine.
"""

from __future__ import annotations

import ipaddress
from dataclasses import dataclass
from enum import Enum
from urllib.parse import urlsplit

from mavlink_io.errors import UrlError


class UdpMode(str, Enum):
    IN = "udpin"
    OUT = "udpout"


_LOCAL_NAMES = {"localhost"}


@dataclass(frozen=True, slots=True)
class UdpUrl:
    mode: UdpMode
    host: str
    port: int

    def __str__(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"{self.mode.value}://{host}:{self.port}"

    @property
    def is_ipv6(self) -> bool:
        return ":" in self.host

    @property
    def address(self) -> tuple[str, int]:
        return (self.host, self.port)

    def is_local(self) -> bool:
        """Loopback (127/8, ::1, localhost) or the "any" address (0.0.0.0, ::)."""
        if self.host.lower() in _LOCAL_NAMES:
            return True
        try:
            ip = ipaddress.ip_address(self.host)
        except ValueError:
            return False
        return ip.is_loopback or ip.is_unspecified

    def require_local(self) -> UdpUrl:
        if not self.is_local():
            raise UrlError(str(self), f"host {self.host!r} is not a loopback or any-address")
        return self


def parse_url(text: str) -> UdpUrl:
    """Parse ``udpin://HOST:PORT`` or ``udpout://HOST:PORT``; raises :class:`UrlError` naming the problem."""
    if not isinstance(text, str) or not text.strip():
        raise UrlError(str(text), "empty connection URL")
    raw = text.strip()
    if "://" not in raw:
        raise UrlError(raw, "expected udpin://HOST:PORT or udpout://HOST:PORT")
    scheme = raw.split("://", 1)[0].lower()
    try:
        mode = UdpMode(scheme)
    except ValueError:
        raise UrlError(raw, f"unsupported scheme {scheme!r}: expected udpin or udpout") from None
    parts = urlsplit(raw)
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
    if mode is UdpMode.OUT and port == 0:
        raise UrlError(raw, "udpout needs a destination port other than 0")
    if ":" in host:
        try:
            ipaddress.IPv6Address(host)
        except ValueError:
            raise UrlError(raw, f"invalid IPv6 address {host!r}") from None
    return UdpUrl(mode, host, port)
