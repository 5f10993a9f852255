"""``mars replay DB``: rebuild missions from an event store and print their state and study metrics."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from mars.cli import CliError
from mission import EventStore, StoreError, compute_metrics, replay


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = subparsers.add_parser("replay", help="replay an event store: state and metrics of its missions",
                              description="Fold every event of a mission's log into its state, exactly as the "
                                          "service does on restart, and print the state and the study metrics.")
    p.add_argument("db", type=Path, help="SQLite event store (mars serve --db FILE)")
    p.add_argument("--mission", help="only this mission id (default: all)")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not args.db.exists():
        raise CliError(f"no such event store: {args.db}")
    try:
        store = EventStore(args.db, writer=False)  # beside a running mars serve too
    except StoreError as exc:
        raise CliError(str(exc)) from None
    with store:
        ids = [args.mission] if args.mission else store.missions()
        if args.mission and args.mission not in store.missions():
            raise CliError(f"no mission {args.mission!r} in {args.db} (has: {', '.join(store.missions()) or 'none'})")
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
        m = s["metrics"]
        print(f"mission {s['mission_id']}: {s['events']} events, {'ended (' + str(s['end_reason']) + ')' if s['ended'] else 'running'}")
        print(f"  person at {s['person']}, drones {s['drones']}, goals left {s['goals_left']:.2f}, "
              f"entropy {s['entropy_bits']:.2f} bits, most likely cell {tuple(s['most_likely_cell'])} p={s['most_likely_p']:.3f}")
        print(f"  total moves {m['total_moves']} ({m['steps']} steps, {m['acts']} acts), total time {m['total_time_s']:.1f} s, "
              f"found {m['targets_found']}, detonations {m['detonations']}, false acts {m['false_acts']}, "
              f"compliance {m['compliance_rate'] if m['compliance_rate'] is not None else '-'}")
    return 0
