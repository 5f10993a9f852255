"""``mars demo``: simulated vehicles, the guidance service and a simulated person, all on loopback.

One process runs the round of :class:`mars.demo_run.DemoRun` (the simulated fleet, the service and its vehicle
adapter, a person playing through the HTTP API). Each turn is printed as one line, then the metrics table and the viewer's URL; the viewer keeps being served
until Ctrl-C (``--once``: exit when the round ends).
"""

from __future__ import annotations

import argparse
import asyncio
import math
import signal
import sys
from pathlib import Path
from typing import Any

from mars.cli import CliError
from mars.commands import _tak
from mars.demo_run import BROWSER, DEFAULT_PORT, DemoOptions, DemoRun
from planner.config import DRONE_PLANNERS, VARIANTS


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
    p.add_argument("--guidance", default="hindsight", choices=VARIANTS,
                   help="the person's planner (default hindsight, belief sampling)")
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
    except KeyboardInterrupt:  # Ctrl-C before uvicorn took the signal over (on a loaded machine, into the round)
        print("mars demo: interrupted during the round", file=sys.stderr)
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
