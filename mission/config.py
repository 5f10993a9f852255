"""What a mission is: its grid, sensor, expected targets, pacing, guidance condition and drones."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from mission.area import SearchArea, everything_open
from mission.errors import SpecError
from mission.grid import GridSpec
from mission.prior import PriorLayer
from mission.scenario import Cell, Scenario, check_start
from mission.sensor import SensorModel

Pacing = Literal["turns", "live"]
Condition = Literal["arrow", "heatmap", "combined"]
PACINGS: tuple[str, ...] = ("turns", "live")
CONDITIONS: tuple[str, ...] = ("arrow", "heatmap", "combined")
PLANNERS: tuple[str, ...] = ("mars", "mars-paper", "lookahead", "lawnmower", "greedy", "random", "none")
#: The person's planners (planner.VARIANTS): the tuned MDP, the paper's MDP, belief sampling.
GUIDANCES: tuple[str, ...] = ("mars", "mars-paper", "hindsight")
MAX_DRONES = 64


@dataclass(frozen=True)
class MissionConfig:
    """A mission's fixed configuration, recorded in its first event.

    ``expected_targets`` seeds the uniform prior (``prior``, a ``(rows, cols)`` nested tuple, overrides it);
    when ``targets_known`` the mission ends once that many targets were found or detonated (the study's rule).
    ``drone_ids`` are MAVLink system ids, one per entry of ``drone_starts``. ``scenario`` is the hidden ground
    truth of a simulated mission (``None`` in the field). ``area`` is the polygon searched and its no-go zones
    (``None``: the whole grid); its masks are :attr:`inside`, :attr:`blocked`, :attr:`walkable`, :attr:`walls`.
    ``prior_layer`` (uniform, regions, lkp; :mod:`mission.prior`) builds the prior when ``prior`` is None.
    """

    mission_id: str
    grid: GridSpec
    sensor: SensorModel = field(default_factory=SensorModel)
    expected_targets: float = 4.0
    targets_known: bool = True
    prior: tuple[tuple[float, ...], ...] | None = None
    pacing: Pacing = "turns"
    condition: Condition = "combined"
    drone_ids: tuple[int, ...] = (1,)
    drone_starts: tuple[Cell, ...] = ((4, 8),)
    person_start: Cell = (0, 0)
    #: a new mission's planners: belief sampling and its look-ahead drones (docs/planner.md, "Belief sampling");
    #: a stored mission without these fields (logged before they were the default) reads back as "mars"
    drone_planner: str = "lookahead"
    guidance: str = "hindsight"
    cells_per_leg: int = 3
    survey_alt_m: float = 10.0
    cruise_speed_m_s: float = 3.0
    name: str = ""
    scenario: Scenario | None = None
    area: SearchArea | None = None
    prior_layer: PriorLayer | None = None
    #: TAK (docs/tak.md): publish this mission to the bridge's TAK links; the TAK user (uid or callsign) who is
    #: the person, if any: their position reports move the person and MARS does not draw them.
    tak_publish: bool = True
    tak_person_uid: str = ""
    tak_person_callsign: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.mission_id, str) or not self.mission_id or len(self.mission_id) > 64 or not all(
            ch.isalnum() or ch in "-_" for ch in self.mission_id
        ):
            raise SpecError("mission_id", "must be 1-64 characters of letters, digits, '-' or '_'")
        if self.area is not None and self.area.grid != self.grid:
            raise SpecError("area", "the area's grid differs from the mission's grid")
        n = int(self.walkable.sum())
        et = float(self.expected_targets)
        if not math.isfinite(et) or not 0 < et < n:
            where = "open cells of this area" if self.area is not None else "this grid"
            raise SpecError("expected_targets", f"must be in (0, {n}) for {where}, got {self.expected_targets!r}")
        object.__setattr__(self, "expected_targets", et)
        if self.pacing not in PACINGS:
            raise SpecError("pacing", f"must be one of {', '.join(PACINGS)}, got {self.pacing!r}")
        if self.condition not in CONDITIONS:
            raise SpecError("condition", f"must be one of {', '.join(CONDITIONS)}, got {self.condition!r}")
        if self.drone_planner not in PLANNERS:
            raise SpecError("drone_planner", f"must be one of {', '.join(PLANNERS)}, got {self.drone_planner!r}")
        if self.guidance not in GUIDANCES:
            raise SpecError("guidance", f"must be one of {', '.join(GUIDANCES)}, got {self.guidance!r}")
        if len(self.drone_ids) != len(self.drone_starts):
            raise SpecError("drone_starts", f"need one start per drone ({len(self.drone_ids)}), got {len(self.drone_starts)}")
        if len(self.drone_ids) > MAX_DRONES:
            raise SpecError("drone_ids", f"at most {MAX_DRONES} drones")
        if len(set(self.drone_ids)) != len(self.drone_ids) or not all(1 <= i <= 250 for i in self.drone_ids):
            raise SpecError("drone_ids", "must be distinct MAVLink system ids in 1..250")
        for name, cell in [("person_start", self.person_start), *(("drone_starts", d) for d in self.drone_starts)]:
            r, c = cell
            if not self.grid.shape[0] > r >= 0 or not self.grid.shape[1] > c >= 0:
                raise SpecError(name, f"cell ({r}, {c}) is outside the {self.grid.rows}x{self.grid.cols} grid")
            check_start(name, (r, c), self.area)
        if not 1 <= int(self.cells_per_leg) <= 1000:
            raise SpecError("cells_per_leg", f"must be in [1, 1000], got {self.cells_per_leg}")
        if not 1.0 <= float(self.survey_alt_m) <= 500.0:
            raise SpecError("survey_alt_m", f"must be in [1, 500] m, got {self.survey_alt_m}")
        if not 0.1 <= float(self.cruise_speed_m_s) <= 50.0:
            raise SpecError("cruise_speed_m_s", f"must be in [0.1, 50] m/s, got {self.cruise_speed_m_s}")
        if self.prior is not None:
            if len(self.prior) != self.grid.rows or any(len(row) != self.grid.cols for row in self.prior):
                raise SpecError("prior", f"must be {self.grid.rows} rows of {self.grid.cols} probabilities")
            if not all(0.0 < float(p) < 1.0 for row in self.prior for p in row):
                raise SpecError("prior", "every cell must be a probability strictly between 0 and 1")
        for name in ("tak_person_uid", "tak_person_callsign"):
            value = getattr(self, name)
            if not isinstance(value, str) or len(value) > 128 or any(ord(ch) < 32 for ch in value):
                raise SpecError(name, "must be a string of at most 128 printable characters")
        if self.scenario is not None and self.scenario.grid != self.grid:
            raise SpecError("scenario", "the scenario's grid differs from the mission's grid")
        if self.prior is not None and self.prior_layer is not None:
            raise SpecError("prior", "give an explicit prior grid or a prior layer, not both")

    # -- masks, each (rows, cols) bool, read-only ---------------------------------------------------------------
    @cached_property
    def _masks(self) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]]:
        if self.area is None:
            return everything_open(self.grid.shape)
        return self.area.inside, self.area.blocked

    @property
    def inside(self) -> npt.NDArray[np.bool_]:
        """``(rows, cols)``: True where the cell's centre is inside the area (all True without an area)."""
        return self._masks[0]

    @property
    def blocked(self) -> npt.NDArray[np.bool_]:
        """``(rows, cols)``: True where the cell touches a no-go zone (all False without an area)."""
        return self._masks[1]

    @cached_property
    def walkable(self) -> npt.NDArray[np.bool_]:
        """``(rows, cols)``: ``inside & ~blocked``, where drones and the person may be."""
        out = self.inside & ~self.blocked
        out.setflags(write=False)
        return out

    @cached_property
    def walls(self) -> npt.NDArray[np.bool_]:
        """``(rows, cols)``: ``~walkable``, what every planner treats as walls."""
        out = ~self.walkable
        out.setflags(write=False)
        return out

    @classmethod
    def for_scenario(cls, mission_id: str, scenario: Scenario, **kwargs: Any) -> MissionConfig:
        """A simulated mission on a scenario: its grid, sensor, starts and (known) number of targets."""
        n = len(scenario.drone_starts)
        kwargs.setdefault("expected_targets", float(scenario.n_targets))
        kwargs.setdefault("drone_ids", tuple(range(1, n + 1)))
        return cls(mission_id=mission_id, grid=scenario.grid, sensor=scenario.sensor,
                   drone_starts=scenario.drone_starts, person_start=scenario.person_start,
                   survey_alt_m=scenario.survey_alt_m, scenario=scenario, area=scenario.area, **kwargs)

    def to_dict(self) -> dict[str, Any]:
        return {
            "mission_id": self.mission_id,
            "grid": self.grid.to_dict(),
            "fp_rate": self.sensor.fp_rate,
            "fn_rate": self.sensor.fn_rate,
            "expected_targets": self.expected_targets,
            "targets_known": self.targets_known,
            "prior": [list(r) for r in self.prior] if self.prior is not None else None,
            "pacing": self.pacing,
            "condition": self.condition,
            "drone_ids": list(self.drone_ids),
            "drone_starts": [list(d) for d in self.drone_starts],
            "person_start": list(self.person_start),
            "drone_planner": self.drone_planner,
            "guidance": self.guidance,
            "cells_per_leg": self.cells_per_leg,
            "survey_alt_m": self.survey_alt_m,
            "cruise_speed_m_s": self.cruise_speed_m_s,
            "name": self.name,
            "scenario": self.scenario.to_dict() if self.scenario is not None else None,
            "area": self.area.to_dict() if self.area is not None else None,
            "prior_layer": self.prior_layer.to_dict() if self.prior_layer is not None else None,
            "tak_publish": self.tak_publish,
            "tak_person_uid": self.tak_person_uid,
            "tak_person_callsign": self.tak_person_callsign,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> MissionConfig:
        grid = GridSpec.from_dict(data["grid"])
        prior = data.get("prior")
        scenario = data.get("scenario")
        area = data.get("area")
        return cls(
            mission_id=data["mission_id"],
            grid=grid,
            sensor=SensorModel(data.get("fp_rate", 0.10), data.get("fn_rate", 0.01)),
            expected_targets=data.get("expected_targets", 4.0),
            targets_known=bool(data.get("targets_known", True)),
            prior=tuple(tuple(float(p) for p in r) for r in prior) if prior is not None else None,
            pacing=data.get("pacing", "turns"),
            condition=data.get("condition", "combined"),
            drone_ids=tuple(int(i) for i in data.get("drone_ids", (1,))),
            drone_starts=tuple((int(d[0]), int(d[1])) for d in data.get("drone_starts", ((4, 8),))),
            person_start=(int(data.get("person_start", (0, 0))[0]), int(data.get("person_start", (0, 0))[1])),
            # not the dataclass's defaults: a log written before the fields existed replays with the planner it
            # was played with
            drone_planner=data.get("drone_planner", "mars"),
            guidance=data.get("guidance", "mars"),
            cells_per_leg=int(data.get("cells_per_leg", 3)),
            survey_alt_m=float(data.get("survey_alt_m", 10.0)),
            cruise_speed_m_s=float(data.get("cruise_speed_m_s", 3.0)),
            name=str(data.get("name", "")),
            scenario=Scenario.from_dict(scenario) if scenario is not None else None,
            area=SearchArea.from_dict(area, grid) if area is not None else None,
            prior_layer=PriorLayer.parse(data["prior_layer"]) if data.get("prior_layer") is not None else None,
            tak_publish=bool(data.get("tak_publish", True)),
            tak_person_uid=str(data.get("tak_person_uid", "")),
            tak_person_callsign=str(data.get("tak_person_callsign", "")),
        )
