"""JSON views of a running mission: what REST returns and what the stream sends (``data`` of each message).

Pure functions of the mission state and the current plan; positions get WGS84 ``lat_deg``/``lon_deg`` from cell
centres computed once per mission.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from api.heatmap import colormap_spec
from api.plan_view import AlertView, PlanView
from mission import Grid, MissionState
from mission.scenario import Cell

PATH_CONDITIONS = frozenset({"arrow", "combined"})
PMF_CONDITIONS = frozenset({"heatmap", "combined"})


@dataclass(frozen=True)
class CellCentres:
    """Centres of every cell: ``lat_deg`` and ``lon_deg`` arrays of shape ``(rows, cols)``."""

    lat_deg: npt.NDArray[np.float64]
    lon_deg: npt.NDArray[np.float64]

    @classmethod
    def of(cls, grid: Grid) -> CellCentres:
        lat, lon = grid.cell_centers()
        return cls(lat, lon)

    def cell(self, cell: Cell) -> dict[str, Any]:
        r, c = cell
        return {"row": r, "col": c, "lat_deg": float(self.lat_deg[r, c]), "lon_deg": float(self.lon_deg[r, c])}


def status_of(state: MissionState) -> str:
    return "ended" if state.ended else "paused" if state.paused else "running"


def mission_view(
    state: MissionState,
    centres: CellCentres,
    *,
    last_event_seq: int,
    planner: str,
    drone_source: str,
    written_by: str | None = None,
) -> dict[str, Any]:
    cfg = state.config
    return {
        "mission_id": cfg.mission_id,
        "name": cfg.name,
        "status": status_of(state),
        "ended_reason": state.end_reason,
        "pacing": cfg.pacing,
        "condition": state.condition,
        "simulated": cfg.scenario is not None,
        "drone_source": drone_source,
        "planner": planner,
        "grid": cfg.grid.to_dict(),
        "fp_rate": cfg.sensor.fp_rate,
        "fn_rate": cfg.sensor.fn_rate,
        "expected_targets": cfg.expected_targets,
        "targets_known": cfg.targets_known,
        "targets_left": round(state.goals_left) if cfg.targets_known else None,
        "cells_per_leg": cfg.cells_per_leg,
        "turn": state.moves + state.acts,
        "person": centres.cell(state.person) if state.person is not None else None,
        "actions": state.moves + state.acts,
        "moves": state.moves,
        "acts": state.acts,
        "targets_found": state.targets_found,
        "false_acts": state.false_acts,
        "detonations": state.detonations,
        "readings": state.readings,
        "found": [list(c) for c in state.found],
        "detonations_at": [list(c) for c in state.detonated],
        "last_event_seq": last_event_seq,
        "t_start_s": state.t_start_s,
        "t_s": state.t_s,
        "written_by": written_by,
    }


def pmf_view(state: MissionState) -> dict[str, Any]:
    pmf = np.asarray(state.pmf(), dtype=np.float64)
    return {
        "rows": int(pmf.shape[0]),
        "cols": int(pmf.shape[1]),
        "p": pmf.tolist(),
        "resolved": np.asarray(state.belief.resolved, dtype=bool).tolist(),
        "max_p": float(pmf.max()),
        "expected_targets": state.belief.expected_targets(),
        "entropy_bits": state.belief.entropy_bits(),
        "scale": "log10",
    }


def guidance_view(state: MissionState, plan: PlanView | None, centres: CellCentres) -> dict[str, Any]:
    turn = state.moves + state.acts
    if plan is None or state.ended or state.person is None:
        why = f"the mission has ended ({state.end_reason})" if state.ended else "no plan yet"
        return {"turn": turn, "planner": plan.planner if plan else None, "path": [], "actions": [],
                "next_action": None, "act_cell": None, "explanation": [why], "changes": [], "changed": False,
                "switchbacks": plan.switchbacks if plan else 0, "alerts": []}
    return {
        "turn": turn,
        "planner": plan.planner,
        "path": [centres.cell(c) for c in plan.path],
        "actions": list(plan.actions),
        "next_action": plan.next_action,
        "act_cell": centres.cell(plan.act_cell) if plan.act_cell is not None else None,
        "explanation": list(plan.explanation),
        "changes": list(plan.changes),
        "changed": plan.changed,
        "switchbacks": plan.switchbacks,
        "alerts": [a.to_dict() for a in plan.alerts],
    }


def turn_view(state: MissionState, *, phase: str, turns_flown: int, legs: dict[str, Any] | None = None,
              vehicles: dict[str, Any] | None = None) -> dict[str, Any]:
    """Whose turn it is: ``phase`` "person" (act now) or "drones" (they fly this turn's legs); ``legs`` and
    ``vehicles`` for a mission flown by vehicles."""
    return {
        "mission_id": state.config.mission_id,
        "pacing": state.config.pacing,
        "status": "ended" if state.ended else "running",
        "phase": "person" if state.ended else phase,
        "turn": state.moves + state.acts,
        "turns_flown": turns_flown,
        "person_actions": state.moves + state.acts,
        "legs": legs or {},
        "vehicles": vehicles or {},
    }


def vehicle_view(state: MissionState, system_id: int, centres: CellCentres, *, source: str) -> dict[str, Any]:
    cell = state.drones[system_id]
    status = state.vehicles.get(system_id)
    out = {"system_id": system_id, **centres.cell(cell), "source": source}
    out.update(
        {
            "leg": [list(c) for c in (status.leg if status else ())],
            "link_state": status.link if status else None,
            "battery_pct": status.battery_pct if status else None,
            "last_item_reached": status.last_item_reached if status else None,
        }
    )
    return out


def snapshot_view(
    condition: str,
    mission: dict[str, Any],
    drones: list[dict[str, Any]],
    pmf: dict[str, Any] | None,
    guidance: dict[str, Any],
    alerts: Iterable[AlertView],
) -> dict[str, Any]:
    """The full state for one condition: ``pmf`` only for heatmap/combined, ``guidance`` only for arrow/combined."""
    out: dict[str, Any] = {
        "condition": condition,
        "mission": {**mission, "condition": condition},
        "drones": drones,
        "alerts": [a.to_dict() for a in alerts],
        "colormap": colormap_spec(),
    }
    if condition in PMF_CONDITIONS and pmf is not None:
        out["pmf"] = pmf
    if condition in PATH_CONDITIONS:
        out["guidance"] = guidance
    return out
