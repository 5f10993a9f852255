"""``mars sweep FILE``: every combination of a sweep spec on the same paired maps, a tidy table and its plots."""

from __future__ import annotations

import argparse
import concurrent.futures
import datetime
import json
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from mars.cli import CliError
from mars.commands._cluster import add_cluster_options, check_cluster_options, episode_runner
from mars.commands.eval import _Progress
from mars.sweep import Config, Spec, SweepError, load_spec, make_row, read_table, write_table
from planner.evaluate import Runner, evaluate
from planner.humans import SimulatedPerson


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "sweep", help="run every combination of a sweep spec (YAML or JSON) and tabulate and plot the results",
        description="Plays every configuration of a sweep spec (game, drone planners, guidance, person models and "
                    "the parameters to vary) on the same paired maps, writes OUT/sweep.csv and OUT/sweep.parquet "
                    "(one row per configuration, keyed by its hash) and PNG plots. Rows already in OUT's table "
                    "are reused, not played again. See docs/scale.md.")
    p.add_argument("spec", type=Path, metavar="FILE", help="the sweep spec (.yaml, .yml or .json)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="directory of the table and the plots")
    p.add_argument("--no-plots", action="store_true", help="write the table only")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_cluster_options(p)
    p.set_defaults(func=run)


Group = tuple[list[Config], list[str], list[str]]
#: How many ``evaluate`` calls share a cluster at once, so its workers do not idle at the tail of each call.
GROUPS_IN_FLIGHT = 8


def _groups(todo: Sequence[Config]) -> list[Group]:
    """The configurations to play as few ``evaluate`` calls: per (game, guidance), one call for the whole
    planners x persons product when all of it is to play, else one call per drone planner."""
    by_game: dict[str, list[Config]] = {}
    for c in todo:
        by_game.setdefault(json.dumps([c.game, c.guidance], sort_keys=True), []).append(c)
    out: list[Group] = []
    for configs in by_game.values():
        planners = list(dict.fromkeys(c.drone_planner for c in configs))
        humans = list(dict.fromkeys(c.human for c in configs))
        if len(configs) == len(planners) * len(humans):
            out.append((configs, planners, humans))
            continue
        for dp in planners:
            mine = [c for c in configs if c.drone_planner == dp]
            out.append((mine, [dp], [c.human for c in mine]))
    return out


def _summary(spec: Spec, rows: Sequence[dict[str, Any]]) -> str:
    head = [*spec.vary, "drone planner", "guidance", "person", "moves/oracle", "detonations", "wall s"]
    table = [head]
    for r in rows:
        table.append([*(str(r[k]) for k in spec.vary), r["drone_planner"], r["guidance"], r["human"],
                      f"{r['mean_moves_over_oracle']:.2f} +- {r['moves_over_oracle_ci95']:.2f}",
                      f"{r['detonations_per_round']:.3f}", f"{r['wall_s']:.1f}"])
    widths = [max(len(row[i]) for row in table) for i in range(len(head))]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(row, widths)).rstrip() for row in table]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def _play(group: Group, runner: Runner | None, step: Callable[[int, int], None]) \
        -> tuple[list[Config], list[dict[str, Any]], float]:
    configs, planners, humans = group
    t0 = time.monotonic()
    people = [SimulatedPerson.parse(h) for h in humans]
    results = evaluate(configs[0].setup(), planners, people, guidance=configs[0].guidance, progress=step,
                       runner=runner)
    return configs, results, time.monotonic() - t0


def _played(groups: Sequence[Group], runner: Runner | None, step: Callable[[int, int], None]) \
        -> Iterator[tuple[list[Config], list[dict[str, Any]], float]]:
    """Each group's configurations, results and wall time, as each group finishes. In this process the groups
    play one after the other; on a cluster, up to :data:`GROUPS_IN_FLIGHT` ``evaluate`` calls submit their
    episodes at once (the Dask client is thread-safe)."""
    if runner is None:
        for group in groups:
            yield _play(group, None, step)
        return
    pool = concurrent.futures.ThreadPoolExecutor(min(GROUPS_IN_FLIGHT, max(len(groups), 1)),
                                                 thread_name_prefix="mars-sweep")
    try:
        futures = [pool.submit(_play, group, runner, step) for group in groups]
        for future in concurrent.futures.as_completed(futures):
            yield future.result()
    finally:
        pool.shutdown(wait=False, cancel_futures=True)


def _save(rows: Sequence[dict[str, Any]], out: Path) -> tuple[Path, Path]:
    try:
        return write_table(rows, out)
    except OSError as exc:
        raise CliError(f"cannot write the table in {out}: {exc.strerror}") from None


def run(args: argparse.Namespace) -> int:
    check_cluster_options(args)
    try:
        spec = load_spec(args.spec)
        earlier = read_table(args.out)
    except SweepError as exc:
        raise CliError(str(exc)) from None
    if args.out.exists() and not args.out.is_dir():
        raise CliError(f"--out {args.out} is not a directory")
    done = {r["config_hash"]: r for r in earlier}
    configs = spec.configs()
    todo = [c for c in configs if c.hash not in done]
    n_episodes = len(todo) * spec.game["episodes"]
    print(f"reused {len(configs) - len(todo)} of {len(configs)} configurations from {args.out / 'sweep.parquet'}; "
          f"playing {len(todo)} ({n_episodes} episodes)", file=sys.stderr)
    progress = None if args.no_progress else _Progress(sys.stderr.isatty())
    wanted = {c.hash for c in configs}
    kept = [r for r in earlier if r["config_hash"] not in wanted]  # rows of earlier specs: never thrown away
    played = 0

    def table() -> list[dict[str, Any]]:
        return [done[c.hash] for c in configs if c.hash in done] + kept

    lock = threading.Lock()

    def step(k: int, total: int) -> None:  # one more episode done, in any group
        nonlocal played
        with lock:
            played += 1
            if progress is not None:
                progress(played, n_episodes)

    with episode_runner(args, n_episodes) as runner:
        for group, results, wall_s in _played(_groups(todo), runner, step):
            stamp = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
            by_pair = {(r["drone_planner"], r["human"]): r for r in results}
            for c in group:
                done[c.hash] = make_row(c, by_pair[(c.drone_planner, c.human)], wall_s=wall_s / len(results),
                                        played_at=stamp)
            _save(table(), args.out)  # after every group, so an interrupted sweep keeps what it finished
    rows = table()
    parquet, csv_path = _save(rows, args.out)
    print(_summary(spec, rows[:len(configs)]))
    written = [parquet, csv_path]
    if not args.no_plots:
        from mars.sweep_plot import plot_sweep

        written += plot_sweep(spec, rows[:len(configs)], args.out)
    note = f" ({len(kept)} rows of earlier specs kept)" if kept else ""
    print(f"played {played} episodes; wrote {', '.join(p.name for p in written)} in {args.out}{note}",
          file=sys.stderr)
    return 0
