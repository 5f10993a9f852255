"""Served equals measured: the same maps played by `mars eval`'s evaluator and, over HTTP, by a `mars serve`.

Each map (the evaluator's seeded study maps) is played twice by the same simulated person: once by
``planner.evaluate.run_episode``, once through a `mars serve` subprocess on an ephemeral port (``POST
/missions`` with the map as ``simulation.scenario``, then ``GET .../guidance``, ``GET .../pmf`` and ``POST
.../actions`` until the round ends). Figures: total moves over the oracle served (the peer: measured by the
evaluator on the same maps) and how many rounds were identical event for event, per planner: ``--guidance
mars,hindsight`` plays every map with each person planner (and its own drones, or ``--drone-planner``'s), so the
planners are compared on the same maps in the same run.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import secrets
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from mission import Scenario, event_to_dict
from planner.config import DRONE_PLANNERS, VARIANTS, PlannerConfig
from planner.evaluate import EvalSetup, person_rng, run_episode
from planner.humans import SimulatedPerson


#: played by default: the tuned MDP planner first, so the paired row is the default planner's gain over it
GUIDANCES = ("mars", "hindsight")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--maps", type=int, default=200, help="maps to play both ways (default 200)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the maps, as `mars eval --seed` (default 0)")
    parser.add_argument("--human", default="compliant", help="the simulated person (default compliant)")
    parser.add_argument("--guidance", default=",".join(GUIDANCES), type=_guidances,
                        help=f"person planners to play, a comma list of {', '.join(VARIANTS)} (default "
                             f"{','.join(GUIDANCES)}: the tuned MDP and the default, paired by map)")
    parser.add_argument("--drone-planner", default=None, choices=DRONE_PLANNERS,
                        help="the drones' planner for every guidance (default: each guidance's own)")


def _guidances(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    bad = [n for n in names if n not in VARIANTS]
    if bad or not names:
        raise argparse.ArgumentTypeError(f"expected a comma list of {', '.join(VARIANTS)}, got {text!r}")
    return names


@contextmanager
def serve(db: Path) -> Iterator[httpx.Client]:
    """A `mars serve` child process on an ephemeral loopback port; yields an operator client of it."""
    token = secrets.token_urlsafe(16)
    env = {**os.environ, "MARS_OPERATOR_TOKEN": token, "MARS_VIEWER_TOKEN": secrets.token_urlsafe(16)}
    root = Path(__file__).resolve().parents[1]
    proc = subprocess.Popen([sys.executable, "-m", "mars", "serve", "--port", "0", "--db", str(db)], cwd=root,
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stderr is not None
        url = ""
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not url:
            line = proc.stderr.readline()
            if not line and proc.poll() is not None:
                raise RuntimeError("mars serve exited during start-up")
            found = re.search(r"listening on (http://\S+)", line)
            url = found.group(1) if found else ""
        if not url:
            raise RuntimeError("mars serve did not start")
        with httpx.Client(base_url=url, headers={"Authorization": f"Bearer {token}"}, timeout=30.0) as http:
            yield http
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=15)
        if proc.stderr is not None:
            proc.stderr.close()


def play_served(http: httpx.Client, mission_id: str, scenario: Scenario, person: SimulatedPerson,
                rng: np.random.Generator, *, cells_per_leg: int = 3, max_turns: int | None = None,
                guidance: str = "mars", drone_planner: str | None = None) -> list[dict[str, Any]]:
    """Play one round of ``scenario`` through the HTTP API as a headset would; returns the mission's event log
    (``event_to_dict`` form, store order)."""
    body = {"mission_id": mission_id, "pacing": "turns", "condition": "combined",
            "drones": len(scenario.drone_starts), "cells_per_leg": cells_per_leg, "guidance": guidance,
            "drone_planner": drone_planner, "simulation": {"scenario": scenario.to_dict()}}
    r = http.post("/api/v1/missions", json=body)
    r.raise_for_status()
    mission = r.json()
    base = f"/api/v1/missions/{mission_id}"
    for _ in range(max_turns or 20 * scenario.grid.n_cells):
        if mission["status"] == "ended":
            break
        guidance = http.get(f"{base}/guidance").json()
        pmf = http.get(f"{base}/pmf").json()
        here = (mission["person"]["row"], mission["person"]["col"])
        action = person.choose(np.asarray(pmf["p"]), np.asarray(pmf["resolved"]), here, guidance["next_action"], rng)
        r = http.post(f"{base}/actions", json={"action": action})
        r.raise_for_status()
        mission = r.json()["mission"]
    events: list[dict[str, Any]] = []
    since = 0
    while True:
        page = http.get(f"{base}/events", params={"since": since, "limit": 1000}).json()
        events.extend(item["event"] for item in page["items"])
        if not page["items"]:
            return events
        since = page["next_since"]


def game(events: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The round without clocks and without the mission's name and id: what must be equal both ways."""
    return [{k: v for k, v in e.items() if k != "t_s"} for e in events if e["type"] != "MissionCreated"]


