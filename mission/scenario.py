"""A simulated search area's ground truth: where the targets really are, and where the team starts.

Only :class:`mission.environment.Environment` reads the truth (the turn, the action rules and the simulated
vehicles ask it); it leaves the process only through an explicit export (``Scenario.save``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy import ndimage

from mission.area import AreaSpec, SearchArea
from mission.errors import SpecError
from mission.grid import GridSpec
from mission.sensor import SensorModel

Cell = tuple[int, int]

#: The study's grid (paper 5.3): 9 columns x 5 rows of 4 m boxes, placed at a neutral default origin.
STUDY_GRID = GridSpec(rows=5, cols=9, cell_size_m=4.0, origin_lat_deg=47.397742, origin_lon_deg=8.545594,
                      origin_alt_m=488.0)


def _cell(name: str, value: Any, grid: GridSpec) -> Cell:
    try:
        r, c = (int(v) for v in value)
    except (TypeError, ValueError):
        raise SpecError(name, f"must be a [row, col] pair, got {value!r}") from None
    if not (0 <= r < grid.rows and 0 <= c < grid.cols):
        raise SpecError(name, f"cell ({r}, {c}) is outside the {grid.rows}x{grid.cols} grid")
    return (r, c)


def _float(name: str, value: Any) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise SpecError(name, f"must be a number, got {value!r}") from None


def check_start(name: str, cell: Cell, area: SearchArea | None) -> None:
    """Refuse a start cell outside the area, in a no-go zone, or walled in (no open neighbour to move to)."""
    if area is None:
        return
    r, c = cell
    if area.blocked[r, c]:
        raise SpecError(name, f"cell ({r}, {c}) is in a no-go zone")
    if not area.inside[r, c]:
        raise SpecError(name, f"cell ({r}, {c}) is outside the search area")
    open_ = area.walkable
    rows, cols = open_.shape
    if not any(0 <= r + dr < rows and 0 <= c + dc < cols and open_[r + dr, c + dc]
               for dr, dc in ((-1, 0), (1, 0), (0, 1), (0, -1))) and open_.sum() > 1:
        raise SpecError(name, f"cell ({r}, {c}) has no open neighbour: it is walled in by no-go or outside cells")


def reachable_from(open_: np.ndarray, start: Cell) -> np.ndarray:
    """``(rows, cols)`` bool: the cells of ``open_`` a person at ``start`` can walk to by N/S/E/W moves, and
    ``start`` itself."""
    walk = np.asarray(open_, dtype=np.bool_).copy()
    walk[start] = True
    labels, _ = ndimage.label(walk)
    return np.asarray(labels == labels[start])


def _nearest_open(open_: np.ndarray, target: Cell) -> Cell:
    """The open cell nearest ``target`` (Manhattan; ties by row, then column), or ``target`` without one."""
    rr, cc = np.nonzero(open_)
    if rr.size == 0:
        return target
    k = int(np.argmin(np.abs(rr - target[0]) + np.abs(cc - target[1])))
    return (int(rr[k]), int(cc[k]))


def default_starts(grid: GridSpec, n_drones: int,
                   area: SearchArea | None = None) -> tuple[Cell, tuple[Cell, ...]]:
    """The person in the north-west corner, drones from the opposite corner on (then the other corners); with
    an area, the open cells nearest those corners."""
    last_r, last_c = grid.rows - 1, grid.cols - 1
    corners = [(last_r, last_c), (0, last_c), (last_r, 0), (0, 0)]
    drones = tuple(corners[i % len(corners)] for i in range(n_drones))
    if area is None:
        return (0, 0), drones
    open_ = np.asarray(area.walkable)
    return _nearest_open(open_, (0, 0)), tuple(_nearest_open(open_, d) for d in drones)


@dataclass(frozen=True, slots=True)
class Scenario:
    """Ground truth of one simulated search.

    ``targets`` are distinct ``(row, col)`` cells; ``person_start`` and ``drone_starts`` (one per drone, system
    ids 1..N in order) are cells; ``survey_alt_m`` is the height above home the drones read cells from.
    ``area`` (optional) masks the grid: targets and starts lie on its open cells. ``noise_seed`` seeds the
    sensor noise of a simulated mission (``None``: derived from the mission id).
    """

    grid: GridSpec
    targets: tuple[Cell, ...]
    sensor: SensorModel = field(default_factory=SensorModel)
    person_start: Cell = (0, 0)
    drone_starts: tuple[Cell, ...] = ((4, 8),)
    survey_alt_m: float = 10.0
    area: SearchArea | None = None
    noise_seed: int | None = None

    def __post_init__(self) -> None:
        if self.area is not None and self.area.grid != self.grid:
            raise SpecError("area", "the area's grid differs from the scenario's grid")
        targets = tuple(_cell("targets", t, self.grid) for t in self.targets)
        if len(set(targets)) != len(targets):
            raise SpecError("targets", "cells must be distinct")
        if self.area is not None:
            for r, c in targets:
                if not self.area.walkable[r, c]:
                    raise SpecError("targets", f"cell ({r}, {c}) is outside the area or in a no-go zone")
        object.__setattr__(self, "targets", tuple(sorted(targets)))
        object.__setattr__(self, "person_start", _cell("person_start", self.person_start, self.grid))
        check_start("person_start", self.person_start, self.area)
        starts = tuple(_cell("drone_starts", d, self.grid) for d in self.drone_starts)
        for d in starts:
            check_start("drone_starts", d, self.area)
        if not starts:
            raise SpecError("drone_starts", "at least one drone start is needed")
        object.__setattr__(self, "drone_starts", starts)
        alt = float(self.survey_alt_m)
        if not np.isfinite(alt) or not 1.0 <= alt <= 500.0:
            raise SpecError("survey_alt_m", f"must be in [1, 500] m, got {self.survey_alt_m!r}")
        object.__setattr__(self, "survey_alt_m", alt)
        if self.noise_seed is not None and (isinstance(self.noise_seed, bool) or not isinstance(self.noise_seed, int)
                                            or self.noise_seed < 0):
            raise SpecError("noise_seed", f"must be a non-negative integer, got {self.noise_seed!r}")

    def check_reachable(self) -> None:
        """Refuse a target the person cannot walk to from its start (an area cut in two by no-go zones): such a
        round never ends. Checked where a new scenario comes in (a scenario file, ``mars eval --maps``), not on
        every construction, so a stored mission's log always replays."""
        if self.area is None or not self.targets:
            return
        reach = reachable_from(self.area.walkable, self.person_start)
        pr, pc = self.person_start
        for r, c in self.targets:
            if not reach[r, c]:
                raise SpecError("targets", f"cell ({r}, {c}) cannot be reached from the person's start ({pr}, {pc}): "
                                           "no-go zones or the area's edge cut it off")

    @property
    def n_targets(self) -> int:
        """How many targets are hidden (what a mission may know: its expected number)."""
        return len(self.targets)

    @classmethod
    def random(cls, grid: GridSpec, n_targets: int, rng: np.random.Generator | int | None = None, *,
               sensor: SensorModel | None = None, n_drones: int = 1, survey_alt_m: float = 10.0,
               area: SearchArea | None = None) -> Scenario:
        """Targets placed uniformly at random (without replacement) on the open cells the person can walk to from
        its start; default corner starts."""
        gen = np.random.default_rng(rng)
        person, drones = default_starts(grid, n_drones, area)
        cells = np.arange(grid.n_cells) if area is None else np.flatnonzero(
            (area.walkable & reachable_from(area.walkable, person)).ravel())
        if not 0 < n_targets < cells.size:
            raise SpecError("n_targets", f"must be in [1, {cells.size - 1}], got {n_targets}")
        flat = cells[gen.choice(cells.size, size=n_targets, replace=False)] if area is not None else \
            gen.choice(grid.n_cells, size=n_targets, replace=False)
        targets = tuple((int(i) // grid.cols, int(i) % grid.cols) for i in flat)
        return cls(grid=grid, targets=targets, sensor=sensor or SensorModel(), person_start=person,
                   drone_starts=drones, survey_alt_m=survey_alt_m, area=area)

    # -- files -----------------------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return {
            "grid": self.grid.to_dict(),
            "targets": [list(t) for t in self.targets],
            "fp_rate": self.sensor.fp_rate,
            "fn_rate": self.sensor.fn_rate,
            "person_start": list(self.person_start),
            "drone_starts": [list(d) for d in self.drone_starts],
            "survey_alt_m": self.survey_alt_m,
            **({"area": self.area.to_dict()} if self.area is not None else {}),
            "noise_seed": self.noise_seed,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Scenario:
        if not isinstance(data, dict):
            raise SpecError("scenario", "must be a JSON object")
        area: SearchArea | None
        if "grid" not in data and isinstance(data.get("area"), dict):  # a grid laid over the area
            cell_m = _float("cell_size_m", data.get("cell_size_m", 10.0))
            laid = SearchArea.laid(AreaSpec.from_dict(data["area"]), cell_m,
                                   origin_alt_m=_float("origin_alt_m", data.get("origin_alt_m", 0.0)))
            grid, area = laid.grid, laid
        else:
            if "grid" not in data or not isinstance(data["grid"], dict):
                raise SpecError("grid", "is required (an object with rows, cols, cell_size_m, origin_lat_deg, "
                                        "origin_lon_deg), or an 'area' to lay one over")
            grid = GridSpec.from_dict(data["grid"])
            area = SearchArea.from_dict(data["area"], grid) if data.get("area") is not None else None
        person, drones = default_starts(grid, 1, area)
        return cls(
            grid=grid,
            targets=tuple(tuple(t) for t in data.get("targets", ())),
            sensor=SensorModel(float(data.get("fp_rate", 0.10)), float(data.get("fn_rate", 0.01))),
            person_start=tuple(data.get("person_start", person)),
            drone_starts=tuple(tuple(d) for d in data.get("drone_starts", drones)),
            survey_alt_m=float(data.get("survey_alt_m", 10.0)),
            area=area,
            noise_seed=data.get("noise_seed"),
        )

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=2) + "\n", encoding="utf-8")

    @classmethod
    def load(cls, path: str | Path) -> Scenario:
        try:
            data = json.loads(Path(path).read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise SpecError("scenario", f"file not found: {path}") from None
        except json.JSONDecodeError as exc:
            raise SpecError("scenario", f"{path} is not valid JSON: line {exc.lineno}: {exc.msg}") from None
        scenario = cls.from_dict(data)
        scenario.check_reachable()
        return scenario
