"""Several ``mars serve`` on one PostgreSQL store: follow the missions other servers own, keep our leases, take
one over on request.

Each server writes the missions whose lease it holds (:mod:`mission.pgleases`). :class:`Followers` (entered by
the app's lifespan after the service rebuilt its own missions) makes every other mission of the database a
*follower* here: a :class:`~api.service.MissionRuntime` rebuilt from the log whose ``owned_by`` names the owner,
so every write to it is refused with 409 (:meth:`~api.service.MissionRuntime.check_writable`). A follower replays
each new event as it is committed, the way a restart replays the log (re-planning where the log planned), and
broadcasts on its hub, so ``GET`` views and the WebSocket stream of any mission work on any server, with the
stream's usual seq contract (strictly increasing, ``?since=`` resume, snapshot on a gap).

- **Hints.** A thread LISTENs on the database (a connection of its own) and wakes the follower of the mission a
  commit names. The hint's seq is only a hint: the events are read from the table after the follower's last seq.
  After each (re)connection every follower catches up and new missions are looked for (hints are lost while
  disconnected).
- **Heartbeat.** Every third of the lease this server renews its leases. A mission whose lease was taken
  (``force``) by another server becomes a follower here.
- **Takeover.** :meth:`Followers.take_over` takes the lease (only once it expired, or with ``force``), catches
  the follower up to the last committed event, and makes it writable here: its clients stay connected, the
  round goes on (a plan the old owner had not stored yet is made, as after a restart) and simulated live drones
  fly again from here.
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import logging
import threading
from typing import TYPE_CHECKING, Any, Self

import anyio

from api.hub import ALL_CONDITIONS
from api.service import MissionRuntime, MissionService
from mission import Event, StoreError

if TYPE_CHECKING:
    from mission.pgstore import PgStore

log = logging.getLogger(__name__)


class Followers:
    """The read-only side of a shared store for ``service`` (whose store is ``store``); an async context manager
    (and, called with the service, the app's extension that enters it)."""

    def __init__(self, service: MissionService, store: PgStore) -> None:
        self.service = service
        self.store = store
        self.server_id = store.server_id
        self._previous: dict[str, Event] = {}  # the last event each follower folded (plan markers come in groups)
        self._dirty: set[str] = set()
        #: the last seq of each hinted commit not folded yet, per follower: a follower folds and broadcasts one
        #: commit at a time, as its owner did (one guidance message per plan)
        self._commits: dict[str, list[int]] = {}
        self._rescan = True
        self._wake = asyncio.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._tasks: list[asyncio.Task[None]] = []
        self.hints = 0  # change hints received (for health and tests)

    def __call__(self, service: MissionService) -> Self:
        return self

    # -- lifecycle -----------------------------------------------------------------------------------------
    async def __aenter__(self) -> Self:
        loop = asyncio.get_running_loop()

        def hint(mission_id: str, seq: int) -> None:
            loop.call_soon_threadsafe(self._hinted, mission_id, seq)

        def connected() -> None:
            loop.call_soon_threadsafe(self._reconnected)

        self.service.adapter_status["shared_store"] = self.status
        await self._sync()  # the missions of the other servers are served from the start
        await anyio.to_thread.run_sync(self._warn_orphans)
        self._thread = threading.Thread(target=self.store.listen, args=(hint, connected, self._stop),
                                        name="mars-pg-listen", daemon=True)
        self._thread.start()
        self._tasks = [asyncio.create_task(self._follow_loop(), name="mars-followers"),
                       asyncio.create_task(self._heartbeat_loop(), name="mars-lease-heartbeat")]
        return self

    async def __aexit__(self, *exc: object) -> None:
        self._stop.set()
        for task in self._tasks:
            task.cancel()
        for task in self._tasks:
            with contextlib.suppress(BaseException):
                await task
        if self._thread is not None:
            await anyio.to_thread.run_sync(self._thread.join, 10.0)

    def status(self) -> dict[str, Any]:
        """For ``GET /api/v1/health``: this server's id and its own and followed missions."""
        runtimes = self.service.missions()
        return {"server_id": self.server_id, "lease_s": self.store.lease_s,
                "owned": sum(r.owned_by is None for r in runtimes),
                "followed": sum(r.owned_by is not None for r in runtimes), "hints": self.hints,
                "listening": self._thread is not None and self._thread.is_alive()}

    # -- hints ---------------------------------------------------------------------------------------------
    def _hinted(self, mission_id: str, seq: int) -> None:
        self.hints += 1
        if mission_id in self.service:
            runtime = self.service.get(mission_id)
            if runtime.owned_by is None or seq <= runtime.last_event_seq:
                return  # ours (our own commit), or already folded
            self._commits.setdefault(mission_id, []).append(seq)
        self._dirty.add(mission_id)
        self._wake.set()

    def _reconnected(self) -> None:
        self._rescan = True
        self._wake.set()

    async def _follow_loop(self) -> None:
        while True:
            await self._wake.wait()
            self._wake.clear()
            try:
                if self._rescan:
                    self._rescan = False
                    await self._sync()
                while self._dirty:
                    await self._follow_one(self._dirty.pop())
            except StoreError as exc:  # the database went away: look again in a moment
                log.warning("following the shared store: %s", exc)
                self._rescan = True
                await asyncio.sleep(1.0)
                self._wake.set()

    async def _follow_one(self, mission_id: str, *, whole: bool = False) -> None:
        try:
            await self._follow(mission_id, whole=whole)
        except StoreError:
            raise
        except Exception:  # one mission that cannot be folded must not stop the others being followed
            log.exception("mission %s: cannot follow its new events; trying again at its next commit", mission_id)

    async def _sync(self) -> None:
        """Follow every mission of the store this server does not serve yet, and catch every follower up."""
        for mission_id in await anyio.to_thread.run_sync(self.store.missions):
            if mission_id not in self.service.unreadable:
                await self._follow_one(mission_id, whole=True)

    async def _follow(self, mission_id: str, *, whole: bool = False) -> None:
        """Serve ``mission_id`` here if it is new, else fold what its owner committed since: up to the last hinted
        commit (``whole``: everything, for a rescan after hints may have been lost)."""
        if mission_id not in self.service:
            await self._add(mission_id)
            return
        runtime = self.service.get(mission_id)
        if runtime.owned_by is not None:
            async with runtime.lock:
                await self._catch_up(runtime, whole=whole)

    async def _add(self, mission_id: str) -> None:
        lease = await anyio.to_thread.run_sync(self.store.lease, mission_id)
        if lease is not None and lease.owner == self.server_id:
            return  # ours, still being created (MissionService.create serves it)
        try:
            runtime = await anyio.to_thread.run_sync(self.service.rebuild, mission_id)
            previous = await anyio.to_thread.run_sync(self._event_at, mission_id, runtime.last_event_seq)
        except Exception:
            log.exception("mission %s cannot be rebuilt from the store; it is not followed", mission_id)
            self.service.unreadable.append(mission_id)
            return
        if mission_id in self.service:  # created here meanwhile
            return
        self._previous[mission_id] = previous
        self.service.follow(runtime, lease.owner if lease is not None and lease.owner else "nobody")
        log.info("following mission %s of server %s at event %d", mission_id, runtime.owned_by,
                 runtime.last_event_seq)

    def _warn_orphans(self) -> None:
        """Say which followed missions nobody writes any more (their owner's lease ran out): a server restarted
        without its ``--server-id`` finds its own missions so."""
        for runtime in self.service.missions():
            lease = self.store.lease(runtime.mission_id) if runtime.owned_by is not None else None
            if lease is not None and lease.expired and not runtime.state.ended:
                log.warning("mission %s is owned by server %r, whose lease ran out %.0f s ago: it is read-only here "
                            "until taken over (POST /api/v1/missions/%s/takeover), or until a server started with "
                            "--server-id %s writes it again", runtime.mission_id, lease.owner or "nobody",
                            -lease.expires_in_s, runtime.mission_id, lease.owner)

    def _event_at(self, mission_id: str, seq: int) -> Event:
        return self.store.events(mission_id, since=seq - 1, limit=1)[0][1]

    async def _catch_up(self, runtime: MissionRuntime, *, whole: bool = True) -> None:
        """Fold and broadcast what was committed after the follower's last event, one hinted commit at a time
        (``whole``: to the last committed event, also past the hints; the caller holds the runtime's lock)."""
        mission_id = runtime.mission_id
        commits = sorted(s for s in self._commits.pop(mission_id, []) if s > runtime.last_event_seq)
        if not commits and not whole:
            commits = [0]  # no hint to go by: everything, as one
        for end in commits:
            since = runtime.last_event_seq
            read = functools.partial(self.store.events, mission_id, since=since, limit=end - since if end else None)
            pairs = await anyio.to_thread.run_sync(read)
            await self._fold(runtime, pairs)
        if whole:
            read = functools.partial(self.store.events, mission_id, since=runtime.last_event_seq, limit=None)
            pairs = await anyio.to_thread.run_sync(read)
            await self._fold(runtime, pairs)

    async def _fold(self, runtime: MissionRuntime, pairs: list[tuple[int, Event]]) -> None:
        if not pairs:
            return
        mission_id = runtime.mission_id
        before = runtime.state
        self._previous[mission_id] = await anyio.to_thread.run_sync(runtime.replay, pairs,
                                                                    self._previous[mission_id])
        runtime.followed(before, [e for _, e in pairs])

    # -- leases --------------------------------------------------------------------------------------------
    async def _heartbeat_loop(self) -> None:
        while True:
            await asyncio.sleep(self.store.lease_s / 3)
            try:
                held = await anyio.to_thread.run_sync(self.store.renew)
                for runtime in self.service.missions():
                    if runtime.owned_by is None and runtime.mission_id not in held:
                        await self._lost(runtime)
            except StoreError as exc:
                log.warning("cannot renew this server's leases: %s", exc)

    async def _lost(self, runtime: MissionRuntime) -> None:
        """Another server took ``runtime``'s mission over: follow it from now on."""
        lease = await anyio.to_thread.run_sync(self.store.lease, runtime.mission_id)
        if lease is None or lease.owner in ("", self.server_id):
            return  # created here a moment ago, or released: nobody else writes it
        async with runtime.lock:
            self.service.stop_serving(runtime, lease.owner)
            self._previous[runtime.mission_id] = await anyio.to_thread.run_sync(
                self._event_at, runtime.mission_id, runtime.last_event_seq)
        log.warning("mission %s was taken over by server %s: serving it read-only", runtime.mission_id, lease.owner)
        runtime.hub.publish("mission", runtime.mission_view(), ALL_CONDITIONS)
        self._dirty.add(runtime.mission_id)
        self._wake.set()

    def lease_view(self, mission_id: str) -> dict[str, Any]:
        runtime = self.service.get(mission_id)
        lease = self.store.lease(mission_id)
        view: dict[str, Any] = {"mission_id": mission_id, "owner": None, "here": False, "expires_in_s": None,
                                "expired": None}
        if lease is not None:
            view = lease.to_dict(self.server_id)
        return {**view, "server_id": self.server_id, "read_only": runtime.owned_by is not None,
                "last_event_seq": runtime.last_event_seq}

    async def take_over(self, mission_id: str, *, force: bool = False) -> dict[str, Any]:
        """Own ``mission_id`` here (the lease must have expired, unless ``force``); raises ``NotOwnerError``."""
        runtime = self.service.get(mission_id)
        if runtime.owned_by is None:
            return {**await anyio.to_thread.run_sync(self.lease_view, mission_id), "previous_owner": None}
        previous = await anyio.to_thread.run_sync(lambda: self.store.take_over(mission_id, force=force))
        async with runtime.lock:  # from here on nobody else writes it: fold the last of the old owner's events
            await self._catch_up(runtime)
            runtime.owned_by = None  # written here from now on (serve_here, below, tells the adapters)
            self._previous.pop(mission_id, None)
        log.warning("took mission %s over from server %s at event %d", mission_id, previous.owner or "nobody",
                    runtime.last_event_seq)
        runtime.hub.publish("mission", runtime.mission_view(), ALL_CONDITIONS)
        await self.service.serve_here(runtime)
        return {**await anyio.to_thread.run_sync(self.lease_view, mission_id),
                "previous_owner": previous.owner or None}
