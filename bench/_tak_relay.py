"""A small TAK-server stand-in for tests and ``mars bench tak``: relays CoT between TCP (or TLS) clients.

It keeps the real servers' behaviours that matter to a client (checked against OpenTAKServer 1.7.13, docs/tak.md):
a client is relayed to only after it sent its own position report with contact and group; whatever a client
sends in the first ``drop_first_s`` after connecting is dropped, and such a connection is never relayed to or
from (OpenTAKServer never registers it). Each client receives in the encoding it last
sent (XML, or TAK protocol version 1 after negotiating it: the relay offers version 1 when ``offer_proto``).
"""

from __future__ import annotations

import asyncio
import contextlib
import ssl
import time
from dataclasses import dataclass, field
from typing import Any, Self

from api.tak.cot import Cot, element, encode
from api.tak.link import stream_frames
from api.tak.parse import CotError, detail_elements, parse_frame


@dataclass(eq=False)
class _Client:
    writer: asyncio.StreamWriter
    connected_at: float
    uid: str | None = None
    proto: int = 0
    frames_in: int = 0
    dropped_early: int = 0
    tasks: list[asyncio.Task[None]] = field(default_factory=list)


def _control(text: str, inner: str) -> Cot:
    now = time.time()
    return Cot(uid="relay.takp", type=text, how="m-g", lat_deg=0.0, lon_deg=0.0, time_s=now, stale_s=now + 60,
               xml_detail=f"<TakControl>{inner}</TakControl>")


class TakRelay:
    """``async with TakRelay() as relay``: listens on ``relay.port`` (127.0.0.1)."""

    def __init__(self, *, drop_first_s: float = 0.5, offer_proto: bool = False,
                 ssl_context: ssl.SSLContext | None = None) -> None:
        self.drop_first_s = drop_first_s
        self.offer_proto = offer_proto
        self.ssl_context = ssl_context
        self.clients: list[_Client] = []
        self.relayed = 0
        self.refused = 0
        self.dropped_early = 0
        self.port = 0
        self._server: asyncio.Server | None = None

    async def __aenter__(self) -> Self:
        self._server = await asyncio.start_server(self._serve, "127.0.0.1", 0, ssl=self.ssl_context)
        self.port = self._server.sockets[0].getsockname()[1]
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    async def close(self) -> None:
        if self._server is not None:
            self._server.close()
            self.kick_all()
            with contextlib.suppress(Exception):
                await asyncio.wait_for(self._server.wait_closed(), 5.0)
            self._server = None

    def kick_all(self) -> int:
        """Drop every connection (a server restart, a lost network); returns how many were dropped."""
        n = len(self.clients)
        for client in list(self.clients):
            client.writer.transport.abort()
        return n

    def known(self) -> list[str]:
        return [c.uid for c in self.clients if c.uid]

    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        client = _Client(writer, time.monotonic())
        self.clients.append(client)
        try:
            if self.offer_proto:
                writer.write(encode(_control("t-x-takp-v", element("TakProtocolSupport", {"version": 1})), 0,
                                    datagram=False))
            async for frame in stream_frames(reader):
                self._frame(client, frame)
        except CotError:
            self.refused += 1
        except (ConnectionError, ssl.SSLError):
            return
        finally:
            self.clients.remove(client)
            writer.close()

    def _frame(self, client: _Client, frame: bytes) -> None:
        if time.monotonic() - client.connected_at < self.drop_first_s:
            client.dropped_early += 1  # and, as OpenTAKServer does, never relay to that connection
            self.dropped_early += 1
            return
        if client.dropped_early:
            return
        try:
            cot = parse_frame(frame)
        except CotError:
            self.refused += 1
            return
        client.frames_in += 1
        client.proto = 1 if frame[:1] == b"\xbf" else client.proto if cot.type.startswith("t-x-takp") else 0
        if cot.type == "t-x-takp-q":
            if self.offer_proto and any(el.find("TakRequest") is not None for el in detail_elements(cot)):
                client.writer.write(encode(_control("t-x-takp-r", element("TakResponse", {"status": "true"})), 0,
                                           datagram=False))
                client.proto = 1
            return
        if cot.type.startswith("a-") and cot.callsign and cot.group_name:
            client.uid = cot.uid  # its own SA: from now on it is relayed to
        for other in self.clients:
            if other is not client and other.uid is not None and not other.writer.is_closing():
                other.writer.write(encode(cot, other.proto, datagram=False))
                self.relayed += 1

    def stats(self) -> dict[str, Any]:
        return {"clients": len(self.clients), "known": len(self.known()), "relayed": self.relayed,
                "refused": self.refused, "dropped_early": self.dropped_early}
