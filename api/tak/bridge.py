"""The TAK bridge: an output adapter beside the vehicle adapter (a plan listener of the service).

It never plans and never blocks the service: the plan listener only records alerts and wakes the publisher; the
publisher draws every published mission (:func:`api.tak.publish.mission_cots`) and queues what changed, or what
is due for a refresh before it goes stale, on each link's bounded outbox; a link that connects again gets the
whole current picture. What TAK users send comes in through a bounded inbox and goes to the mission through the
same calls as HTTP input (``MissionRuntime.person_action`` and ``MissionRuntime.submit``).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from collections import Counter
from collections.abc import AsyncIterator, Sequence
from contextlib import asynccontextmanager
from dataclasses import dataclass, field
from importlib import metadata
from typing import Any

from api.errors import InvalidRequest, MissionOverError
from api.plan_view import PlanView
from api.service import MissionRuntime, MissionService
from api.tak.cot import Cot
from api.tak.link import TakEndpoint, TakLink
from api.tak.publish import (
    DELETE_TYPE,
    MissionPicture,
    PublishOptions,
    bridge_sa,
    chat_cot,
    delete_cot,
    mission_cots,
)
from mission import DIRECTIONS, EventError, Reading

log = logging.getLogger(__name__)
_STEPS = {v: k for k, v in DIRECTIONS.items()}


@dataclass(frozen=True)
class TakOptions:
    """``detection_types``: CoT types (prefixes: "a-h-G" takes "a-h-G-U-C" too) of markers that are detections."""

    endpoints: Sequence[TakEndpoint]
    publish: PublishOptions = field(default_factory=PublishOptions)
    detection_types: tuple[str, ...] = ("a-h-G",)
    settle_s: float = 1.0
    backoff_s: float = 0.5
    max_backoff_s: float = 30.0
    outbox_size: int = 512
    inbox_size: int = 256
    burst_quiet_s: float = 10.0


class BurstLog:
    """Logs the first refused input of a burst; the rest until ``quiet_s`` of quiet are only counted."""

    def __init__(self, quiet_s: float) -> None:
        self.quiet_s = quiet_s
        self._last = -1e18
        self._held = 0

    def note(self, message: str, now_s: float) -> bool:
        """Log ``message`` if it starts a burst (returns whether it was logged)."""
        quiet = now_s - self._last >= self.quiet_s
        self._last = now_s
        if not quiet:
            self._held += 1
            return False
        held, self._held = self._held, 0
        log.warning("TAK input refused: %s%s", message, f" (and {held} more in the previous burst)" if held else "")
        return True


class TakBridge:
    def __init__(self, service: MissionService, options: TakOptions) -> None:
        self.service = service
        self.options = options
        self.opts = options.publish
        self.refresh_s = self.opts.stale_s / 3
        self.links = [TakLink(ep, sa=self._sa, on_connected=self._link_up, on_cot=self._cot_in, on_bad=self._bad,
                              outbox_size=options.outbox_size, settle_s=options.settle_s,
                              backoff_s=options.backoff_s, max_backoff_s=options.max_backoff_s)
                      for ep in options.endpoints]
        self.counters: Counter[str] = Counter()
        self._burst = BurstLog(options.burst_quiet_s)
        self._wake = asyncio.Event()
        self._inbox: asyncio.Queue[Cot] = asyncio.Queue(options.inbox_size)
        self._keys: dict[str, tuple[Cot, float]] = {}  # uid -> (content key, when last queued)
        self._live: dict[str, dict[str, str]] = {}  # mission -> uid -> type, what is on the map now
        self._full: set[int] = set()  # links that need the whole picture
        self._chats: list[Cot] = []
        self._finished: set[str] = set()
        self._markers: dict[str, set[str]] = {}
        self._closed = False
        try:
            self._version = metadata.version("mars-planner")
        except metadata.PackageNotFoundError:
            self._version = "unknown"

    # -- service side ---------------------------------------------------------------------------------------
    def on_plan(self, runtime: MissionRuntime, plan: PlanView, changed: frozenset[int]) -> None:
        """Plan listener: no I/O, no waiting; alerts become chat messages, the publisher is woken."""
        if self._closed or not runtime.config.tak_publish:
            return
        now = time.time()
        for i, alert in enumerate(plan.alerts):
            r, c = alert.cell
            where = (float(runtime.centres.lat_deg[r, c]), float(runtime.centres.lon_deg[r, c]))
            self._chats.append(chat_cot(runtime.mission_id, alert, where, now, self.opts,
                                        message_id=f"{runtime.mission_id}-{runtime.last_event_seq}-{i}"))
        self._wake.set()

    def status(self) -> dict[str, Any]:
        return {"links": [link.status() for link in self.links], "missions": len(self._live),
                **{k: v for k, v in sorted(self.counters.items())}}

    def _sa(self) -> Cot:
        missions = [m for m in self.service.missions() if m.config.tak_publish]
        where = None
        if missions:
            g = missions[0].grid
            where = (float(missions[0].centres.lat_deg[g.rows // 2, g.cols // 2]),
                     float(missions[0].centres.lon_deg[g.rows // 2, g.cols // 2]))
        return bridge_sa(time.time(), self.opts, where, self._version)

    def _link_up(self, link: TakLink) -> None:
        self._full.add(id(link))
        self._wake.set()

    # -- publishing -----------------------------------------------------------------------------------------
    async def publisher(self) -> None:
        while True:
            with contextlib.suppress(TimeoutError):
                async with asyncio.timeout(min(self.refresh_s, 5.0)):
                    await self._wake.wait()
            self._wake.clear()
            try:
                self.publish_once(time.time())
            except Exception:  # a drawing bug must not stop the bridge; the next wake tries again
                log.exception("TAK bridge: publishing failed")

    def _queue(self, cot: Cot, links: Sequence[TakLink]) -> None:
        for link in links:
            link.outbox.put(cot)
        self.counters["published"] += len(links)

    def publish_once(self, now_s: float) -> None:
        full = [link for link in self.links if id(link) in self._full]
        self._full.clear()
        last_sa = self._keys.get(self.opts.sender_uid)
        if last_sa is None or now_s - last_sa[1] >= self.refresh_s:  # our own SA keeps the server relaying to us
            sa = self._sa()
            self._keys[sa.uid] = (sa.content_key(), now_s)
            self._queue(sa, self.links)
        for runtime in self.service.missions():
            mid = runtime.mission_id
            if not runtime.config.tak_publish or mid in self._finished:
                continue
            pic = MissionPicture(runtime.state, runtime.plan, tuple(runtime.alerts), runtime.grid, runtime.centres,
                                 runtime.last_event_seq)
            cots = mission_cots(pic, now_s, self.opts)
            live = self._live.setdefault(mid, {})
            current = {c.uid for c in cots}
            for gone in [u for u in live if u not in current]:
                self._queue(delete_cot(gone, live.pop(gone), now_s, self.opts), self.links)
                self._keys.pop(gone, None)
            for cot in cots:
                key = cot.content_key()
                last = self._keys.get(cot.uid)
                if last is None or last[0] != key or now_s - last[1] >= self.refresh_s:
                    self._keys[cot.uid] = (key, now_s)
                    self._queue(cot, self.links)
                elif full:
                    self._queue(cot, full)
                live[cot.uid] = cot.type
            if runtime.state.ended:
                self._finished.add(mid)  # drawn once more without route and pin; then it goes stale
        chats, self._chats = self._chats, []
        for chat in chats:
            self._queue(chat, self.links)

    # -- input ----------------------------------------------------------------------------------------------
    def _bad(self, reason: str, message: str) -> None:
        self.counters[f"refused_{reason}"] += 1
        self._burst.note(f"{reason}: {message}", time.monotonic())

    def _cot_in(self, cot: Cot) -> None:
        if cot.uid.startswith("mars.") or cot.uid == self.opts.sender_uid or cot.uid.startswith(
                f"GeoChat.{self.opts.sender_uid}."):
            return  # our own, looped back (multicast)
        try:
            self._inbox.put_nowait(cot)
        except asyncio.QueueFull:
            self._bad("flood", "the TAK inbox is full; dropped an event")

    async def ingest(self) -> None:
        while True:
            cot = await self._inbox.get()
            try:
                await self.take_in(cot)
            except Exception:
                log.exception("TAK bridge: input %s (%s) failed", cot.uid, cot.type)

    async def take_in(self, cot: Cot) -> None:
        """One event from a TAK user: the person's position, a detection marker, or nothing for MARS."""
        self.counters["received"] += 1
        if cot.type == DELETE_TYPE:
            self.counters["ignored_deletion"] += 1  # a removed marker leaves its reading in the log
            return
        used = False
        for runtime in self.service.missions():
            cfg = runtime.config
            if runtime.state.ended:
                continue
            if cot.type.startswith("a-") and ((cfg.tak_person_uid and cot.uid == cfg.tak_person_uid) or (
                    cfg.tak_person_callsign and cot.callsign == cfg.tak_person_callsign)):
                await self._move_person(runtime, cot)
                used = True
            elif any(cot.type == t or cot.type.startswith(t + "-") for t in self.options.detection_types):
                used = await self._detection(runtime, cot) or used
        if not used and any(cot.type == t or cot.type.startswith(t + "-") for t in self.options.detection_types):
            self._bad("off_grid", f"marker {cot.uid[:40]} at ({cot.lat_deg:.6f}, {cot.lon_deg:.6f}) is on no grid")
        elif not used:
            self.counters["ignored_other"] += 1

    async def _move_person(self, runtime: MissionRuntime, cot: Cot) -> None:
        cell = runtime.grid.cell_of(cot.lat_deg, cot.lon_deg)
        if cell is None:
            self._bad("off_grid", f"the person {cot.uid[:40]} is off mission {runtime.mission_id}'s grid")
            return
        if runtime.config.pacing != "live":
            self.counters["ignored_person_turns"] += 1  # turns pacing: the person moves through the turn API
            return
        here = runtime.state.person
        while here is not None and here != cell:
            dr = (cell[0] > here[0]) - (cell[0] < here[0])
            dc = 0 if dr else (cell[1] > here[1]) - (cell[1] < here[1])
            try:
                await runtime.person_action(_STEPS[(dr, dc)])
            except (InvalidRequest, MissionOverError, EventError) as exc:
                self._bad("refused", f"moving the person of {runtime.mission_id}: {exc}")
                return
            self.counters["person_moves"] += 1
            here = runtime.state.person

    async def _detection(self, runtime: MissionRuntime, cot: Cot) -> bool:
        cell = runtime.grid.cell_of(cot.lat_deg, cot.lon_deg)
        if cell is None:
            return False
        seen = self._markers.setdefault(runtime.mission_id, set())
        if cot.uid in seen:
            self.counters["ignored_marker_update"] += 1  # a marker re-sent or moved is one detection
            return True
        seen.add(cot.uid)
        try:
            await runtime.submit([Reading(time.time(), cell[0], cell[1], True, source="tak", system_id=0)])
        except (MissionOverError, EventError) as exc:
            self._bad("refused", f"marker {cot.uid[:40]} in {runtime.mission_id}: {exc}")
            return True
        self.counters["detections"] += 1
        return True


@asynccontextmanager
async def attach(service: MissionService, options: TakOptions) -> AsyncIterator[TakBridge]:
    """Publish ``service``'s missions on ``options.endpoints`` while inside; a link that fails is retried."""
    bridge = TakBridge(service, options)
    service.add_plan_listener(bridge.on_plan)
    service.adapter_status["tak"] = bridge.status
    tasks = [asyncio.create_task(bridge.publisher(), name="tak-publisher"),
             asyncio.create_task(bridge.ingest(), name="tak-ingest"),
             *(asyncio.create_task(link.run(), name=f"tak-link-{link.endpoint.url}") for link in bridge.links)]
    try:
        yield bridge
    finally:
        bridge._closed = True
        service.adapter_status.pop("tak", None)
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
