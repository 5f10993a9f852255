"""``mars replay DB``: rebuild missions from an event store and print their state and study metrics."""

from __future__ import annotations

import argparse
import contextlib
import json
from pathlib import Path
from typing import Any

from mars.cli import CliError
from mission import StoreError, compute_metrics, open_store, replay
from mission.storage import is_url, redact


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = subparsers.add_parser("replay", help="replay an event store: state and metrics of its missions",
                              description="Fold every event of a mission's log into its state, exactly as the "
                                          "service does on restart, and print the state and the study metrics.")
    p.add_argument("db", help="event store: a SQLite file or a postgresql:// URL (mars serve --db)")
    p.add_argument("--mission", help="only this mission id (default: all)")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not is_url(args.db) and not Path(args.db).exists():
        raise CliError(f"no such event store: {args.db}")
    try:
        store = open_store(str(args.db), writer=False)  # beside a running mars serve too
    except StoreError as exc:
        raise CliError(str(exc)) from None
    with contextlib.closing(store):
        ids = [args.mission] if args.mission else store.missions()
        if args.mission and args.mission not in store.missions():
            raise CliError(f"no mission {args.mission!r} in {redact(args.db)} (has: {', '.join(store.missions()) or 'none'})")
        out: list[dict[str, Any]] = []
        for mission_id in ids:
            events = store.load(mission_id)
            state = replay(events)
            metrics = compute_metrics(events)
            pmf = state.pmf()
            row, col = divmod(int(pmf.argmax()), pmf.shape[1])
            summary: dict[str, Any] = {
                "mission_id": mission_id, "events": len(events), "ended": state.ended, "end_reason": state.end_reason,
                "person": state.person, "drones": {str(k): v for k, v in state.drones.items()},
                "goals_left": state.goals_left, "entropy_bits": state.belief.entropy_bits(),
                "most_likely_cell": [row, col], "most_likely_p": float(pmf[row, col]), "metrics": metrics.to_dict(),
            }
            out.append(summary)
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    for s in out:
        print("\n".join(_text(s)))
    return 0


def _cell(cell: Any) -> str:
    return "-" if cell is None else f"({cell[0]}, {cell[1]})"


def _text(s: dict[str, Any]) -> list[str]:
    """A mission's summary as lines for a person (no Python reprs: no dicts, tuples or None)."""
    m = s["metrics"]
    status = f"ended ({s['end_reason'] or 'no reason given'})" if s["ended"] else "running"
    drones = ", ".join(f"drone {sid} at {_cell(cell)}" for sid, cell in s["drones"].items()) or "no drones"
    rate = m["compliance_rate"]
    return [
        f"mission {s['mission_id']}: {s['events']} events, {status}",
        (f"  person at {_cell(s['person'])}, {drones}, goals left {s['goals_left']:.2f}, "
         f"entropy {s['entropy_bits']:.2f} bits, most likely cell {_cell(s['most_likely_cell'])} "
         f"p={s['most_likely_p']:.3f}"),
        (f"  total moves {m['total_moves']} ({m['steps']} steps, {m['acts']} acts), total time "
         f"{m['total_time_s']:.1f} s, found {m['targets_found']}, detonations {m['detonations']}, "
         f"false acts {m['false_acts']}, compliance {'-' if rate is None else f'{rate:.0%}'}"),
    ]
