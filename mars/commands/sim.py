"""``mars sim``: run simulated MAVLink vehicles on a UDP, TCP or serial link until interrupted."""

from __future__ import annotations

import argparse
import asyncio
import math
import signal
import sys
from pathlib import Path

from mars.cli import CliError
from mars.commands._link import add_signing_option, check_url, signing_key


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = subparsers.add_parser(
        "sim", help="run simulated MAVLink 2 multicopters (PX4 or ArduPilot flavour) on UDP, TCP or serial",
        description="Run N simulated vehicles (system ids 1..N, component 1) behind one link. They speak "
                    "MAVLink 2 like a PX4/ArduPilot autopilot (MAVSDK and MAVProxy connect to them), fly missions, "
                    "and report noisy target readings of the scenario's grid as MARS_DETECTION messages. "
                    "Prints one 'ready' line per vehicle, then runs until SIGINT/SIGTERM.")
    p.add_argument("--url", default="udpout://127.0.0.1:14550",
                   help="udpout://HOST:PORT sends to a ground station listening there (default "
                        "udpout://127.0.0.1:14550); udpin://HOST:PORT or tcpin://HOST:PORT listens (port 0: any "
                        "free port; ArduPilot SITL listens on tcpin://127.0.0.1:5760); tcpout://HOST:PORT "
                        "connects to a ground station; serial:///dev/DEVICE:BAUD speaks on a serial port")
    p.add_argument("--vehicles", type=int, default=1, metavar="N", help="number of vehicles (default 1)")
    p.add_argument("--speedup", type=float, default=1.0, metavar="X", help="sim-time acceleration (default 1)")
    p.add_argument("--flavour", choices=("px4", "ardupilot"), default="px4", help="autopilot flavour (default px4)")
    p.add_argument("--seed", type=int, default=None, help="seed for sensor noise, link faults and the scenario")
    p.add_argument("--scenario", type=Path, help="scenario JSON (grid, targets, sensor rates, starts); "
                                                 "default: 3 random targets on the study grid")
    p.add_argument("--export-scenario", type=Path, metavar="FILE",
                   help="write the scenario in use (the hidden ground truth) to FILE, for evaluation")
    p.add_argument("--loss", type=float, default=0.0, help="datagram loss probability, each way (default 0)")
    p.add_argument("--duplicate", type=float, default=0.0, help="datagram duplication probability, each way")
    p.add_argument("--delay-ms", type=float, default=0.0, help="one-way datagram delay in ms")
    p.add_argument("--reorder", type=float, default=0.0, help="probability a datagram is held back 30 ms")
    p.add_argument("--duration", type=float, default=None, metavar="S", help="stop after S wall seconds")
    add_signing_option(p)
    p.set_defaults(func=run)


_FLAGS = {"n": "--vehicles", "speedup": "--speedup", "flavour": "--flavour", "loss": "--loss",
          "duplicate": "--duplicate", "delay_ms": "--delay-ms", "reorder": "--reorder"}


def run(args: argparse.Namespace) -> int:
    from mavlink_io.errors import UrlError
    from mission.errors import SpecError
    from mission.scenario import Scenario
    from sim_vehicle import LinkFaults, SimConfigError, SimFleet

    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise CliError(f"--duration must be a positive number of seconds, got {args.duration}")
    url = check_url(args.url, "--url")
    key = signing_key(args)
    try:
        scenario = Scenario.load(args.scenario) if args.scenario else None
        faults = LinkFaults(loss=args.loss, duplicate=args.duplicate, delay_ms=args.delay_ms, reorder=args.reorder)
        fleet = SimFleet(scenario, url, args.vehicles, speedup=args.speedup, flavour=args.flavour,
                         seed=args.seed, faults=faults, signing_key=key)
    except SimConfigError as exc:  # name the flag the user typed, not the constructor's parameter
        flag = _FLAGS.get(exc.field)
        raise CliError(f"{flag}{str(exc)[len(exc.field):]}" if flag else str(exc)) from None
    except (SpecError, UrlError) as exc:
        raise CliError(str(exc)) from None
    if args.export_scenario:
        try:
            fleet.scenario.save(args.export_scenario)
        except OSError as exc:
            raise CliError(f"cannot write {args.export_scenario}: {exc.strerror}") from None
        print(f"scenario written to {args.export_scenario}", file=sys.stderr)
    from mavlink_io.errors import LinkError

    try:
        asyncio.run(_serve(fleet, args.duration))
    except LinkError as exc:
        raise CliError(str(exc)) from None
    except OSError as exc:
        raise CliError(f"cannot open {url}: {exc.strerror or exc}") from None
    return 0


async def _serve(fleet: object, duration_s: float | None) -> None:
    from sim_vehicle import SimFleet

    assert isinstance(fleet, SimFleet)
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    async with fleet:
        port = fleet.address[1]
        where = fleet.listen_url()
        local = f"local port {port}, " if isinstance(port, int) else ""
        signed = ", signed" if fleet.signing_key(1) is not None else ""
        for sid in sorted(fleet.vehicles):
            st = fleet.status(sid)
            print(f"vehicle {sid} ready: system {sid} component 1 {fleet.flavour.value} "
                  f"home {st.lat_deg:.7f},{st.lon_deg:.7f} {st.alt_m:.1f} m on {where} "
                  f"({local}speedup {fleet.speedup:g}{signed})", flush=True)
        try:
            await asyncio.wait_for(stop.wait(), duration_s)
        except TimeoutError:
            pass
    refused = {k: v for k, v in fleet.refused.items() if v}
    if refused:  # what signing kept out, for the operator (each kind was also logged once per burst)
        print(f"simulator refused frames: {', '.join(f'{v} {k}' for k, v in refused.items())}", file=sys.stderr)
    print("simulator stopped", file=sys.stderr)
