"""``mars eval``: Monte Carlo evaluation of drone planners and person models in the study's turn pacing."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

from mars.cli import CliError
from mars.files import read_text
from mars.commands._area import add_area_options, load_search_area
from mars.commands._cluster import add_cluster_options, check_cluster_options, chosen_workers, episode_runner
from planner.config import DRONE_PLANNERS, VARIANTS, PlannerConfig, parse_settings
from planner.errors import ConfigError, PlannerError
from planner.evaluate import EvalSetup, evaluate, parse_maps
from planner.humans import SimulatedPerson

DEFAULT_HUMANS = ("compliant", "greedy", "random")


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "eval", help="Monte Carlo evaluation of planners (the paper's study game by default)",
        description="Plays the study game (paper 5.3) many times with each drone planner and person model and "
                    "prints mean and 95% interval of total moves, moves over the exact oracle, detonations, false "
                    "acts, compliance and switchbacks per round.")
    p.add_argument("--episodes", type=int, default=200, help="maps per configuration (default 200)")
    p.add_argument("--seed", type=int, default=0, help="seed of the maps and of the noise (default 0)")
    p.add_argument("--grid", default="9x5", metavar="COLSxROWS", help="grid size (default 9x5)")
    p.add_argument("--targets", type=int, default=4, help="targets per map (default 4)")
    p.add_argument("--drones", type=int, default=1, help="drones (default 1)")
    p.add_argument("--drone-planner", action="append", default=None, metavar="NAME",
                   help=f"one of {', '.join(DRONE_PLANNERS)}; repeatable or a comma list (default all)")
    p.add_argument("--guidance", default="hindsight", choices=VARIANTS,
                   help="the person's recommendation model (default hindsight, belief sampling)")
    p.add_argument("--human", action="append", default=None, metavar="MODEL",
                   help="compliant[:C], greedy or random; repeatable or a comma list (default all)")
    p.add_argument("--fp", type=float, default=0.10, help="sensor false-positive rate (default 0.10)")
    p.add_argument("--fn", type=float, default=0.01, help="sensor false-negative rate (default 0.01)")
    p.add_argument("--cells-per-leg", type=int, default=3, help="cells each drone flies per turn (default 3)")
    p.add_argument("--max-turns", type=int, default=None, help="stop a round after this many turns")
    add_area_options(p)
    p.add_argument("--cell-size", type=float, default=4.0, metavar="M",
                   help="with --area: cell side in metres (default 4, the study's)")
    p.add_argument("--maps", type=Path, default=None, metavar="FILE",
                   help='play these maps instead of random ones: JSON Lines, one map a line, {"targets": [[row, '
                        'col], ...]} with optional "person_start" [row, col] and "drone_starts" [[row, col], ...] '
                        "on the --grid or --area (then --episodes and --targets are not used)")
    p.add_argument("--set", action="append", default=None, metavar="NAME=VALUE", dest="settings",
                   help="a planner setting other than the defaults (a PlannerConfig field, e.g. samples=128 or "
                        "sample_explore_above_cells=256; docs/planner.md); repeatable")
    p.add_argument("--json", type=Path, default=None, metavar="PATH", help="also write the results as JSON")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_cluster_options(p)
    p.set_defaults(func=run)


def _split(values: list[str] | None, default: tuple[str, ...]) -> list[str]:
    if not values:
        return list(default)
    return [v.strip() for item in values for v in item.split(",") if v.strip()]


def _parse_grid(text: str) -> tuple[int, int]:
    try:
        cols, rows = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise CliError(f"--grid must be COLSxROWS, e.g. 9x5, got {text!r}") from None
    if cols < 1 or rows < 1 or cols * rows < 2:
        raise CliError(f"--grid must have at least 2 cells, got {text!r}")
    return cols, rows


class _Progress:
    """A bar on stderr: redrawn in place on a terminal, one line per 10% otherwise."""

    def __init__(self, tty: bool) -> None:
        self.tty = tty
        self.t0 = time.monotonic()
        self.last = 0.0
        self.decile = -1

    def __call__(self, done: int, total: int) -> None:
        now = time.monotonic()
        if self.tty:
            if done < total and now - self.last < 0.2:
                return
        else:
            decile = 10 * done // max(total, 1)
            if decile == self.decile:
                return
            self.decile = decile
        self.last = now
        width = 30
        filled = int(width * done / max(total, 1))
        rate = done / max(now - self.t0, 1e-9)
        eta = (total - done) / rate if rate > 0 else 0.0
        lead = "\r" if self.tty else ""
        sys.stderr.write(f"{lead}[{'#' * filled}{'.' * (width - filled)}] {done}/{total} "
                         f"episodes, {now - self.t0:.0f}s, eta {eta:.0f}s ")
        if done >= total or not self.tty:
            sys.stderr.write("\n")
        sys.stderr.flush()


def _fmt(mean: float, ci: float, digits: int = 2) -> str:
    if not math.isfinite(mean):
        return "-"
    return f"{mean:.{digits}f} +- {ci:.{digits}f}"


def format_table(results: list[dict[str, Any]]) -> str:
    head = ["drone planner", "person", "total moves", "moves/oracle", "detonations", "false acts", "compliance",
            "defuse-indep.", "switchbacks"]
    rows = [head]
    for r in results:
        rows.append([
            r["drone_planner"], r["human"], _fmt(r["mean_total_moves"], r["total_moves_ci95"], 1),
            _fmt(r["mean_moves_over_oracle"], r["moves_over_oracle_ci95"]),
            _fmt(r["detonations_per_round"], r["detonations_ci95"], 3),
            _fmt(r["false_acts_per_round"], r["false_acts_ci95"], 1),
            _fmt(r["compliance"], r["compliance_ci95"]),
            _fmt(r["defuse_independent_compliance"], r["defuse_independent_compliance_ci95"]),
            _fmt(r["switchbacks_per_round"], r["switchbacks_ci95"]),
        ])
    widths = [max(len(row[i]) for row in rows) for i in range(len(head))]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(row, widths)).rstrip() for row in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    cols, rows = _parse_grid(args.grid)
    area = load_search_area(args, args.cell_size)
    if area is not None:
        rows, cols = area.grid.shape
        if args.grid != "9x5":
            raise CliError("--grid and --area exclude each other: the area's grid is laid over its polygon")
        if not 1 <= args.targets < int(area.walkable.sum()):
            raise CliError(f"--targets must be in [1, {int(area.walkable.sum()) - 1}] for the area's open cells, "
                           f"got {args.targets}")
    if args.episodes < 1:
        raise CliError(f"--episodes must be >= 1, got {args.episodes}")
    if not 1 <= args.targets < cols * rows:
        raise CliError(f"--targets must be in [1, {cols * rows - 1}], got {args.targets}")
    if not 1 <= args.drones <= 64:
        raise CliError(f"--drones must be in [1, 64], got {args.drones}")
    if args.targets > 16:
        raise CliError("--targets: the exact oracle handles at most 16 targets")
    if args.cells_per_leg < 1:
        raise CliError(f"--cells-per-leg must be >= 1, got {args.cells_per_leg}")
    if args.max_turns is not None and args.max_turns < 1:
        raise CliError(f"--max-turns must be >= 1, got {args.max_turns}")
    for name in ("fp", "fn"):
        value = getattr(args, name)
        if not 0.0 <= value < 0.5:
            raise CliError(f"--{name} must be in [0, 0.5), got {value}")
    planners = _split(args.drone_planner, DRONE_PLANNERS)
    for name in planners:
        if name not in DRONE_PLANNERS:
            raise CliError(f"--drone-planner: unknown {name!r}; expected one of {', '.join(DRONE_PLANNERS)}")
    try:
        humans = [SimulatedPerson.parse(h) for h in _split(args.human, DEFAULT_HUMANS)]
    except PlannerError as exc:
        raise CliError(f"--human: {str(exc).removeprefix('human: ')}") from None
    try:
        settings = parse_settings(args.settings or [])
    except ConfigError as exc:
        raise CliError(f"--set: {str(exc).removeprefix('settings: ')}" if exc.field == "settings" else f"--set {exc}") from None
    setup = EvalSetup(cols=cols, rows=rows, targets=args.targets, drones=args.drones, fp=args.fp, fn=args.fn,
                      episodes=args.episodes, seed=args.seed, cells_per_leg=args.cells_per_leg,
                      max_turns=args.max_turns, area=area)
    if area is not None:
        print(f"area: {area.spec.area_m2:.0f} m2, grid {cols}x{rows} of {args.cell_size:g} m cells, "
              f"{int(area.walkable.sum())} open, {int((~area.inside).sum())} outside, "
              f"{int((area.inside & area.blocked).sum())} no-go", file=sys.stderr)
    if args.maps is not None:
        lines = read_text(args.maps, CliError, "--maps: ").splitlines()
        try:
            maps = parse_maps(lines, setup.grid, area=area, where="--maps")
        except PlannerError as exc:
            raise CliError(str(exc)) from None
        if any(len(m.targets) > 16 for m in maps):
            raise CliError("--maps: the exact oracle handles at most 16 targets per map")
        setup = dataclasses.replace(setup, maps=maps)
    if settings:
        print("planner settings: " + ", ".join(f"{k}={v}" for k, v in settings.items()), file=sys.stderr)
    progress = None if args.no_progress else _Progress(sys.stderr.isatty())
    check_cluster_options(args)
    t0 = time.monotonic()
    n_episodes = len(planners) * len(humans) * setup.n_episodes
    workers = chosen_workers(args, n_episodes)
    with episode_runner(args, n_episodes, announce=not args.no_progress) as runner:
        results = evaluate(setup, planners, humans, guidance=args.guidance, base=PlannerConfig(**settings),
                           progress=progress, runner=runner)
    wall_s = time.monotonic() - t0
    print(format_table(results))
    if args.json is not None:
        config = {**setup.to_dict(), "guidance": args.guidance, "drone_planners": planners,
                  "humans": [h.label for h in humans], "planner_settings": settings}
        run_info = {"wall_s": round(wall_s, 3), "workers": workers, "scheduler": args.scheduler}
        try:
            args.json.write_text(json.dumps({"config": config, "results": results, "run": run_info},
                                            indent=2) + "\n",
                                 encoding="utf-8")
        except OSError as exc:
            raise CliError(f"cannot write {args.json}: {exc.strerror}") from None
    return 0
