"""The thin asyncio driver that runs a socket-free protocol machine over a :class:`~mavlink_io.link.Link`.

A machine (a mission :class:`~mavlink_io.mission_protocol.Transfer` or a command
:class:`~mavlink_io.command.CommandTransaction`) has ``start(now)``, ``on_message(msg, now)``,
``on_timeout(now)`` (each returning messages to send), ``deadline``, ``done`` and ``result``. The driver moves
messages between it and the link and sleeps until the next message or the deadline; the machine's errors
propagate unchanged.
"""

from __future__ import annotations

import asyncio
import contextlib
from typing import Any, Protocol

from mavlink_io.codec import Message
from mavlink_io.link import Link


class Machine(Protocol):
    deadline: float | None
    result: Any

    @property
    def done(self) -> bool: ...

    def start(self, now: float) -> list[Message]: ...

    def on_message(self, msg: Message, now: float) -> list[Message]: ...

    def on_timeout(self, now: float) -> list[Message]: ...


async def run(link: Link, machine: Machine, *, system_id: int, types: frozenset[str] | None = None) -> Any:
    """Run ``machine`` against vehicle ``system_id`` until it is done; return its result."""
    loop = asyncio.get_running_loop()
    with link.subscribe(system_id, types, maxsize=65536) as sub:
        for msg in machine.start(loop.time()):
            link.send(msg, system_id=system_id)
        while not machine.done:
            now = loop.time()
            wait = None if machine.deadline is None else max(0.0, machine.deadline - now)
            msg: Message | None = None
            with contextlib.suppress(asyncio.TimeoutError):
                msg = await sub.get(wait)
            now = loop.time()
            out = machine.on_message(msg, now) if msg is not None else machine.on_timeout(now)
            if msg is not None and not machine.done and machine.deadline is not None and now >= machine.deadline:
                out += machine.on_timeout(now)
            for reply in out:
                link.send(reply, system_id=system_id)
    return machine.result
