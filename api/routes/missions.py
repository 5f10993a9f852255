"""Missions: create, list, get, end, and operator commands (pause, resume, set the guidance condition)."""

from __future__ import annotations

import dataclasses
import secrets
import time
from typing import Annotated, Any

import numpy as np
from fastapi import APIRouter, Body, status

from api.deps import OperatorDep, ServiceDep, SettingsDep, ViewerDep
from api.errors import InvalidRequest
from api.routes._common import READ_ERRORS, WRITE_ERRORS
from api.schemas.missions import CommandIn, EndIn, MissionCreate, MissionList, MissionOut, SetCondition
from api.service import MissionService
from mission import (STUDY_GRID, AreaSpec, GridSpec, MissionConfig, Scenario, SearchArea, SensorModel, SpecError,
                     lay_grid)
from mission.area_formats import parse_area
from mission.prior import PriorLayer, prior_pmf
from mission import MissionEnded as MissionEndedEvent
from mission.scenario import default_starts
from planner.config import DEFAULT_DRONES

router = APIRouter(prefix="/missions", tags=["missions"])

def _check_size(rows: int, cols: int, field: str, max_cells: int) -> None:
    if rows * cols > max_cells:
        raise InvalidRequest(field, f"a grid of {rows}x{cols} = {rows * cols} cells exceeds the service's limit of "
                                    f"{max_cells} cells per mission (MARS_MAX_GRID_CELLS)")


def config_from_request(body: MissionCreate, service: MissionService, *, max_cells: int) -> MissionConfig:
    """The mission's config; a bad combination raises ``SpecError``/``InvalidRequest`` naming the field.

    ``max_cells`` bounds the grid: every input is re-planned, and planning time grows with the cells.
    """
    mission_id = body.mission_id or f"m-{secrets.token_hex(4)}"
    if mission_id in service:
        raise InvalidRequest("mission_id", f"a mission {mission_id!r} already exists")
    if body.grid is not None:
        _check_size(body.grid.rows, body.grid.cols, "grid", max_cells)
    grid = GridSpec(**body.grid.model_dump()) if body.grid is not None else STUDY_GRID
    area = _area(body, grid, max_cells)
    if area is not None:
        grid = area.grid
    sensor = SensorModel(body.fp_rate, body.fn_rate)
    person, drones = default_starts(grid, body.drones, area)
    if body.person_start is not None:
        person = (body.person_start[0], body.person_start[1])
    if body.drone_starts is not None:
        if len(body.drone_starts) != body.drones:
            raise InvalidRequest("drone_starts", f"need one start per drone ({body.drones}), got {len(body.drone_starts)}")
        drones = tuple((d[0], d[1]) for d in body.drone_starts)
    common: dict[str, Any] = {
        "expected_targets": body.expected_targets, "targets_known": body.targets_known, "pacing": body.pacing,
        "condition": body.condition, "guidance": body.guidance, "cells_per_leg": body.cells_per_leg, "name": body.name,
        "drone_planner": body.drone_planner or DEFAULT_DRONES[body.guidance],
        "prior_layer": _prior(body, grid, area),
        "tak_publish": body.tak_publish, "tak_person_uid": body.tak_person_uid,
        "tak_person_callsign": body.tak_person_callsign,
    }
    sim = body.simulation
    if sim is None:
        return MissionConfig(mission_id=mission_id, grid=grid, sensor=sensor, drone_ids=tuple(range(1, body.drones + 1)),
                             drone_starts=drones, person_start=person, survey_alt_m=body.survey_alt_m, area=area,
                             **common)
    given = [name for name in ("seed", "targets", "scenario") if getattr(sim, name) is not None]
    if len(given) > 1:
        raise InvalidRequest("simulation", f"give one of seed, targets or scenario, not {' and '.join(given)}")
    if sim.scenario is not None:
        try:
            scenario = Scenario.from_dict(sim.scenario)
        except SpecError:
            raise
        except (TypeError, ValueError) as exc:  # e.g. "targets": [1] or "fp_rate": "x": a client error, not a 500
            raise InvalidRequest("simulation.scenario", f"is not a valid scenario: {exc}") from None
        _check_size(scenario.grid.rows, scenario.grid.cols, "simulation.scenario", max_cells)
        if body.grid is not None and scenario.grid != grid:
            raise InvalidRequest("grid", "differs from the scenario's grid; omit it to use the scenario's")
        if area is not None:
            raise InvalidRequest("area", "give the area inside the scenario, not beside it")
    else:
        if sim.targets is not None:
            scenario = Scenario(grid=grid, targets=tuple((t[0], t[1]) for t in sim.targets), sensor=sensor,
                                person_start=person, drone_starts=drones, survey_alt_m=body.survey_alt_m, area=area)
        else:
            n = sim.n_targets if sim.n_targets is not None else round(body.expected_targets)
            scenario = dataclasses.replace(Scenario.random(grid, n, sim.seed, sensor=sensor, area=area,
                                                           survey_alt_m=body.survey_alt_m),
                                           person_start=person, drone_starts=drones)
    if body.person_start is not None:
        scenario = dataclasses.replace(scenario, person_start=person)
    if body.drone_starts is not None:
        scenario = dataclasses.replace(scenario, drone_starts=drones)
    scenario.check_reachable()  # a target the person cannot walk to would keep the mission from ever ending
    if "expected_targets" not in body.model_fields_set:
        common["expected_targets"] = float(scenario.n_targets)
    return MissionConfig.for_scenario(mission_id, scenario, **common)


