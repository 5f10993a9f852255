"""The thin asyncio driver that runs a socket-free protocol machine over a :class:`~mavlink_io.link.Link`.

A machine (a mission :class:`~mavlink_io.mission_protocol.Transfer` or a command
:class:`~mavlink_io.command.CommandTransaction`) has ``start(now)``, ``on_message(msg, now)``,
``on_timeout(now)`` (each returning messages to send), ``deadline``, ``done`` and ``result``. The driver feeds
it each matching message as it arrives (synchronously, from the datagram callback: no queue, no task switch, so
a reply leaves within the same event-loop step) and a timer at its deadline; the machine's errors propagate
unchanged to the awaiting caller.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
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
    finished: asyncio.Future[Any] = loop.create_future()
    timer: asyncio.TimerHandle | None = None
    timer_at: float | None = None

    def step(action: Callable[[float], list[Message]]) -> None:
        nonlocal timer, timer_at
        if finished.done():
            return
        try:
            for reply in action(loop.time()):
                link.send(reply, system_id=system_id)
        except Exception as exc:  # noqa: BLE001 - the machine's typed error (or a link error) goes to the caller
            finished.set_exception(exc)
            return
        if machine.done:
            finished.set_result(machine.result)
            return
        deadline = machine.deadline
        # Most messages push the deadline later: keep the armed timer and let it re-arm itself when it fires
        # early (rescheduling on every message would cost more than the messages themselves).
        if deadline is not None and (timer_at is None or deadline < timer_at):
            if timer is not None:
                timer.cancel()
            timer_at = deadline
            timer = loop.call_at(deadline, on_timer)

    def on_timer() -> None:
        nonlocal timer_at
        timer_at = None  # this timer has fired; step() arms the next one
        if machine.deadline is not None and loop.time() < machine.deadline:
            step(lambda now: [])  # not due yet: re-arm at the machine's current deadline
        else:
            step(machine.on_timeout)

    sub = link.add_handler(lambda msg: step(lambda now: machine.on_message(msg, now)), system_id, types)
    try:
        step(machine.start)
        return await finished
    finally:
        sub.close()
        if timer is not None:
            timer.cancel()
