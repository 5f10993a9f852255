"""The byte movers under a MAVLink endpoint: UDP, TCP (client and server) and serial, behind one interface.

``open_transport(url, receiver)`` opens what the URL names and calls ``receiver(data, address)`` with each
datagram (UDP) or each whole frame cut out of the stream (TCP, serial; see :mod:`mavlink_io.framing`).
``sendto(data, address)`` never blocks: what a slow peer cannot take is dropped and counted, as a radio would.

* ``udpin``: binds; peers are learnt from their datagrams. ``udpout``: one fixed peer, an ephemeral local port.
* ``tcpout``: connects, and keeps trying every ``retry_s`` until the peer is up and again after it goes away;
  sends while disconnected are dropped. Its one peer's address is the URL's ``(host, port)`` across reconnects.
* ``tcpin``: listens; every connection is a peer (its remote address), forgotten when it closes.
* ``serial``: the device at the URL's baud rate (pyserial configures it, exclusive lock); a device that goes
  away (a USB radio unplugged) is reopened every ``retry_s``.
"""

from __future__ import annotations

import abc
import asyncio
import contextlib
import logging
import os
import socket
from collections.abc import Callable
from typing import Any

from mavlink_io.errors import LinkError
from mavlink_io.framing import StreamFramer
from mavlink_io.urls import LinkUrl, Scheme

log = logging.getLogger(__name__)

Address = tuple[Any, ...]
Receiver = Callable[[bytes, Address], None]
#: Bytes a stream peer may have queued before further sends to it are dropped (about 3 s at 57600 baud).
MAX_QUEUED = 16 * 1024


class Transport(abc.ABC):
    """One endpoint's sockets or device. ``fixed_peer`` is where sends go for URLs that name the peer."""

    def __init__(self, url: LinkUrl, receiver: Receiver, *, retry_s: float = 1.0) -> None:
        self.url = url
        self.receiver = receiver
        self.retry_s = retry_s
        self.fixed_peer: Address | None = None
        self.dropped_out = 0  # sends dropped: no connection, or the peer could not take more
        self.on_peer_lost: Callable[[Address], None] | None = None

    @abc.abstractmethod
    async def open(self) -> None: ...

    @abc.abstractmethod
    def sendto(self, data: bytes, address: Address) -> None: ...

    def peers(self) -> list[Address]:
        """Peers reachable without having heard from them (the fixed peer, connected TCP clients)."""
        return [self.fixed_peer] if self.fixed_peer is not None else []

    @property
    @abc.abstractmethod
    def local_address(self) -> Address: ...

    @abc.abstractmethod
    async def close(self) -> None: ...

    def _lost(self, address: Address) -> None:
        if self.on_peer_lost is not None:
            self.on_peer_lost(address)


async def _cancel(task: asyncio.Task[None] | None) -> None:
    if task is not None:
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await task


def open_transport(url: LinkUrl, receiver: Receiver, *, retry_s: float = 1.0) -> Transport:
    """The (not yet opened) transport for ``url``; ``await transport.open()`` next."""
    kinds: dict[str, type[Transport]] = {"udp": UdpTransport, "tcp": TcpTransport, "serial": SerialTransport}
    return kinds[url.kind](url, receiver, retry_s=retry_s)


# --- UDP ----------------------------------------------------------------------------------------------------

class _Datagrams(asyncio.DatagramProtocol):
    def __init__(self, receiver: Receiver) -> None:
        self.receiver = receiver

    def datagram_received(self, data: bytes, addr: Address) -> None:
        self.receiver(data, addr)

    def error_received(self, exc: Exception) -> None:
        log.debug("udp error: %s", exc)  # e.g. ICMP port unreachable while the peer is not up yet


class UdpTransport(Transport):
    _udp: asyncio.DatagramTransport | None = None

    async def open(self) -> None:
        loop = asyncio.get_running_loop()
        family = socket.AF_INET6 if self.url.is_ipv6 else socket.AF_INET
        if self.url.scheme is Scheme.UDPIN:
            local: Address = (self.url.host, self.url.port)
        else:
            local = (("::1" if self.url.is_ipv6 else "127.0.0.1") if self.url.is_local()
                     else ("::" if self.url.is_ipv6 else "0.0.0.0"), 0)
            try:
                info = await loop.getaddrinfo(self.url.host, self.url.port, family=family, type=socket.SOCK_DGRAM)
            except OSError as exc:
                raise LinkError(f"cannot open {self.url}: {exc}") from exc
            self.fixed_peer = tuple(info[0][4])
        try:
            self._udp, _ = await loop.create_datagram_endpoint(lambda: _Datagrams(self.receiver),
                                                               local_addr=local, family=family)
        except OSError as exc:
            raise LinkError(f"cannot open {self.url}: {exc}") from exc

    def sendto(self, data: bytes, address: Address) -> None:
        if self._udp is None:
            raise LinkError("link is closed")
        self._udp.sendto(data, address)

    @property
    def local_address(self) -> Address:
        if self._udp is None:
            raise LinkError("link is closed")
        addr: Address = self._udp.get_extra_info("sockname")
        return addr

    async def close(self) -> None:
        if self._udp is not None:
            self._udp.close()
            self._udp = None


