"""Study measures (paper section 5.6) computed from a mission's event log.

- total moves: the person's actions, steps and acts ("the total number of moves needed to solve the puzzle");
- total time: seconds from mission creation to the last game event (a person's action, a detonation or the
  end), so telemetry arriving after the round does not lengthen it;
- time per move: total time / total moves;
- compliance rate: the share of actions that matched the recommendation shown at that moment (actions with no
  recommendation shown are not counted);
- defuse-independent compliance rate: the same with unrecommended acts left out, i.e. how often the person
  stayed on the recommended path (the paper's measure for "overly conservative defuse actions");
plus targets found, detonations, false acts (acts on empty cells) and readings.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import asdict, dataclass
from typing import Any

from mission.events import Detonation, Event, MissionCreated, MissionEnded, PersonActed, PersonMoved, Reading


@dataclass(frozen=True, slots=True)
class Metrics:
    total_moves: int
    steps: int
    acts: int
    total_time_s: float
    time_per_move_s: float | None
    compliance_rate: float | None
    defuse_independent_compliance_rate: float | None
    targets_found: int
    detonations: int
    false_acts: int
    readings: int

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def compute_metrics(events: Iterable[Event]) -> Metrics:
    steps = acts = found = det = false_acts = readings = 0
    followed = shown = 0
    di_followed = di_shown = 0
    t0: float | None = None
    t_last = 0.0
    for e in events:
        if isinstance(e, MissionCreated):
            t0 = e.t_s
        if t0 is None:
            t0 = e.t_s
        if isinstance(e, (PersonMoved, PersonActed, Detonation, MissionEnded)):
            t_last = max(t_last, e.t_s)
        if isinstance(e, Reading):
            readings += 1
        elif isinstance(e, Detonation):
            det += 1
        elif isinstance(e, (PersonMoved, PersonActed)):
            action = e.direction if isinstance(e, PersonMoved) else "act"
            if isinstance(e, PersonMoved):
                steps += 1
            else:
                acts += 1
                if e.outcome == "target":
                    found += 1
                else:
                    false_acts += 1
            if e.recommended is not None:
                shown += 1
                followed += int(action == e.recommended)
                if not (action == "act" and e.recommended != "act"):
                    di_shown += 1
                    di_followed += int(action == e.recommended)
    total = steps + acts
    total_time = max(0.0, t_last - t0) if t0 is not None else 0.0
    return Metrics(
        total_moves=total, steps=steps, acts=acts, total_time_s=total_time,
        time_per_move_s=total_time / total if total else None,
        compliance_rate=followed / shown if shown else None,
        defuse_independent_compliance_rate=di_followed / di_shown if di_shown else None,
        targets_found=found, detonations=det, false_acts=false_acts, readings=readings,
    )
