"""``mars demo``: simulated vehicles, the guidance service and a simulated person, all on loopback.

One process runs the simulated fleet (:class:`sim_vehicle.SimFleet`, real MAVLink over UDP on 127.0.0.1), the
service with a real uvicorn server (its vehicle adapter flies the fleet), and a person who plays through the HTTP
API like a headset: ``GET .../turn`` until it is the person's turn, ``GET .../guidance``, ``POST .../actions``.
Each turn is printed as one line, then the metrics table and the viewer's URL; the viewer keeps being served
until Ctrl-C (``--once``: exit when the round ends).
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import math
import signal
import socket
import sys
import tempfile
import time
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Self

import numpy as np

from mars.cli import CliError
from mars.commands import _tak
from mars.composition import Deployment, build, listen
from planner.config import DRONE_PLANNERS, VARIANTS

DEFAULT_PORT = 8000
ORIGIN = (47.397742, 8.545594, 488.0)  # the study grid's origin (lat, lon, alt AMSL)


def register(subparsers: Any) -> None:
    p: argparse.ArgumentParser = subparsers.add_parser(
        "demo", help="a whole simulated round: MAVLink vehicles, the service, a simulated person, the viewer",
        description="Start simulated MAVLink vehicles on loopback UDP, the guidance service (REST, WebSocket, "
                    "viewer) on 127.0.0.1 and a simulated person who plays a round in turns pacing through the "
                    "HTTP API. Prints each turn, then the metrics and the viewer URL; keeps serving the viewer "
                    "until Ctrl-C (--once: exit when the round ends).")
    p.add_argument("--seed", type=int, default=1, help="seed of the targets, the sensor noise and the person (default 1)")
    p.add_argument("--speedup", type=float, default=20.0, metavar="X",
                   help="simulated flight time runs X times faster than the wall clock (default 20)")
    p.add_argument("--drones", type=int, default=1, metavar="N", help="number of drones (default 1)")
    p.add_argument("--grid", default="9x5", metavar="COLSxROWS", help="grid size (default 9x5, the study's)")
    p.add_argument("--targets", type=int, default=4, metavar="K", help="hidden targets (default 4)")
    p.add_argument("--human", default="compliant", metavar="MODEL",
                   help="the simulated person: compliant (default), compliant:P (follows with probability P), "
                        "greedy (walks to the most likely cell) or random; browser: you play, in the viewer")
    p.add_argument("--guidance", default="mars", choices=VARIANTS, help="the person's planner (default mars)")
    p.add_argument("--drone-planner", default=None, choices=DRONE_PLANNERS,
                   help="the drones' planner (default: the guidance's own)")
    p.add_argument("--port", type=int, default=None,
                   help=f"HTTP port (default {DEFAULT_PORT}, or a free one if it is busy; 0: a free one)")
    p.add_argument("--db", type=Path, default=None, help="SQLite event store (default: a file in a new temp dir)")
    p.add_argument("--once", action="store_true",
                   help="play as fast as possible and exit when the round ends (no pacing, no serving afterwards)")
    p.add_argument("--turn-s", type=float, default=None, metavar="S",
                   help="wall seconds a turn takes at least, so a person can watch it live (default 1; 0 with --once)")
    p.add_argument("--max-turns", type=int, default=400, help="end the round after this many turns (default 400)")
    _tak.add_arguments(p)
    p.add_argument("--loss", type=float, default=0.0, metavar="P",
                   help="drop each MAVLink datagram with probability P, each way (default 0)")
    p.set_defaults(func=run)


# -- the run ----------------------------------------------------------------------------------------------------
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
    guidance: str = "mars"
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


def _store_line(demo: DemoRun) -> str:
    if demo.store_kept:
        return f"store {demo.db_path} is kept (replay it: mars replay {demo.db_path})"
    return f"store {demo.db_path} is temporary and deleted at exit (--db FILE keeps it)"


def metrics_table(metrics: dict[str, Any]) -> str:
    lines = [f"{'metric':<38} value"]
    for key, value in metrics.items():
        if isinstance(value, float):
            text = "-" if math.isnan(value) else f"{value:.3f}"
        else:
            text = "-" if value is None else str(value)
        lines.append(f"{key.replace('_', ' '):<38} {text}")
    return "\n".join(lines)


def _parse_grid(text: str) -> tuple[int, int]:
    try:
        cols_s, rows_s = text.lower().split("x")
        cols, rows = int(cols_s), int(rows_s)
    except ValueError:
        raise CliError(f"--grid: expected COLSxROWS such as 9x5, got {text!r}") from None
    if not (1 <= cols <= 200 and 1 <= rows <= 200) or cols * rows < 2:
        raise CliError(f"--grid: {text} is not a grid of 2 to 40000 cells")
    return cols, rows


def run(args: argparse.Namespace) -> int:
    cols, rows = _parse_grid(args.grid)
    if not 1 <= args.drones <= 16:
        raise CliError(f"--drones: expected 1 to 16, got {args.drones}")
    if not 1 <= args.targets < cols * rows:
        raise CliError(f"--targets: expected 1 to {cols * rows - 1} on a {cols}x{rows} grid, got {args.targets}")
    if not 0.0 <= args.loss < 0.9:
        raise CliError(f"--loss: expected a probability below 0.9, got {args.loss}")
    if not 0.1 <= args.speedup <= 200:
        raise CliError(f"--speedup: expected 0.1 to 200, got {args.speedup}")
    if args.port is not None and not 0 <= args.port <= 65535:
        raise CliError(f"--port: expected 0 to 65535, got {args.port}")
    if args.max_turns < 1:
        raise CliError(f"--max-turns: expected at least 1, got {args.max_turns}")
    from planner.errors import ConfigError
    from planner.humans import SimulatedPerson

    try:
        if args.human != BROWSER:
            SimulatedPerson.parse(args.human)
    except ConfigError as exc:
        raise CliError(f"--human: {str(exc).removeprefix('human: ')}") from None
    turn_s = args.turn_s if args.turn_s is not None else (0.0 if args.once else 1.0)
    if not 0.0 <= turn_s <= 60.0:
        raise CliError(f"--turn-s: expected 0 to 60 seconds, got {args.turn_s}")
    opts = DemoOptions(seed=args.seed, speedup=args.speedup, drones=args.drones, cols=cols, rows=rows,
                       targets=args.targets, human=args.human, port=args.port, db=args.db, max_turns=args.max_turns,
                       loss=args.loss, turn_s=turn_s, guidance=args.guidance, drone_planner=args.drone_planner,
                       tak=_tak.extension(args))
    from mission.errors import StoreError

    try:
        asyncio.run(_main(opts, once=args.once))
    except KeyboardInterrupt:
        pass
    except StoreError as exc:
        raise CliError(str(exc)) from None
    return 0


async def _main(opts: DemoOptions, *, once: bool) -> None:
    import logging

    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    async with DemoRun(opts) as demo:
        print(f"mars demo: {opts.drones} simulated vehicle(s) on {demo.fleet.gcs_url()} (speedup {opts.speedup:g}), "
              f"service on {demo.base_url}, store {demo.db_path}", file=sys.stderr)
        print(f"mars demo: {opts.cols}x{opts.rows} grid, {opts.targets} hidden targets, person {opts.human}, "
              "turns pacing", file=sys.stderr, flush=True)
        # the links first: the round can be watched (or played) live
        print(f"viewer: {demo.viewer_url}", flush=True)
        print(f"headset (WebXR): {demo.viewer_url.replace('/?', '/xr/?', 1)}", flush=True)
        if opts.human == BROWSER:
            print(f"play: {demo.player_url}  (arrow keys or WASD move, Space acts; the demo waits for you)",
                  flush=True)
        print(f"mars demo: {_store_line(demo)}", file=sys.stderr, flush=True)
        try:
            result = await demo.play(out=lambda line: print(line, flush=True))
        except Exception:
            if demo.server is not None and demo.server.should_exit:  # Ctrl-C mid-round: uvicorn stopped serving
                print("mars demo: interrupted during the round", file=sys.stderr)
                return
            raise
        m = result.mission
        print(f"\nround {'ended: ' + str(m['ended_reason']) if result.ended else 'stopped after the turn limit'} "
              f"in {result.wall_s:.1f} s wall, {len(result.turns)} turns, {m['readings']} readings "
              f"(adapter: {demo.adapter.stats['uploads']} verified uploads, "
              f"{demo.adapter.stats['duplicates']} duplicate detections dropped)\n")
        print(metrics_table(result.metrics))
        print(f"\nviewer: {demo.viewer_url}", flush=True)
        print(f"headset (WebXR): {demo.viewer_url.replace('/?', '/xr/?', 1)}", flush=True)
        print(f"mars demo: {_store_line(demo)}", file=sys.stderr, flush=True)
        if once:
            return
        print("serving the viewer; Ctrl-C to stop", file=sys.stderr, flush=True)
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, stop.set)
        await stop.wait()