def _prior(body: MissionCreate, grid: GridSpec, area: SearchArea | None) -> PriorLayer | None:
    """The prior layer, checked on the mission's open cells (a layer with no weight there is a 422)."""
    if body.prior is None:
        return None
    layer = PriorLayer.parse(body.prior)
    open_cells = area.walkable if area is not None else np.ones(grid.shape, dtype=bool)
    prior_pmf(layer, grid, open_cells, body.expected_targets)
    return layer


def _area(body: MissionCreate, grid: GridSpec, max_cells: int) -> SearchArea | None:
    """The mission's search area: masks on the given grid, or a grid laid over the area."""
    if body.area is None:
        if body.no_go:
            raise InvalidRequest("no_go", "no-go zones need an `area` (the polygon searched)")
        return None
    geometry, doc_no_go = parse_area(body.area)
    spec = AreaSpec.parse(geometry, [*doc_no_go, *(body.no_go or [])], body.heading_deg)
    if body.grid is not None:
        return SearchArea.on(spec, grid)
    cell = body.cell_size_m if body.cell_size_m is not None else 10.0
    laid = lay_grid(spec, cell)
    _check_size(laid.rows, laid.cols, "area", max_cells)
    return SearchArea.on(spec, laid)


@router.post("", status_code=status.HTTP_201_CREATED, response_model=MissionOut, responses=WRITE_ERRORS,
             summary="Create a mission (simulated with `simulation`, else a field mission)")
async def create_mission(body: MissionCreate, service: ServiceDep, settings: SettingsDep,
                         _: OperatorDep) -> dict[str, Any]:
    config = config_from_request(body, service, max_cells=settings.max_grid_cells)
    runtime = await service.create(config)
    return runtime.mission_view()


@router.get("", response_model=MissionList, responses=READ_ERRORS, summary="All missions, oldest first")
async def list_missions(service: ServiceDep, _: ViewerDep) -> dict[str, Any]:
    return {"items": [m.mission_view() for m in service.missions()]}


@router.get("/{mission_id}", response_model=MissionOut, responses=READ_ERRORS, summary="One mission")
async def get_mission(mission_id: str, service: ServiceDep, _: ViewerDep) -> dict[str, Any]:
    return service.get(mission_id).mission_view()


@router.post("/{mission_id}/end", response_model=MissionOut, responses=WRITE_ERRORS, summary="End a mission")
async def end_mission(mission_id: str, body: EndIn, service: ServiceDep, _: OperatorDep) -> dict[str, Any]:
    runtime = service.get(mission_id)
    await runtime.submit([MissionEndedEvent(time.time(), body.reason)], plan=None)
    return runtime.mission_view()


@router.post("/{mission_id}/commands", response_model=MissionOut, responses=WRITE_ERRORS,
             summary="Pause, resume, or switch the guidance condition (every stream client is resynced)")
async def command(mission_id: str, body: Annotated[CommandIn, Body(discriminator="command")], service: ServiceDep,
                  _: OperatorDep) -> dict[str, Any]:
    runtime = service.get(mission_id)
    await runtime.command(body.command, body.value if isinstance(body, SetCondition) else None)
    return runtime.mission_view()
