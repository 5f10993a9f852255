"""Connection URLs parse in the MAVSDK form and fail with a message naming the problem."""

from __future__ import annotations

import pytest

from mavlink_io.errors import UrlError
from mavlink_io.urls import UdpMode, parse_url


@pytest.mark.parametrize(("text", "mode", "host", "port"), [
    ("udpin://0.0.0.0:14550", UdpMode.IN, "0.0.0.0", 14550),
    ("udpout://127.0.0.1:14540", UdpMode.OUT, "127.0.0.1", 14540),
    ("UDPIN://localhost:0", UdpMode.IN, "localhost", 0),
    ("udpin://[::1]:14551", UdpMode.IN, "::1", 14551),
    ("udpout://192.168.1.20:14550", UdpMode.OUT, "192.168.1.20", 14550),
])
def test_parses(text: str, mode: UdpMode, host: str, port: int) -> None:
    url = parse_url(text)
    assert (url.mode, url.host, url.port) == (mode, host, port)
    assert parse_url(str(url)) == url


@pytest.mark.parametrize(("text", "needle"), [
    ("", "empty"),
    ("127.0.0.1:14550", "expected udpin"),
    ("tcp://127.0.0.1:5760", "unsupported scheme"),
    ("udpin://127.0.0.1", "missing port"),
    ("udpin://:14550", "missing host"),
    ("udpin://127.0.0.1:99999", "port must be"),
    ("udpin://127.0.0.1:abc", "port must be"),
    ("udpout://127.0.0.1:0", "other than 0"),
    ("udpin://127.0.0.1:14550/x", "only HOST:PORT"),
])
def test_rejects_with_a_clear_reason(text: str, needle: str) -> None:
    with pytest.raises(UrlError, match=needle):
        parse_url(text)


def test_local_check() -> None:
    assert parse_url("udpin://0.0.0.0:1").is_local() and parse_url("udpin://[::]:1").is_local()
    assert parse_url("udpout://127.0.0.2:5").require_local().port == 5
    with pytest.raises(UrlError, match="not a loopback"):
        parse_url("udpout://10.0.0.1:14550").require_local()
