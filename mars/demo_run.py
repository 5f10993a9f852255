"""One ``mars demo`` round: the simulated fleet (real MAVLink over UDP on 127.0.0.1), the service with a real
uvicorn server and its vehicle adapter flying the fleet, and a person who plays through the HTTP API like a
headset (``GET .../turn`` until it is the person's turn, ``GET .../guidance``, ``POST .../actions``).
:mod:`mars.commands.demo` is its command line; the demo and lossy-link tests run it too.
"""

from __future__ import annotations

import asyncio
import contextlib
import socket
import tempfile
import time
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Self

import numpy as np

from mars.cli import CliError
from mars.composition import Deployment, build, listen

DEFAULT_PORT = 8000
ORIGIN = (47.397742, 8.545594, 488.0)  # the study grid's origin (lat, lon, alt AMSL)


@dataclass
class DemoOptions:
    seed: int = 1
    speedup: float = 20.0
    drones: int = 1
    cols: int = 9
    rows: int = 5
    targets: int = 4
    human: str = "compliant"
    port: int | None = 0
    db: Path | None = None
    max_turns: int = 400
    cell_size_m: float = 4.0
    leg_timeout_s: float | None = None  # default: scaled from the speedup
    loss: float = 0.0  # link faults between the service and the vehicles, each way
    duplicate: float = 0.0
    reorder: float = 0.0
    delay_ms: float = 0.0
    pacing: str = "turns"
    live_step_s: float = 0.3
    turn_s: float = 0.0  # wall seconds a turn takes at least (the person's pace for a watcher)
    guidance: str = "hindsight"
    drone_planner: str | None = None  # live pacing: wall seconds between the person's actions
    tak: Any = None  # the TAK bridge's create_app extension (--tak), or None


@dataclass
class TurnRecord:
    turn: int
    action: str
    outcome: str | None
    detonation: bool
    legs: dict[str, list[list[int]]]
    found: int
    detonations: int
    wall_s: float


@dataclass
class DemoResult:
    mission_id: str
    turns: list[TurnRecord] = field(default_factory=list)
    metrics: dict[str, Any] = field(default_factory=dict)
    mission: dict[str, Any] = field(default_factory=dict)
    wall_s: float = 0.0
    ended: bool = False


def _bind(port: int | None) -> socket.socket:
    """``port``, or (``None``) the default port when it is free, else any free one."""
    if port is None:
        try:
            return listen("127.0.0.1", DEFAULT_PORT)
        except CliError:
            return listen("127.0.0.1", 0)
    return listen("127.0.0.1", port)


