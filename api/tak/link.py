"""One TAK connection: connect with ``pytak``, send what the bridge queued, read what arrives, reconnect.

``pytak.protocol_factory`` opens the connection (tcp, tls with a client certificate, udp, udp multicast); this
module moves bytes. The :class:`Outbox` is bounded and keeps only the newest event per uid, so a slow or dead
link never holds the service up and never sends stale positions after a reconnect. TAK protocol version 1 is
used when the option says so, or ("auto", streams only) when the server offers it (``t-x-takp-v``) and accepts
the request. Backoff doubles from ``backoff_s`` to ``max_backoff_s`` and resets after a connection that held.
"""

from __future__ import annotations

import asyncio
import contextlib
import enum
import logging
import time
from collections import OrderedDict
from collections.abc import AsyncIterator, Callable
from configparser import ConfigParser
from dataclasses import dataclass
from typing import Any, Literal
from urllib.parse import urlsplit

import pytak

from api.tak.cot import Cot, element, encode
from api.tak.parse import MAX_FRAME_BYTES, CotError, FrameSplitter, detail_elements, parse_frame

log = logging.getLogger(__name__)
Proto = Literal["auto", "0", "1"]
SCHEMES = ("tcp", "tls", "udp", "udp+multicast")


class TakUrlError(ValueError):
    """A TAK URL that cannot be used; the message names the problem."""


@dataclass(frozen=True, slots=True)
class TakEndpoint:
    """A parsed ``--tak`` URL with its TLS files (``tls://`` only) and encoding."""

    url: str
    scheme: str
    host: str
    port: int
    cert: str | None = None
    key: str | None = None
    ca: str | None = None
    password: str | None = None
    proto: Proto = "auto"
    multicast_if: str | None = None

    @classmethod
    def parse(cls, url: str, **options: Any) -> TakEndpoint:
        parts = urlsplit(url)
        scheme = parts.scheme.lower()
        if scheme not in SCHEMES:
            raise TakUrlError(f"{url!r}: the scheme must be one of {', '.join(s + '://' for s in SCHEMES)}")
        try:
            host, port = parts.hostname, parts.port
        except ValueError as exc:
            raise TakUrlError(f"{url!r}: {exc}") from None
        if not host or port is None or not 0 < port < 65536:
            raise TakUrlError(f"{url!r}: give HOST:PORT with a port in 1..65535")
        if parts.path not in ("", "/") or parts.query:
            raise TakUrlError(f"{url!r}: a TAK URL has no path or query")
        ep = cls(url=url, scheme=scheme, host=host, port=port, **options)
        if scheme == "tls" and not ep.cert:
            raise TakUrlError(f"{url!r}: tls:// needs the client certificate the TAK server issued (--tak-cert)")
        if ep.proto not in ("auto", "0", "1"):
            raise TakUrlError(f"proto must be auto, 0 or 1, got {ep.proto!r}")
        return ep

    @property
    def datagram(self) -> bool:
        return self.scheme.startswith("udp")

    def pytak_config(self) -> Any:
        """The ``pytak`` configuration section for ``protocol_factory``."""
        scheme = {"udp": "udp+wo", "udp+multicast": "udp+multicast"}.get(self.scheme, self.scheme)
        values = {"COT_URL": f"{scheme}://{self.host}:{self.port}"}
        if self.scheme == "tls":
            values.update({"PYTAK_TLS_CLIENT_CERT": self.cert or "", "PYTAK_TLS_CLIENT_KEY": self.key or "",
                           "PYTAK_TLS_CLIENT_CAFILE": self.ca or "", "PYTAK_TLS_CLIENT_PASSWORD": self.password or ""})
        if self.multicast_if:
            values["PYTAK_MULTICAST_LOCAL_ADDR"] = self.multicast_if
        parser = ConfigParser(interpolation=None)
        parser["mars"] = {k: v for k, v in values.items() if v}
        return parser["mars"]