def total_moves(events: list[dict[str, Any]]) -> int:
    return sum(1 for e in events if e["type"] in ("PersonMoved", "PersonActed"))


def _mean_ci(values: list[float]) -> tuple[float, float]:
    v = np.asarray(values, dtype=np.float64)
    half = 1.96 * float(v.std(ddof=1)) / math.sqrt(v.size) if v.size > 1 else 0.0
    return float(v.mean()), half


def _play_both(http: httpx.Client, setup: EvalSetup, config: PlannerConfig, person: SimulatedPerson,
               n: int) -> dict[str, Any]:
    """Maps ``0..n-1`` of ``setup`` played by the evaluator and over HTTP with ``config``'s planners."""
    measured: list[float] = []
    served: list[float] = []
    same = 0
    t_eval = t_http = 0.0
    for i in range(n):
        scenario = setup.scenario(i)
        log: list[Any] = []
        t0 = time.perf_counter()
        episode = run_episode(scenario, config, person, person_rng(setup.seed, i), log=log)
        t1 = time.perf_counter()
        events = play_served(http, f"served-{config.variant}-{i}", scenario, person, person_rng(setup.seed, i),
                             guidance=config.variant, drone_planner=config.drone_planner)
        t_http += time.perf_counter() - t1
        t_eval += t1 - t0
        measured.append(episode.total_moves / episode.oracle_moves)
        served.append(total_moves(events) / episode.oracle_moves)
        same += game([event_to_dict(e) for e in log]) == game(events)
    m, m_ci = _mean_ci(measured)
    s, s_ci = _mean_ci(served)
    return {"guidance": config.variant, "drones": config.drones, "measured_moves_over_oracle": m,
            "measured_ci95": m_ci, "served_moves_over_oracle": s, "served_ci95": s_ci, "identical_rounds": same,
            "ms_http": 1e3 * t_http / n, "ms_eval": 1e3 * t_eval / n, "served": served}


def run(args: argparse.Namespace) -> dict[str, Any]:
    n = 5 if args.quick else max(1, args.maps)
    setup = EvalSetup(episodes=n, seed=args.seed)
    person = SimulatedPerson.parse(args.human)
    guidances: tuple[str, ...] = getattr(args, "guidance", GUIDANCES)
    drones: str | None = getattr(args, "drone_planner", None)
    # the service plans with PlannerConfig's defaults for the mission's planners: the evaluator does the same
    configs = [PlannerConfig(variant=g, drone_planner=drones) for g in guidances]  # type: ignore[arg-type]
    played = []
    with tempfile.TemporaryDirectory(prefix="mars-bench-served-") as tmp, serve(Path(tmp) / "served.db") as http:
        played = [_play_both(http, setup, config, person, n) for config in configs]
    rows: list[dict[str, Any]] = []
    for p in played:
        name = f"{p['guidance']}+{p['drones']}"
        m, s = p["measured_moves_over_oracle"], p["served_moves_over_oracle"]
        rows += [
            {"figure": f"{name}: moves / oracle served over HTTP ({n} maps, {person.label})", "value": s,
             "unit": "x", "baseline": "mars eval (run_episode) on the same maps", "baseline_value": m,
             "ratio": s / m if m else None, "goal": "equal", "met": abs(s - m) <= max(p["served_ci95"],
                                                                                     p["measured_ci95"], 1e-9)},
            {"figure": f"{name}: rounds identical event for event", "value": p["identical_rounds"],
             "unit": "rounds", "baseline": "rounds played", "baseline_value": n, "ratio": p["identical_rounds"] / n,
             "goal": "all", "met": p["identical_rounds"] == n},
            {"figure": f"{name}: wall time per round served over HTTP", "value": p["ms_http"], "unit": "ms",
             "baseline": "per round in the evaluator", "baseline_value": p["ms_eval"],
             "ratio": p["ms_http"] / p["ms_eval"] if p["ms_eval"] else None, "goal": None, "met": None},
        ]
    first = played[0]
    for p in played[1:]:
        diff = np.asarray(p["served"]) - np.asarray(first["served"])
        d, d_ci = _mean_ci(list(diff))
        rows.append({"figure": f"{p['guidance']}+{p['drones']} minus {first['guidance']}+{first['drones']}: moves "
                               f"/ oracle served, paired by map", "value": d, "unit": "x",
                     "baseline": "95% half-interval of the paired difference", "baseline_value": d_ci,
                     "ratio": None, "goal": "< 0", "met": d + d_ci < 0})
    return {
        "name": "served",
        "maps": n, "seed": setup.seed, "human": person.label,
        "measured_moves_over_oracle": first["measured_moves_over_oracle"], "measured_ci95": first["measured_ci95"],
        "served_moves_over_oracle": first["served_moves_over_oracle"], "served_ci95": first["served_ci95"],
        "identical_rounds": first["identical_rounds"],
        "planners": [{k: v for k, v in p.items() if k != "served"} for p in played],
        "rows": rows,
    }