# --- TCP ----------------------------------------------------------------------------------------------------

class _Stream(asyncio.Protocol):
    """One TCP connection: frames out of its bytes, its address, a callback when it closes."""

    def __init__(self, owner: TcpTransport, address: Address | None) -> None:
        self.owner = owner
        self.address = address
        self.framer = StreamFramer()
        self.transport: asyncio.Transport | None = None
        self.closed = asyncio.get_running_loop().create_future()

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        assert isinstance(transport, asyncio.Transport)
        self.transport = transport
        sock = transport.get_extra_info("socket")
        if sock is not None:
            with contextlib.suppress(OSError):
                sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        if self.address is None:
            self.address = tuple(transport.get_extra_info("peername"))
        self.owner._connected(self)

    def data_received(self, data: bytes) -> None:
        assert self.address is not None
        for frame in self.framer.feed(data):
            self.owner.receiver(frame, self.address)

    def connection_lost(self, exc: Exception | None) -> None:
        self.owner._disconnected(self)
        if not self.closed.done():
            self.closed.set_result(None)

    def write(self, data: bytes) -> bool:
        t = self.transport
        if t is None or t.is_closing() or t.get_write_buffer_size() > MAX_QUEUED:
            return False
        t.write(data)
        return True


class TcpTransport(Transport):
    """``tcpout`` (a client that reconnects) or ``tcpin`` (a server, one peer per connection)."""

    def __init__(self, url: LinkUrl, receiver: Receiver, *, retry_s: float = 1.0) -> None:
        super().__init__(url, receiver, retry_s=retry_s)
        self._conns: dict[Address, _Stream] = {}
        self._server: asyncio.Server | None = None
        self._task: asyncio.Task[None] | None = None
        self._open = False
        self.connects = 0  # connections made (tcpout: 1 + reconnects)
        self.failed_connects = 0  # tcpout: attempts refused or timed out

    async def open(self) -> None:
        loop = asyncio.get_running_loop()
        self._open = True
        if self.url.scheme is Scheme.TCPIN:
            try:
                self._server = await loop.create_server(lambda: _Stream(self, None), self.url.host, self.url.port,
                                                        reuse_address=True)
            except OSError as exc:
                raise LinkError(f"cannot open {self.url}: {exc}") from exc
            return
        self.fixed_peer = self.url.address
        self._task = asyncio.create_task(self._keep_connected(), name=f"mars-tcp {self.url}")

    async def _keep_connected(self) -> None:
        loop = asyncio.get_running_loop()
        failures = 0
        assert self.fixed_peer is not None
        while self._open:
            try:
                _, proto = await loop.create_connection(lambda: _Stream(self, self.fixed_peer), self.url.host,
                                                        self.url.port)
            except OSError as exc:
                if failures == 0:
                    log.warning("%s: cannot connect (%s); retrying every %.3g s", self.url,
                                exc.strerror or exc, self.retry_s)
                failures += 1
                self.failed_connects += 1
                await asyncio.sleep(self.retry_s)
                continue
            failures = 0
            log.info("%s: connected", self.url)
            await proto.closed
            if self._open:
                log.warning("%s: connection closed by the peer; reconnecting", self.url)
                await asyncio.sleep(min(self.retry_s, 0.2))

    def _connected(self, stream: _Stream) -> None:
        assert stream.address is not None
        self._conns[stream.address] = stream
        self.connects += 1
        if self.url.scheme is Scheme.TCPIN:
            log.info("%s: connection from %s", self.url, stream.address)

    def _disconnected(self, stream: _Stream) -> None:
        if stream.address is not None and self._conns.get(stream.address) is stream:
            del self._conns[stream.address]
            if self.url.scheme is Scheme.TCPIN:  # a tcpout peer keeps its address across reconnects
                self._lost(stream.address)

    def peers(self) -> list[Address]:
        return list(self._conns) if self.url.scheme is Scheme.TCPIN else super().peers()

    @property
    def connected(self) -> bool:
        return bool(self._conns)

    def sendto(self, data: bytes, address: Address) -> None:
        if not self._open:
            raise LinkError("link is closed")
        conn = self._conns.get(address)
        if conn is None or not conn.write(data):
            self.dropped_out += 1

    @property
    def local_address(self) -> Address:
        if self._server is not None:
            return tuple(self._server.sockets[0].getsockname())
        for conn in self._conns.values():
            if conn.transport is not None:
                return tuple(conn.transport.get_extra_info("sockname"))
        return ("", 0)

    async def close(self) -> None:
        self._open = False
        await _cancel(self._task)
        self._task = None
        for conn in list(self._conns.values()):
            if conn.transport is not None:
                conn.transport.close()
        if self._server is not None:
            self._server.close()
            await self._server.wait_closed()
            self._server = None
        self._conns.clear()