class Outbox:
    """Events waiting to be sent: at most ``capacity``, the newest per uid, oldest dropped first when full."""

    def __init__(self, capacity: int = 512) -> None:
        self.capacity = capacity
        self.dropped = 0
        self._items: OrderedDict[str, Cot] = OrderedDict()
        self.ready = asyncio.Event()

    def put(self, cot: Cot) -> None:
        self._items.pop(cot.uid, None)
        self._items[cot.uid] = cot
        while len(self._items) > self.capacity:
            self._items.popitem(last=False)
            self.dropped += 1
        self.ready.set()

    def take(self) -> Cot | None:
        if not self._items:
            self.ready.clear()
            return None
        return self._items.popitem(last=False)[1]

    def clear(self) -> None:
        self._items.clear()
        self.ready.clear()

    def __len__(self) -> int:
        return len(self._items)


async def stream_frames(reader: asyncio.StreamReader, max_frame: int = MAX_FRAME_BYTES) -> AsyncIterator[bytes]:
    """Whole CoT frames from a byte stream until it ends; raises :class:`CotError` where it cannot be split."""
    splitter = FrameSplitter(max_frame)
    while data := await reader.read(65536):
        for frame in splitter.feed(data):
            yield frame


class LinkState(enum.Enum):
    CONNECTING = "connecting"
    SETTLING = "settling"  # connected, own SA sent, waiting out the server's first half second
    CONNECTED = "connected"
    BACKOFF = "backoff"
    CLOSED = "closed"


def _control(cot: Cot) -> tuple[str, str] | None:
    """``(element name, value)`` of a TAK protocol negotiation event (``t-x-takp-*``)."""
    if not cot.type.startswith("t-x-takp"):
        return None
    for el in detail_elements(cot):
        for child in el.iter():
            if child.tag in ("TakProtocolSupport", "TakRequest"):
                return child.tag, child.get("version", "")
            if child.tag == "TakResponse":
                return child.tag, child.get("status", "")
    return None


