"""How the service is put on a socket: uvicorn's settings in one place, and a deadline for incomplete requests.

uvicorn closes idle keep-alive connections, but a client that sends half a request line, half the headers or
half a body is waited for forever (300 such clients held 300 connections open). :class:`DeadlineH11Protocol`
gives every request ``request_timeout_s`` from the connection's start (or the previous response) to arrive
completely; a request still incomplete then gets ``408 Request Timeout`` and the connection is closed. A
request that did arrive whole is never cut off, however long the service takes to answer it.
"""

from __future__ import annotations

import asyncio
import json
from typing import Any

import h11
import uvicorn
from uvicorn.protocols.http.h11_impl import H11Protocol

from api.settings import Settings


class DeadlineH11Protocol(H11Protocol):
    """uvicorn's h11 protocol with a deadline for the request to arrive (``request_timeout_s``)."""

    request_timeout_s = 10.0

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._deadline: asyncio.TimerHandle | None = None

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._arm()

    def connection_lost(self, exc: Exception | None) -> None:
        self._disarm()
        super().connection_lost(exc)

    def on_response_complete(self) -> None:
        super().on_response_complete()
        self._arm()

    def _arm(self) -> None:
        self._disarm()
        self._deadline = self.loop.call_later(self.request_timeout_s, self._on_deadline)

    def _disarm(self) -> None:
        if self._deadline is not None:
            self._deadline.cancel()
            self._deadline = None

    def _on_deadline(self) -> None:
        self._deadline = None
        if self.transport.is_closing() or self.transport.get_protocol() is not self:
            return  # closed, or upgraded to a WebSocket
        if self.conn.their_state in (h11.DONE, h11.MUST_CLOSE, h11.CLOSED, h11.SWITCHED_PROTOCOL):
            return  # the request arrived whole: the service is working on it
        if self.conn.their_state is h11.IDLE and self.timeout_keep_alive_task is not None:
            return  # an idle keep-alive connection: uvicorn's own keep-alive timeout closes it
        body = json.dumps({"detail": f"request incomplete after {self.request_timeout_s:g} s: closing"}).encode()
        if self.conn.our_state in (h11.IDLE, h11.SEND_RESPONSE) and (self.cycle is None or not self.cycle.response_started):
            self.transport.write(b"HTTP/1.1 408 Request Timeout\r\ncontent-type: application/json\r\n"
                                 b"connection: close\r\ncontent-length: " + str(len(body)).encode() + b"\r\n\r\n" + body)
        if self.cycle is not None:
            self.cycle.disconnected = True  # the app's receive() returns http.disconnect
            self.cycle.message_event.set()
        self.transport.close()


def uvicorn_config(app: Any, settings: Settings, **overrides: Any) -> uvicorn.Config:
    """The uvicorn configuration every ``mars`` command serves with."""
    protocol = type("Deadline", (DeadlineH11Protocol,), {"request_timeout_s": settings.request_timeout_s})
    options: dict[str, Any] = {
        "log_level": "warning", "lifespan": "on", "http": protocol,
        # no per-message deflate: every message goes to many clients, compressing it once per client costs more
        # CPU than the loopback or Wi-Fi bytes it saves
        "ws_per_message_deflate": False, "ws_ping_interval": settings.ws_ping_interval_s,
        "ws_ping_timeout": settings.ws_ping_interval_s, "ws_max_size": 1 << 16,
        "timeout_keep_alive": 5, "h11_max_incomplete_event_size": 16 * 1024,
    }
    options.update(overrides)
    return uvicorn.Config(app, **options)
