"""Connection URLs parse in the MAVSDK form and fail with a message naming the problem."""

from __future__ import annotations

import pytest

from mavlink_io.errors import UrlError
from mavlink_io.urls import Scheme, parse_url


@pytest.mark.parametrize(("text", "mode", "host", "port"), [
    ("udpin://0.0.0.0:14550", Scheme.UDPIN, "0.0.0.0", 14550),
    ("udpout://127.0.0.1:14540", Scheme.UDPOUT, "127.0.0.1", 14540),
    ("UDPIN://localhost:0", Scheme.UDPIN, "localhost", 0),
    ("udpin://[::1]:14551", Scheme.UDPIN, "::1", 14551),
    ("udpout://192.168.1.20:14550", Scheme.UDPOUT, "192.168.1.20", 14550),
])
def test_parses(text: str, mode: Scheme, host: str, port: int) -> None:
    url = parse_url(text)
    assert (url.scheme, url.host, url.port) == (mode, host, port)
    assert parse_url(str(url)) == url


@pytest.mark.parametrize(("text", "needle"), [
    ("", "empty"),
    ("127.0.0.1:14550", "expected udpin"),
    ("http://127.0.0.1:5760", "unsupported scheme"),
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


@pytest.mark.parametrize(("text", "canonical"), [
    ("tcpout://127.0.0.1:5760", "tcpout://127.0.0.1:5760"),
    ("tcpin://0.0.0.0:5760", "tcpin://0.0.0.0:5760"),
    ("tcpin://127.0.0.1:0", "tcpin://127.0.0.1:0"),
    ("udpout://[::1]:14550", "udpout://[::1]:14550"),
    ("serial:///dev/ttyUSB0:57600", "serial:///dev/ttyUSB0:57600"),
    ("serial:///dev/ttyACM0", "serial:///dev/ttyACM0:57600"),  # MAVSDK's default baud rate
    ("serial://COM3:115200", "serial://COM3:115200"),
    ("serial_flowcontrol:///dev/ttyUSB1:921600", "serial_flowcontrol:///dev/ttyUSB1:921600"),
])
def test_mavsdk_forms_parse_and_print_back(text: str, canonical: str) -> None:
    url = parse_url(text)
    assert str(url) == canonical and url.note is None
    assert parse_url(str(url)) == url


def test_serial_fields() -> None:
    url = parse_url("serial:///dev/pts/7:57600")
    assert (url.scheme, url.device, url.baud, url.kind, url.is_stream, url.listens) == \
        (Scheme.SERIAL, "/dev/pts/7", 57600, "serial", True, False)
    assert parse_url("serial_flowcontrol:///dev/ttyUSB0:57600").flow_control
    assert parse_url("tcpin://127.0.0.1:0").listens and not parse_url("tcpout://h:1").listens


@pytest.mark.parametrize(("text", "canonical", "needle"), [
    ("tcp://127.0.0.1:5760", "tcpout://127.0.0.1:5760", "MAVSDK's older spelling"),
    ("udp://0.0.0.0:14540", "udpin://0.0.0.0:14540", "MAVSDK's older spelling"),
    ("udp:127.0.0.1:14550", "udpin://127.0.0.1:14550", "MAVProxy's spelling"),
    ("udpout:10.0.0.2:14550", "udpout://10.0.0.2:14550", "MAVProxy's spelling"),
    ("tcp:127.0.0.1:5760", "tcpout://127.0.0.1:5760", "MAVProxy's spelling"),
    ("tcpin:0.0.0.0:5760", "tcpin://0.0.0.0:5760", "MAVProxy's spelling"),
    ("/dev/ttyUSB0,57600", "serial:///dev/ttyUSB0:57600", "MAVProxy's spelling of a serial port"),
    ("/dev/ttyACM0", "serial:///dev/ttyACM0:57600", "MAVProxy's spelling of a serial port"),
])
def test_other_spellings_are_read_with_a_hint(text: str, canonical: str, needle: str) -> None:
    url = parse_url(text)
    assert str(url) == canonical
    assert url.note is not None and needle in url.note and canonical.split("://")[0] in url.note


@pytest.mark.parametrize(("text", "needle"), [
    ("tcpout://127.0.0.1:0", "other than 0"),
    ("tcpin://127.0.0.1", "missing port"),
    ("serial://", "missing serial device"),
    ("serial:///dev/ttyUSB0:fast", "whole number"),
    ("serial:///dev/ttyUSB0:12", "baud rate must be in"),
    ("serial:///dev/ttyUSB0:99999999", "baud rate must be in"),
    ("tcp:", "expected udpin"),
    ("mavlink:1.2.3.4:5", "expected udpin"),
])
def test_more_rejections(text: str, needle: str) -> None:
    with pytest.raises(UrlError, match=needle):
        parse_url(text)