class TakLink:
    """One connection to a TAK server, a peer or a multicast group. ``run()`` until cancelled.

    ``on_connected(link)`` is called once the link may carry traffic (the bridge queues the whole current
    picture); ``on_cot(cot)`` for every event read; ``on_bad(reason, message)`` for every frame refused.
    """

    def __init__(self, endpoint: TakEndpoint, *, sa: Callable[[], Cot], on_connected: Callable[[TakLink], None],
                 on_cot: Callable[[Cot], None], on_bad: Callable[[str, str], None], outbox_size: int = 512,
                 settle_s: float = 1.0, backoff_s: float = 0.5, max_backoff_s: float = 30.0,
                 write_timeout_s: float = 10.0, max_frame: int = MAX_FRAME_BYTES) -> None:
        self.endpoint = endpoint
        self.outbox = Outbox(outbox_size)
        self.state = LinkState.CONNECTING
        self.proto = 1 if endpoint.proto == "1" else 0
        self._sa, self._on_connected, self._on_cot, self._on_bad = sa, on_connected, on_cot, on_bad
        self.settle_s, self.backoff_s, self.max_backoff_s = settle_s, backoff_s, max_backoff_s
        self.write_timeout_s, self.max_frame = write_timeout_s, max_frame
        self.connects = 0
        self.sent = 0
        self.bytes_sent = 0
        self.received = 0
        self.last_error: str | None = None
        self.connected_at: float | None = None
        self._writer: Any = None

    def status(self) -> dict[str, Any]:
        return {"url": self.endpoint.url, "state": self.state.value, "proto": self.proto, "connects": self.connects,
                "sent": self.sent, "bytes_sent": self.bytes_sent, "received": self.received, "queued": len(self.outbox),
                "dropped": self.outbox.dropped, "last_error": self.last_error}

    async def run(self) -> None:
        delay = self.backoff_s
        try:
            while True:
                self.state = LinkState.CONNECTING
                started = time.monotonic()
                try:
                    async with asyncio.timeout(10.0):
                        reader, writer = await pytak.protocol_factory(self.endpoint.pytak_config())
                except asyncio.CancelledError:
                    raise
                except Exception as exc:  # noqa: BLE001 - refused, unreachable, TLS refused: try again later
                    self._failed(exc)
                else:
                    try:
                        await self._session(reader, writer)
                    except asyncio.CancelledError:
                        raise
                    except Exception as exc:  # noqa: BLE001 - a dropped or stalled link: reconnect
                        self._failed(exc)
                    finally:
                        self._close(writer)
                    if time.monotonic() - started > 2 * self.max_backoff_s:
                        delay = self.backoff_s  # the connection held: start the back-off afresh
                self.state = LinkState.BACKOFF
                await asyncio.sleep(delay)
                delay = min(self.max_backoff_s, delay * 2)
        finally:
            self.state = LinkState.CLOSED

    def _failed(self, exc: BaseException) -> None:
        text = f"{type(exc).__name__}: {exc}"[:200]
        if text != self.last_error:
            log.warning("TAK link %s: %s", self.endpoint.url, text)
        self.last_error = text

    def _close(self, writer: Any) -> None:
        self._writer = None
        self.proto = 1 if self.endpoint.proto == "1" else 0
        with contextlib.suppress(Exception):
            writer.close()

    async def _session(self, reader: Any, writer: Any) -> None:
        self._writer = writer
        self.connects += 1
        self.connected_at = time.time()
        self.state = LinkState.SETTLING
        # nothing in a connection's first half second: OpenTAKServer drops it, and a client whose SA it dropped
        # is never relayed to on that connection (seen with 1.7.13)
        await asyncio.sleep(self.settle_s)
        self.outbox.clear()
        self.outbox.put(self._sa())
        self._on_connected(self)
        self.state = LinkState.CONNECTED
        self.last_error = None
        tasks = [asyncio.create_task(self._pump())]
        if reader is not None:
            tasks.append(asyncio.create_task(self._read(reader)))
        try:
            done, _ = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
            for task in done:
                task.result()
            raise ConnectionError("connection closed")
        finally:
            for task in tasks:
                task.cancel()
            await asyncio.gather(*tasks, return_exceptions=True)

    async def _write(self, cot: Cot) -> None:
        data = encode(cot, self.proto, datagram=self.endpoint.datagram)
        writer = self._writer
        # asyncio.timeout, not wait_for: on Python 3.11 wait_for may swallow a cancellation (the bridge's stop)
        async with asyncio.timeout(self.write_timeout_s):  # a stalled server: reconnect
            if hasattr(writer, "send"):  # pytak's datagram client
                await writer.send(data)
            else:
                writer.write(data)
                await writer.drain()
        self.sent += 1
        self.bytes_sent += len(data)

    async def _pump(self) -> None:
        while True:
            await self.outbox.ready.wait()
            cot = self.outbox.take()
            if cot is not None:
                await self._write(cot)

    async def _read(self, reader: Any) -> None:
        if hasattr(reader, "recv"):  # datagrams: one frame each
            while True:
                data, _ = await reader.recv()
                await self._frame(data)
        try:
            async for frame in stream_frames(reader, self.max_frame):
                await self._frame(frame)
        except CotError as exc:
            self._on_bad(exc.reason, str(exc))
            raise ConnectionError(f"unreadable stream: {exc}") from None

    async def _frame(self, frame: bytes) -> None:
        try:
            cot = parse_frame(frame, max_frame=self.max_frame)
        except CotError as exc:
            self._on_bad(exc.reason, str(exc))
            return
        self.received += 1
        control = _control(cot)
        if control is not None:
            await self._negotiate(*control)
            return
        self._on_cot(cot)

    async def _negotiate(self, what: str, value: str) -> None:
        """TAK protocol negotiation (streams, "auto"): the server offers version 1, we ask, it says yes."""
        if self.endpoint.proto != "auto" or self.endpoint.datagram:
            return
        if what == "TakProtocolSupport" and value == "1" and self.proto == 0:
            now = time.time()
            req = Cot(uid=f"{self._sa().uid}.takp", type="t-x-takp-q", how="m-g", lat_deg=0.0, lon_deg=0.0,
                      time_s=now, stale_s=now + 60,
                      xml_detail=element("TakControl", inner=element("TakRequest", {"version": 1})))
            await self._write(req)
        elif what == "TakResponse" and value.lower() == "true":
            self.proto = 1
            log.info("TAK link %s: TAK protocol version 1 (protobuf) negotiated", self.endpoint.url)
