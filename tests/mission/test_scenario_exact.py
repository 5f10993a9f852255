"""A scenario's ground truth as a file gives it: the refusals word for word (a scenario file's author reads them),
the defaults a file may leave out, the default starts with and without an area, and a random scenario."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mission import Scenario, SensorModel, SpecError
from mission.area import AreaSpec, SearchArea
from mission.grid import GridSpec
from mission.scenario import STUDY_GRID, default_starts

G = GridSpec(rows=3, cols=4, cell_size_m=5.0, origin_lat_deg=47.0, origin_lon_deg=8.0)
_SPEC = AreaSpec.parse(
    {"type": "Polygon", "coordinates": [[[8.0, 47.0], [8.1, 47.0], [8.1, 47.1], [8.0, 47.0]]]}
)


def _area(inside: list[list[int]], blocked: list[list[int]] | None = None, grid: GridSpec = G) -> SearchArea:
    ins = np.array(inside, dtype=bool)
    blk = np.zeros(grid.shape, dtype=bool) if blocked is None else np.array(blocked, dtype=bool)
    return SearchArea(_SPEC, grid, ins, blk)


ALL = [[1, 1, 1, 1], [1, 1, 1, 1], [1, 1, 1, 1]]


def _refusal(**kw: object) -> str:
    args: dict[str, object] = {"grid": G, "targets": ((1, 1),), "drone_starts": ((2, 3),)}
    args.update(kw)
    with pytest.raises(SpecError) as err:
        Scenario(**args)  # type: ignore[arg-type]
    return str(err.value)


def test_a_scenario_is_refused_naming_its_field_and_why() -> None:
    assert _refusal(targets=((1, 1), (1, 1))) == "targets: cells must be distinct"
    assert _refusal(targets=((3, 0),)) == "targets: cell (3, 0) is outside the 3x4 grid"
    assert _refusal(targets=((0, 4),)) == "targets: cell (0, 4) is outside the 3x4 grid"
    assert _refusal(targets=((-1, 0),)) == "targets: cell (-1, 0) is outside the 3x4 grid"
    assert _refusal(targets=((1,),)) == "targets: must be a [row, col] pair, got (1,)"
    assert _refusal(targets=(("a", 1),)) == "targets: must be a [row, col] pair, got ('a', 1)"
    assert _refusal(targets=(None,)) == "targets: must be a [row, col] pair, got None"
    assert _refusal(person_start=(0, 9)) == "person_start: cell (0, 9) is outside the 3x4 grid"
    assert _refusal(drone_starts=((5, 0),)) == "drone_starts: cell (5, 0) is outside the 3x4 grid"
    assert _refusal(drone_starts=()) == "drone_starts: at least one drone start is needed"
    assert _refusal(survey_alt_m=0.5) == "survey_alt_m: must be in [1, 500] m, got 0.5"
    assert _refusal(survey_alt_m=500.5) == "survey_alt_m: must be in [1, 500] m, got 500.5"
    assert _refusal(survey_alt_m=float("nan")) == "survey_alt_m: must be in [1, 500] m, got nan"
    for seed in (-1, True, 1.5, "7"):
        assert _refusal(noise_seed=seed) == f"noise_seed: must be a non-negative integer, got {seed!r}"
    other = GridSpec(rows=3, cols=4, cell_size_m=6.0, origin_lat_deg=47.0, origin_lon_deg=8.0)
    assert _refusal(area=_area(ALL, grid=other)) == "area: the area's grid differs from the scenario's grid"


def test_the_edges_are_accepted_and_the_cells_normalised() -> None:
    s = Scenario(
        grid=G,
        targets=((2, 3), [0, 0], (np.int64(1), 2.0)),
        person_start=[2, 0],  # type: ignore[arg-type]
        drone_starts=([0, 3],),
        survey_alt_m=1,
        noise_seed=0,
    )  # type: ignore[arg-type]
    assert s.targets == ((0, 0), (1, 2), (2, 3)) and s.n_targets == 3  # sorted, as int pairs
    assert all(type(x) is int for t in s.targets for x in t)
    assert s.person_start == (2, 0) and s.drone_starts == ((0, 3),)
    assert s.survey_alt_m == 1.0 and type(s.survey_alt_m) is float and s.noise_seed == 0
    assert Scenario(grid=G, targets=(), drone_starts=((2, 3),), survey_alt_m=500.0).survey_alt_m == 500.0
    d = Scenario(grid=STUDY_GRID, targets=((0, 1),))
    assert (d.sensor, d.person_start, d.drone_starts, d.survey_alt_m, d.area, d.noise_seed) == (
        SensorModel(),
        (0, 0),
        ((4, 8),),
        10.0,
        None,
        None,
    )


def test_starts_and_targets_must_lie_on_open_cells_of_the_area() -> None:
    inside = [[1, 1, 1, 0], [1, 1, 1, 1], [1, 1, 1, 1]]
    blocked = [[0, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 0]]
    area = _area(inside, blocked)
    assert (
        _refusal(area=area, targets=((1, 1),))
        == "targets: cell (1, 1) is outside the area or in a no-go zone"
    )
    assert (
        _refusal(area=area, targets=((0, 3),))
        == "targets: cell (0, 3) is outside the area or in a no-go zone"
    )
    assert (
        _refusal(area=area, targets=(), person_start=(1, 1)) == "person_start: cell (1, 1) is in a no-go zone"
    )
    assert _refusal(area=area, targets=(), drone_starts=((0, 3),)) == (
        "drone_starts: cell (0, 3) is outside the search area"
    )
    # (0, 0) walled in: its neighbours (0, 1) and (1, 0) are no-go
    walled = _area(ALL, [[0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 0]])
    assert _refusal(area=walled, targets=(), person_start=(0, 0)) == (
        "person_start: cell (0, 0) has no open neighbour: it is walled in by no-go or outside cells"
    )
    # a corner with one open neighbour is fine, in each direction
    for inside_, start in (
        ([[1, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]], (0, 0)),
        ([[1, 0, 0, 0], [1, 0, 0, 0], [0, 0, 0, 0]], (0, 0)),
        ([[0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 1, 1]], (2, 3)),
        ([[0, 0, 0, 0], [0, 0, 0, 1], [0, 0, 0, 1]], (2, 3)),
    ):
        s = Scenario(grid=G, targets=(), person_start=start, drone_starts=(start,), area=_area(inside_))
        assert s.person_start == start
    alone = _area(
        [[0, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 0]]
    )  # the only open cell: nowhere to go, but allowed
    assert Scenario(grid=G, targets=(), person_start=(1, 1), drone_starts=((1, 1),), area=alone).area is alone


def test_default_starts_are_the_corners_or_the_open_cells_nearest_them() -> None:
    assert default_starts(G, 5) == ((0, 0), ((2, 3), (0, 3), (2, 0), (0, 0), (2, 3)))
    area = _area([[0, 0, 1, 1], [1, 1, 1, 1], [1, 1, 1, 0]])
    # (0, 0) is outside: nearest open (Manhattan, ties by row then column) is (1, 0); (2, 3) -> (1, 3)
    assert default_starts(G, 3, area) == ((1, 0), ((1, 3), (0, 3), (2, 0)))


def test_a_random_scenario_places_distinct_targets_on_open_cells() -> None:
    s = Scenario.random(G, 11, rng=3)
    assert s.n_targets == 11 and len(set(s.targets)) == 11
    assert s.person_start == (0, 0) and s.drone_starts == ((2, 3),) and s.sensor == SensorModel()
    assert Scenario.random(G, 11, rng=3) == s and Scenario.random(G, 5, rng=4) != Scenario.random(G, 5, rng=5)
    area = _area([[0, 0, 1, 1], [1, 1, 1, 1], [1, 1, 1, 0]])
    t = Scenario.random(G, 8, rng=1, area=area, n_drones=2, survey_alt_m=20.0, sensor=SensorModel(0.2, 0.1))
    assert all(area.walkable[c] for c in t.targets) and t.n_targets == 8
    assert (t.person_start, t.drone_starts, t.survey_alt_m, t.sensor) == (
        (1, 0),
        ((1, 3), (0, 3)),
        20.0,
        SensorModel(0.2, 0.1),
    )
    for n, cells in ((0, 12), (12, 12), (9, 9)):
        with pytest.raises(SpecError) as err:
            Scenario.random(G, n, rng=1, area=area if cells == 9 else None)
        assert str(err.value) == f"n_targets: must be in [1, {cells - 1}], got {n}"


def test_a_scenario_file_round_trips_and_may_leave_out_its_defaults(tmp_path: Path) -> None:
    s = Scenario(
        grid=G,
        targets=((1, 2),),
        sensor=SensorModel(0.2, 0.05),
        person_start=(2, 0),
        drone_starts=((0, 3), (2, 3)),
        survey_alt_m=15.0,
        noise_seed=4,
    )
    assert s.to_dict() == {
        "grid": G.to_dict(),
        "targets": [[1, 2]],
        "fp_rate": 0.2,
        "fn_rate": 0.05,
        "person_start": [2, 0],
        "drone_starts": [[0, 3], [2, 3]],
        "survey_alt_m": 15.0,
        "noise_seed": 4,
    }
    s.save(tmp_path / "s.json")
    assert (tmp_path / "s.json").read_text(encoding="utf-8").endswith("}\n")
    assert Scenario.load(tmp_path / "s.json") == s
    bare = Scenario.from_dict({"grid": G.to_dict()})
    assert (
        bare.targets,
        bare.sensor,
        bare.person_start,
        bare.drone_starts,
        bare.survey_alt_m,
        bare.noise_seed,
    ) == ((), SensorModel(0.10, 0.01), (0, 0), ((2, 3),), 10.0, None)
    assert Scenario.from_dict({**s.to_dict(), "area": None}) == s


def test_a_scenario_file_that_cannot_be_read_says_why(tmp_path: Path) -> None:
    no_grid = (
        "grid: is required (an object with rows, cols, cell_size_m, origin_lat_deg, origin_lon_deg), or an 'area' "
        "to lay one over"
    )
    for data, message in [
        (["grid"], "scenario: must be a JSON object"),
        ({}, no_grid),
        ({"grid": [3, 4]}, no_grid),
    ]:
        with pytest.raises(SpecError) as err:
            Scenario.from_dict(data)  # type: ignore[arg-type]
        assert str(err.value) == message
    with pytest.raises(SpecError) as err:
        Scenario.load(tmp_path / "missing.json")
    assert str(err.value) == f"scenario: file not found: {tmp_path / 'missing.json'}"
    (tmp_path / "bad.json").write_text('{"grid":\n  nope}', encoding="utf-8")
    with pytest.raises(SpecError) as err:
        Scenario.load(tmp_path / "bad.json")
    assert str(err.value) == f"scenario: {tmp_path / 'bad.json'} is not valid JSON: line 2: Expecting value"
    with pytest.raises(SpecError) as err:
        Scenario.from_dict({"area": json.loads(json.dumps({"area": _SPEC.to_dict()})), "cell_size_m": "big"})
    assert str(err.value) == "cell_size_m: must be a number, got 'big'"


def test_a_scenario_file_with_an_area_lays_a_ten_metre_grid_at_altitude_zero_unless_told() -> None:
    # a 40 m x 20 m rectangle north-east of (47, 8): 4 x 2 cells of 10 m
    dlat, dlon = 20.0 / 111_200.0, 40.0 / 75_850.0
    ring = [[8.0, 47.0], [8.0 + dlon, 47.0], [8.0 + dlon, 47.0 + dlat], [8.0, 47.0 + dlat], [8.0, 47.0]]
    area = {"area": {"type": "Polygon", "coordinates": [ring]}, "heading_deg": 0.0}
    s = Scenario.from_dict({"area": area})
    assert (s.grid.cell_size_m, s.grid.origin_alt_m) == (10.0, 0.0) and s.area is not None
    # the default starts are the open cells nearest the corners
    assert (s.person_start, s.drone_starts) == default_starts(s.grid, 1, s.area)
    assert s.area.walkable[s.drone_starts[0]] and not s.area.walkable[s.grid.rows - 1, s.grid.cols - 1]
    told = Scenario.from_dict({"area": area, "cell_size_m": 5, "origin_alt_m": 300})
    assert (told.grid.cell_size_m, told.grid.origin_alt_m) == (5.0, 300.0)
    assert told.grid.rows * told.grid.cols > s.grid.rows * s.grid.cols


def test_the_open_cells_decide_the_default_starts_and_a_lone_open_cell_is_its_own_nearest() -> None:
    assert default_starts(G, 1, _area(ALL)) == ((0, 0), ((2, 3),))
    lone = _area([[0, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 0]])
    assert default_starts(G, 2, lone) == ((1, 2), ((1, 2), (1, 2)))


def test_a_start_apart_from_the_only_other_open_cell_is_walled_in() -> None:
    two = _area([[1, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1]])
    assert _refusal(area=two, targets=(), person_start=(0, 0), drone_starts=((2, 3),)) == (
        "person_start: cell (0, 0) has no open neighbour: it is walled in by no-go or outside cells"
    )


def test_a_random_scenario_of_one_target_flies_at_ten_metres_by_default() -> None:
    s = Scenario.random(G, 1, rng=2)
    assert s.n_targets == 1 and s.survey_alt_m == 10.0


def test_a_scenario_file_is_indented_json_and_a_bad_altitude_is_named(tmp_path: Path) -> None:
    s = Scenario(grid=G, targets=((1, 2),), drone_starts=((2, 3),))
    s.save(tmp_path / "s.json")
    assert (tmp_path / "s.json").read_text(encoding="utf-8") == json.dumps(s.to_dict(), indent=2) + "\n"
    with pytest.raises(SpecError) as err:
        Scenario.from_dict({"area": _SPEC.to_dict(), "origin_alt_m": "high"})
    assert str(err.value) == "origin_alt_m: must be a number, got 'high'"