class DemoRun:
    """Fleet, service (uvicorn on 127.0.0.1) and vehicle adapter; ``async with DemoRun(opts) as run``."""

    def __init__(self, opts: DemoOptions) -> None:
        from api.settings import Settings
        from mission import GridSpec, Scenario

        self.opts = opts
        grid = GridSpec(rows=opts.rows, cols=opts.cols, cell_size_m=opts.cell_size_m, origin_lat_deg=ORIGIN[0],
                        origin_lon_deg=ORIGIN[1], origin_alt_m=ORIGIN[2])
        self.scenario = Scenario.random(grid, opts.targets, np.random.default_rng([opts.seed, 0]), n_drones=opts.drones)
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        if opts.db is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="mars-demo-")
            self.db_path = Path(self._tmp.name) / "demo.db"
        else:
            self.db_path = opts.db
        self.settings = Settings(db_path=self.db_path, host="127.0.0.1", port=0)
        self.mission_id = f"demo-{opts.seed}-{int(time.time())}"
        self.fleet: Any = None
        self.deployment: Deployment | None = None
        self.store: Any = None
        self.service: Any = None
        self.adapter: Any = None
        self.server: Any = None
        self._server_task: asyncio.Task[None] | None = None
        self.base_url = ""

    async def __aenter__(self) -> Self:
        from sim_vehicle import LinkFaults, SimFleet

        opts = self.opts
        sock = _bind(opts.port)
        faults = LinkFaults(loss=opts.loss, duplicate=opts.duplicate, reorder=opts.reorder, delay_ms=opts.delay_ms)
        self.fleet = SimFleet(self.scenario, "udpin://127.0.0.1:0", opts.drones, speedup=opts.speedup,
                              seed=opts.seed, faults=faults)
        await self.fleet.start()
        self.deployment = build(self.settings, sock, vehicle_urls=await self.vehicle_urls(),
                                vehicle_options=self.vehicle_options(),
                                extensions=[opts.tak] if opts.tak is not None else ())
        self.store, self.service = self.deployment.store, self.deployment.service
        self.adapter, self.server = self.deployment.vehicles, self.deployment.server
        self.server.install_signal_handlers = lambda: None
        self._server_task = asyncio.create_task(self.server.serve(sockets=[sock]), name="mars-demo-http")
        self.base_url = self.deployment.url
        for _ in range(1000):
            if self.server.started or self._server_task.done():
                break
            await asyncio.sleep(0.01)
        if not self.server.started:
            await self.__aexit__()
            raise CliError("the HTTP server did not start")
        return self

    async def vehicle_urls(self) -> list[str]:
        """Where the adapter reaches the fleet (the fleet's own URL)."""
        return [self.fleet.gcs_url()]

    def vehicle_options(self) -> dict[str, Any]:
        """The adapter's timeouts, scaled to the speedup; loopback replies come within milliseconds, so
        transfers and commands may time out early and retry."""
        from mavlink_io.mission_protocol import Timeouts

        opts = self.opts
        return {"leg_timeout_s": opts.leg_timeout_s or max(10.0, 600.0 / opts.speedup),
                "takeoff_timeout_s": max(10.0, 300.0 / opts.speedup),
                "timeouts": Timeouts(step_s=0.3, item_s=0.1), "command_timeout_s": 0.3}

    async def __aexit__(self, *exc: object) -> None:
        if self.server is not None:
            self.server.should_exit = True
        if self._server_task is not None:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await asyncio.wait_for(self._server_task, 10.0)
        if self.fleet is not None:
            await self.fleet.stop()
        if self.deployment is not None:
            self.deployment.close()
        if self._tmp is not None:
            self._tmp.cleanup()

    @property
    def viewer_url(self) -> str:
        return f"{self.base_url}/?mission={self.mission_id}&token={self.settings.viewer_token}"

    @property
    def player_url(self) -> str:
        """The viewer with the operator token: it may move and act (``--human browser``)."""
        return f"{self.base_url}/?mission={self.mission_id}&token={self.settings.operator_token}"

    @property
    def store_kept(self) -> bool:
        return self._tmp is None

    async def play(self, *, out: Callable[[str], None] = print,
                   on_turn: Callable[[DemoRun, TurnRecord], Awaitable[None]] | None = None,
                   on_action: Callable[[DemoRun, int], Awaitable[None]] | None = None) -> DemoResult:
        """Create the mission and play it to the end (or ``max_turns``) through the HTTP API.

        ``on_action(run, turn)`` is awaited right after each action was posted (the drones are about to fly),
        ``on_turn(run, record)`` after each turn is complete."""
        import httpx

        from planner.humans import SimulatedPerson

        opts = self.opts
        person = None if opts.human == BROWSER else SimulatedPerson.parse(opts.human)
        rng = np.random.default_rng([opts.seed, 1])
        headers = {"Authorization": f"Bearer {self.settings.operator_token}"}
        result = DemoResult(self.mission_id)
        t0 = time.perf_counter()
        base = f"/api/v1/missions/{self.mission_id}"
        async with httpx.AsyncClient(base_url=self.base_url, headers=headers, timeout=30.0) as http:
            body = {"mission_id": self.mission_id, "name": f"demo seed {opts.seed}", "pacing": opts.pacing,
                    "condition": "combined", "drones": opts.drones, "guidance": opts.guidance,
                    "drone_planner": opts.drone_planner,
                    "simulation": {"scenario": self.scenario.to_dict()}}
            r = await http.post("/api/v1/missions", json=body)
            r.raise_for_status()
            mission = r.json()
            view = await self._wait_person_phase(http, base)  # the round's first drone turn
            next_action_at = 0.0
            seen_seq = 0  # --human browser: the person's actions up to this event were played
            for turn in range(1, opts.max_turns + 1):
                if mission["status"] == "ended":
                    break
                flown_before = view["turns_flown"]
                if person is None:  # a person in the browser: wait for their action, whenever it comes
                    browser_acted = await self._wait_browser_action(http, base, seen_seq)
                    if browser_acted is None:
                        break
                    acted, seen_seq = browser_acted
                    action = acted["action"]
                else:
                    guidance = (await http.get(f"{base}/guidance")).json()
                    pmf = (await http.get(f"{base}/pmf", params={"format": "json"})).json()
                    here = (mission["person"]["row"], mission["person"]["col"])
                    action = person.choose(np.asarray(pmf["p"]), np.asarray(pmf["resolved"]), here,
                                           guidance["next_action"], rng)
                    # paced so the round can be watched live: an action at most every turn_s seconds
                    await asyncio.sleep(max(0.0, next_action_at - time.time()))
                    r = await http.post(f"{base}/actions", json={"action": action})
                    if r.status_code == 409:
                        break
                    r.raise_for_status()
                    acted = r.json()
                    next_action_at = time.time() + opts.turn_s  # from the reply: after the action was stored
                if on_action is not None:
                    await on_action(self, turn)
                if opts.pacing == "live":  # nobody waits for the drones: the person walks at their own pace
                    await asyncio.sleep(opts.live_step_s)
                view = await self._wait_person_phase(http, base)
                mission = (await http.get(base)).json()
                flew = view["turns_flown"] > flown_before
                rec = TurnRecord(turn, action, acted["outcome"], bool(acted["detonation"]),
                                 {k: v["cells"] for k, v in view["legs"].items()} if flew else {},
                                 mission["targets_found"], mission["detonations"], time.perf_counter() - t0)
                result.turns.append(rec)
                out(_turn_line(rec, opts.targets))
                if on_turn is not None:
                    await on_turn(self, rec)
            result.mission = (await http.get(base)).json()
            result.ended = result.mission["status"] == "ended"
            result.metrics = (await http.get(f"{base}/metrics")).json()
        result.wall_s = time.perf_counter() - t0
        return result

    async def _wait_browser_action(self, http: Any, base: str, since: int) -> tuple[dict[str, Any], int] | None:
        """The person's first action from the browser stored after event ``since``, described as ``POST
        .../actions`` answers it, and its seq (``None`` when the mission ended first). The person may act at
        any time, even before the demo asks: each action is taken once, in order."""
        while True:
            page = (await http.get(f"{base}/events", params={"since": since, "limit": 1000})).json()
            items = page["items"]
            for i, item in enumerate(items):
                event = item["event"]
                if event["type"] in ("PersonMoved", "PersonActed"):
                    detonated = any(e["event"]["type"] == "Detonation" for e in items[i + 1:i + 2])
                    return ({"action": event.get("direction", "act"), "outcome": event.get("outcome"),
                             "detonation": detonated}, int(item["seq"]))
            if (await http.get(base)).json()["status"] == "ended":
                return None
            if items:
                since = int(items[-1]["seq"])
            await asyncio.sleep(0.05)

    async def _wait_person_phase(self, http: Any, base: str) -> dict[str, Any]:
        while True:
            view: dict[str, Any] = (await http.get(f"{base}/turn")).json()
            if view["phase"] == "person" or view["status"] == "ended":
                return view
            await asyncio.sleep(0.02)


BROWSER = "browser"  # --human browser: a person plays in the viewer, the demo waits for their actions


def _turn_line(rec: TurnRecord, targets: int) -> str:
    what = rec.action
    if rec.outcome == "target":
        what += " (target!)"
    elif rec.outcome == "empty":
        what += " (empty)"
    if rec.detonation:
        what += " DETONATION"
    legs = "; ".join(f"drone {k}: " + ">".join(f"({r},{c})" for r, c in cells) for k, cells in sorted(rec.legs.items())
                     if cells) or "drones hold"
    return (f"turn {rec.turn:3d}  person {what:<18} {legs:<40}  found {rec.found}/{targets}  "
            f"detonations {rec.detonations}")