# --- serial -------------------------------------------------------------------------------------------------

class SerialTransport(Transport):
    """A serial device (a telemetry radio, a USB autopilot). Frames are cut from the byte stream."""

    def __init__(self, url: LinkUrl, receiver: Receiver, *, retry_s: float = 1.0) -> None:
        super().__init__(url, receiver, retry_s=retry_s)
        self.fixed_peer = ("serial", url.device)
        self.framer = StreamFramer()
        self._port: Any = None  # serial.Serial
        self._out = bytearray()
        self._task: asyncio.Task[None] | None = None
        self._open = False
        self.reopens = 0

    def _open_port(self) -> None:
        import serial  # pyserial; imported here so UDP-only use never loads it

        try:
            port = serial.Serial(self.url.device, self.url.baud, timeout=0, write_timeout=0,
                                 rtscts=self.url.flow_control, exclusive=True)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise LinkError(f"cannot open {self.url}: {exc}") from exc
        self._port = port
        self.framer = StreamFramer()  # a partial frame from before the device went away is not continued
        asyncio.get_running_loop().add_reader(port.fileno(), self._readable)

    async def open(self) -> None:
        self._open = True
        self._open_port()

    def _readable(self) -> None:
        port = self._port
        if port is None:
            return
        try:
            data = os.read(port.fileno(), 4096)
        except BlockingIOError:
            return
        except OSError as exc:
            self._gone(exc)
            return
        if not data:
            self._gone(None)
            return
        for frame in self.framer.feed(data):
            self.receiver(frame, self.fixed_peer or ())

    def _gone(self, exc: OSError | None) -> None:
        log.warning("%s: device went away (%s); reopening every %.3g s", self.url,
                    exc.strerror if exc is not None else "end of file", self.retry_s)
        self._close_port()
        if self._open and self._task is None:
            self._task = asyncio.create_task(self._reopen(), name=f"mars-serial {self.url}")

    async def _reopen(self) -> None:
        try:
            while self._open and self._port is None:
                await asyncio.sleep(self.retry_s)
                with contextlib.suppress(LinkError):
                    self._open_port()
                    self.reopens += 1
                    log.info("%s: reopened", self.url)
        finally:
            self._task = None

    def _close_port(self) -> None:
        port, self._port = self._port, None
        if port is None:
            return
        loop = asyncio.get_running_loop()
        with contextlib.suppress(Exception):
            loop.remove_reader(port.fileno())
            loop.remove_writer(port.fileno())
        with contextlib.suppress(Exception):
            port.close()
        self._out.clear()

    def sendto(self, data: bytes, address: Address) -> None:
        if not self._open:
            raise LinkError("link is closed")
        if self._port is None or len(self._out) + len(data) > MAX_QUEUED:
            self.dropped_out += 1
            return
        was_idle = not self._out
        self._out += data
        if was_idle:
            self._flush()

    def _flush(self) -> None:
        port = self._port
        if port is None:
            return
        fd = port.fileno()
        try:
            n = os.write(fd, self._out)
        except BlockingIOError:
            n = 0
        except OSError as exc:
            self._gone(exc)
            return
        del self._out[:n]
        loop = asyncio.get_running_loop()
        if self._out:
            loop.add_writer(fd, self._flush)
        else:
            loop.remove_writer(fd)

    @property
    def local_address(self) -> Address:
        return ("serial", self.url.device)

    async def close(self) -> None:
        self._open = False
        await _cancel(self._task)
        self._close_port()
