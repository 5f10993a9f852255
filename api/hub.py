"""The WebSocket hub of one mission: numbered messages, a resume buffer, and a bounded queue per client.

Every published :class:`Message` gets the next ``seq`` of its mission (strictly increasing, never reused while
the process lives; after a restart the service replays its store through the same hub, so the numbers come out
the same). Each message names the guidance conditions it is meant for; a client only receives the messages of its
condition, so a client sees gaps in ``seq`` by design.

A client's queue is bounded. When a publish finds it full, the queue is emptied and the client is marked for a
*resync*: its sender sends a fresh snapshot instead of the backlog. So a slow client costs the others nothing:
publishing never awaits a client.

The hub runs on the event loop thread only (publish, attach and snapshot happen without an ``await`` between
them, which is what makes "snapshot at seq N, then everything after N" exact).
"""

from __future__ import annotations

import asyncio
import enum
import json
import logging
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

log = logging.getLogger(__name__)

CONDITIONS = ("arrow", "heatmap", "combined")
ALL_CONDITIONS = frozenset(CONDITIONS)


class ClientState(enum.Enum):
    LIVE = "live"
    RESYNC = "resync"  # the queue overflowed: the next thing sent is a snapshot
    CLOSED = "closed"


@dataclass(frozen=True, slots=True)
class Message:
    """One numbered stream message; ``text`` is the JSON sent on the wire, serialised once for all clients."""

    seq: int
    type: str
    conditions: frozenset[str]
    text: str


def encode(seq: int, type_: str, mission_id: str, data: dict[str, Any]) -> str:
    return json.dumps({"type": type_, "seq": seq, "mission_id": mission_id, "data": data}, separators=(",", ":"))


@dataclass(eq=False)
class Client:
    """A subscriber. ``queue`` holds :class:`Message` objects, or ``None`` to wake the sender for a resync."""

    condition: str
    queue: asyncio.Queue[Message | None]
    state: ClientState = ClientState.LIVE
    last_seq: int = 0
    resyncs: int = 0
    dropped: int = 0
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def closed(self) -> bool:
        return self.state is ClientState.CLOSED


class Hub:
    """Numbered broadcast for one mission with per-client bounded queues and a resume history."""

    def __init__(self, mission_id: str, *, queue_size: int = 64, history: int = 1024,
                 history_bytes: int = 32 << 20) -> None:
        self.mission_id = mission_id
        self.queue_size = queue_size
        self._history: deque[Message] = deque()
        self._history_len = history
        self._history_bytes = history_bytes  # a large grid's PMF is megabytes: bound the bytes, not only the count
        self._held_bytes = 0
        self._clients: set[Client] = set()
        self.last_seq = 0
        self._floor = 0  # the history holds every message after this seq

    def reset(self, seq: int) -> None:
        """Start numbering after ``seq`` with an empty history (a rebuilt mission)."""
        self._history.clear()
        self._held_bytes = 0
        self.last_seq = self._floor = seq

    def advance(self, seq: int) -> None:
        """Skip the numbers up to ``seq`` (no message is lost: the next one is numbered above it)."""
        self.last_seq = max(self.last_seq, seq)

    # -- publishing -------------------------------------------------------------------------------------
    def publish(self, type_: str, data: dict[str, Any], conditions: Iterable[str] = ALL_CONDITIONS) -> Message:
        """Number, record and fan out one message; never blocks."""
        self.last_seq += 1
        msg = Message(self.last_seq, type_, frozenset(conditions), encode(self.last_seq, type_, self.mission_id, data))
        self._history.append(msg)
        self._held_bytes += len(msg.text)
        while len(self._history) > self._history_len or (self._held_bytes > self._history_bytes
                                                         and len(self._history) > 1):
            dropped = self._history.popleft()
            self._held_bytes -= len(dropped.text)
            self._floor = dropped.seq  # resuming from before it is no longer possible
        for client in self._clients:
            if client.condition in msg.conditions:
                self._offer(client, msg)
        return msg

    def _offer(self, client: Client, msg: Message | None) -> None:
        if client.state is not ClientState.LIVE:
            return  # a resync is pending: the snapshot will cover this message
        try:
            client.queue.put_nowait(msg)
        except asyncio.QueueFull:
            client.dropped += client.queue.qsize()
            while not client.queue.empty():
                client.queue.get_nowait()
            client.state = ClientState.RESYNC
            client.resyncs += 1
            client.queue.put_nowait(None)
            log.info("mission %s: client fell %d messages behind; resyncing", self.mission_id, self.queue_size)

    # -- clients ----------------------------------------------------------------------------------------
    def attach(self, condition: str) -> Client:
        if condition not in ALL_CONDITIONS:
            raise ValueError(f"condition must be one of {CONDITIONS}, got {condition!r}")
        client = Client(condition=condition, queue=asyncio.Queue(self.queue_size))
        client.last_seq = self.last_seq
        self._clients.add(client)
        return client

    def detach(self, client: Client) -> None:
        client.state = ClientState.CLOSED
        self._clients.discard(client)

    def set_condition(self, condition: str) -> None:
        """Switch every client that did not ask for a condition to ``condition`` and resync it.

        A client that resumes from before the switch gets a snapshot too (its state is of the old condition).
        """
        self._floor = self.last_seq + 1
        for client in list(self._clients):
            if client.extra.get("override"):
                continue
            client.condition = condition
            self.request_resync(client)

    def request_resync(self, client: Client) -> None:
        if client.state is ClientState.LIVE:
            while not client.queue.empty():
                client.queue.get_nowait()
            client.state = ClientState.RESYNC
            client.queue.put_nowait(None)

    @property
    def clients(self) -> int:
        return len(self._clients)

    def since(self, seq: int, condition: str) -> list[Message] | None:
        """The messages after ``seq`` for ``condition``, or ``None`` when the history cannot cover them."""
        if seq > self.last_seq or seq < self._floor:
            return None
        if seq == self.last_seq:
            return []
        return [m for m in self._history if m.seq > seq and condition in m.conditions]


async def pump(client: Client, send_text: Callable[[str], Any], snapshot: Callable[[Client], str]) -> None:
    """Send a client's queued messages until it is closed; a resync marker sends a fresh snapshot."""
    queue = client.queue
    while not client.closed:
        msg = queue.get_nowait() if not queue.empty() else await queue.get()
        if msg is None:
            if client.closed:  # detach() wakes the sender this way
                return
            client.state = ClientState.LIVE
            await send_text(snapshot(client))  # snapshot() sets client.last_seq
            continue
        if msg.seq == -1:  # an unnumbered control message (ping, pong, error), see :func:`control`
            await send_text(msg.text)
            continue
        if msg.seq <= client.last_seq:
            continue  # already covered by a snapshot
        client.last_seq = msg.seq
        await send_text(msg.text)
        if not queue.empty():
            # round-robin: let every other client get this message (the guidance comes first) before our next one
            await asyncio.sleep(0)


def control(client: Client, text: str) -> None:
    """Queue an unnumbered control message (e.g. a pong) for one client; dropped if its queue is full."""
    try:
        client.queue.put_nowait(Message(-1, "control", ALL_CONDITIONS, text))
    except asyncio.QueueFull:
        pass
