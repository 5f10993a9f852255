"""A mission's configuration as the operator meets it: every refusal word for word (the API hands them on as they
are) with the edges accepted, the defaults of a new mission and of an old log, the masks without and with an
area, and the exact dictionary stored in the mission's first event."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest

from mission import STUDY_GRID, MissionConfig, Scenario, SensorModel
from mission.area import AreaSpec, SearchArea
from mission.errors import SpecError
from mission.grid import GridSpec
from mission.prior import PriorLayer

OTHER_GRID = GridSpec(rows=5, cols=9, cell_size_m=5.0, origin_lat_deg=47.397742, origin_lon_deg=8.545594)


def _area(grid: GridSpec = STUDY_GRID) -> SearchArea:
    """An area on ``grid`` with its masks given: (0, 8) outside it, (2, 4) and (2, 5) in a no-go zone."""
    spec = AreaSpec.parse({"type": "Polygon", "coordinates": [[[8.0, 47.0], [8.1, 47.0], [8.1, 47.1], [8.0, 47.0]]]})
    inside, blocked = np.ones(grid.shape, bool), np.zeros(grid.shape, bool)
    inside[0, 8] = False
    blocked[2, 4] = blocked[2, 5] = True
    return SearchArea(spec, grid, inside, blocked)


def _with(field: str, value: Any) -> MissionConfig:
    """A mission with one field given."""
    kw: dict[str, Any] = {field: value}
    return MissionConfig("m", STUDY_GRID, **kw)


def refused(field: str, words: str, **kw: Any) -> None:
    kw.setdefault("grid", STUDY_GRID)
    kw.setdefault("mission_id", "m")
    with pytest.raises(SpecError) as err:
        MissionConfig(**kw)
    assert str(err.value) == f"{field}: {words}" and err.value.field == field


def test_a_new_missions_defaults() -> None:
    cfg = MissionConfig("m", STUDY_GRID)
    assert cfg.sensor == SensorModel(0.10, 0.01)
    assert (cfg.expected_targets, cfg.targets_known, cfg.prior, cfg.pacing, cfg.condition) == (4.0, True, None,
                                                                                               "turns", "combined")
    assert (cfg.drone_ids, cfg.drone_starts, cfg.person_start) == ((1,), ((4, 8),), (0, 0))
    assert (cfg.drone_planner, cfg.guidance, cfg.cells_per_leg, cfg.survey_alt_m, cfg.cruise_speed_m_s) == (
        "lookahead", "hindsight", 3, 10.0, 3.0)
    assert (cfg.name, cfg.scenario, cfg.area, cfg.prior_layer) == ("", None, None, None)
    assert (cfg.tak_publish, cfg.tak_person_uid, cfg.tak_person_callsign) == (True, "", "")


@pytest.mark.parametrize("mission_id", ["", "x" * 65, "a b", "a/b", "a.b", 7, None])
def test_a_mission_id_not_of_letters_digits_dash_or_underscore_is_refused(mission_id: object) -> None:
    refused("mission_id", "must be 1-64 characters of letters, digits, '-' or '_'", mission_id=mission_id)


@pytest.mark.parametrize("mission_id", ["x" * 64, "a", "Search-2_b9"])
def test_mission_ids_at_the_edges_are_accepted(mission_id: str) -> None:
    assert MissionConfig(mission_id, STUDY_GRID).mission_id == mission_id


@pytest.mark.parametrize(("value", "shown"), [(0, "0"), (-1.0, "-1.0"), (45, "45"), (45.0, "45.0"),
                                              (math.nan, "nan"), (math.inf, "inf")])
def test_expected_targets_outside_the_open_cells_are_refused(value: float, shown: str) -> None:
    refused("expected_targets", f"must be in (0, 45) for this grid, got {shown}", expected_targets=value)


def test_expected_targets_are_counted_against_the_areas_open_cells() -> None:
    area = _area()  # 45 cells, one outside, two blocked: 42 open
    refused("expected_targets", "must be in (0, 42) for open cells of this area, got 42", area=area,
            expected_targets=42)
    cfg = MissionConfig("m", STUDY_GRID, area=area, expected_targets=41.99)
    assert cfg.expected_targets == 41.99


def test_expected_targets_at_the_edges_are_accepted_and_stored_as_a_float() -> None:
    for value in (0.001, 44.999):
        assert MissionConfig("m", STUDY_GRID, expected_targets=value).expected_targets == value
    cfg = MissionConfig("m", STUDY_GRID, expected_targets=2)
    assert cfg.expected_targets == 2.0 and type(cfg.expected_targets) is float


@pytest.mark.parametrize(("field", "value", "words"), [
    ("pacing", "paced", "must be one of turns, live, got 'paced'"),
    ("condition", "map", "must be one of arrow, heatmap, combined, got 'map'"),
    ("drone_planner", "hindsight",
     "must be one of mars, mars-paper, lookahead, lawnmower, greedy, random, none, got 'hindsight'"),
    ("guidance", "lookahead", "must be one of mars, mars-paper, hindsight, got 'lookahead'"),
])
def test_an_unknown_choice_is_refused_naming_the_choices(field: str, value: str, words: str) -> None:
    refused(field, words, **{field: value})


@pytest.mark.parametrize(("field", "values"), [
    ("pacing", ("turns", "live")), ("condition", ("arrow", "heatmap", "combined")),
    ("drone_planner", ("mars", "mars-paper", "lookahead", "lawnmower", "greedy", "random", "none")),
    ("guidance", ("mars", "mars-paper", "hindsight")),
])
def test_every_listed_choice_is_accepted(field: str, values: tuple[str, ...]) -> None:
    for value in values:
        assert getattr(_with(field, value), field) == value


def test_the_drones_need_one_start_each_at_most_64_distinct_system_ids() -> None:
    refused("drone_starts", "need one start per drone (2), got 1", drone_ids=(1, 2), drone_starts=((0, 0),))
    refused("drone_starts", "need one start per drone (1), got 2", drone_ids=(1,), drone_starts=((0, 0), (0, 1)))
    refused("drone_ids", "at most 64 drones", drone_ids=tuple(range(1, 66)), drone_starts=((0, 0),) * 65)
    assert len(MissionConfig("m", STUDY_GRID, drone_ids=tuple(range(1, 65)), drone_starts=((0, 0),) * 64
                             ).drone_ids) == 64
    for ids in ((1, 1), (0,), (251,), (3, 3, 4)):
        refused("drone_ids", "must be distinct MAVLink system ids in 1..250", drone_ids=ids,
                drone_starts=((0, 0),) * len(ids))
    assert MissionConfig("m", STUDY_GRID, drone_ids=(1, 250), drone_starts=((0, 0), (4, 8))).drone_ids == (1, 250)


@pytest.mark.parametrize(("field", "cell"), [
    ("person_start", (5, 0)), ("person_start", (0, 9)), ("person_start", (-1, 0)), ("person_start", (0, -1)),
    ("drone_starts", (5, 8)), ("drone_starts", (4, 9)), ("drone_starts", (-1, 8)),
])
def test_a_start_outside_the_grid_is_refused(field: str, cell: tuple[int, int]) -> None:
    kw: dict[str, Any] = {"person_start": cell} if field == "person_start" else {"drone_starts": ((0, 0), cell),
                                                                                  "drone_ids": (1, 2)}
    refused(field, f"cell ({cell[0]}, {cell[1]}) is outside the 5x9 grid", **kw)


def test_starts_at_the_grids_corners_are_accepted() -> None:
    cfg = MissionConfig("m", STUDY_GRID, person_start=(4, 8), drone_ids=(1, 2), drone_starts=((0, 0), (4, 8)))
    assert cfg.person_start == (4, 8) and cfg.drone_starts == ((0, 0), (4, 8))


def test_a_start_in_a_no_go_zone_or_outside_the_area_is_refused_by_its_name() -> None:
    area = _area()
    refused("person_start", "cell (2, 4) is in a no-go zone", area=area, person_start=(2, 4))
    refused("person_start", "cell (0, 8) is outside the search area", area=area, person_start=(0, 8))
    refused("drone_starts", "cell (2, 5) is in a no-go zone", area=area, drone_starts=((2, 5),))
    refused("drone_starts", "cell (0, 8) is outside the search area", area=area, drone_ids=(1, 2),
            drone_starts=((0, 0), (0, 8)))
    refused("area", "the area's grid differs from the mission's grid", area=_area(OTHER_GRID))


@pytest.mark.parametrize(("field", "bad", "words", "good"), [
    ("cells_per_leg", 0, "must be in [1, 1000], got 0", (1, 1000)),
    ("cells_per_leg", 1001, "must be in [1, 1000], got 1001", (1, 1000)),
    ("survey_alt_m", 0.99, "must be in [1, 500] m, got 0.99", (1.0, 500.0)),
    ("survey_alt_m", 500.01, "must be in [1, 500] m, got 500.01", (1.0, 500.0)),
    ("cruise_speed_m_s", 0.09, "must be in [0.1, 50] m/s, got 0.09", (0.1, 50.0)),
    ("cruise_speed_m_s", 50.01, "must be in [0.1, 50] m/s, got 50.01", (0.1, 50.0)),
])
def test_a_leg_length_altitude_or_speed_out_of_range_is_refused_and_the_edges_accepted(
        field: str, bad: float, words: str, good: tuple[float, float]) -> None:
    refused(field, words, **{field: bad})
    for value in good:
        assert getattr(_with(field, value), field) == value


def test_an_explicit_prior_must_fit_the_grid_with_probabilities_strictly_inside_0_and_1() -> None:
    row = (0.5,) * 9
    refused("prior", "must be 5 rows of 9 probabilities", prior=(row,) * 4)
    refused("prior", "must be 5 rows of 9 probabilities", prior=(row,) * 6)
    refused("prior", "must be 5 rows of 9 probabilities", prior=(row,) * 4 + ((0.5,) * 8,))
    refused("prior", "must be 5 rows of 9 probabilities", prior=(row,) * 4 + ((0.5,) * 10,))
    for p in (0.0, 1.0, -0.1, 1.5):
        refused("prior", "every cell must be a probability strictly between 0 and 1",
                prior=(row,) * 4 + ((0.5,) * 8 + (p,),))
    edge = (row,) * 4 + ((1e-9,) + (0.5,) * 7 + (1 - 1e-9,),)
    assert MissionConfig("m", STUDY_GRID, prior=edge).prior == edge
    refused("prior", "give an explicit prior grid or a prior layer, not both", prior=(row,) * 5,
            prior_layer=PriorLayer())


@pytest.mark.parametrize("field", ["tak_person_uid", "tak_person_callsign"])
@pytest.mark.parametrize("value", ["x" * 129, "a\x1fb", "tab\there", "\n", 5, None])
def test_a_tak_person_that_is_no_short_printable_string_is_refused(field: str, value: object) -> None:
    refused(field, "must be a string of at most 128 printable characters", **{field: value})


@pytest.mark.parametrize("field", ["tak_person_uid", "tak_person_callsign"])
def test_a_tak_person_of_128_printable_characters_is_accepted(field: str) -> None:
    for value in ("x" * 128, " ", "ANDROID-3f2a", "Héloïse"):
        assert getattr(_with(field, value), field) == value


def test_a_scenario_on_another_grid_is_refused() -> None:
    scenario = Scenario(grid=OTHER_GRID, targets=((0, 1),))
    refused("scenario", "the scenario's grid differs from the mission's grid", scenario=scenario)


def test_without_an_area_every_cell_is_open_and_the_masks_are_read_only() -> None:
    cfg = MissionConfig("m", STUDY_GRID)
    for mask, value in ((cfg.inside, True), (cfg.blocked, False), (cfg.walkable, True), (cfg.walls, False)):
        assert mask.shape == (5, 9) and mask.dtype == np.bool_ and bool(mask.all() if value else not mask.any())
        assert not mask.flags.writeable


def test_with_an_area_the_masks_are_the_areas() -> None:
    area = _area()
    cfg = MissionConfig("m", STUDY_GRID, area=area)
    assert np.array_equal(cfg.inside, area.inside) and np.array_equal(cfg.blocked, area.blocked)
    expected = np.ones((5, 9), bool)
    expected[0, 8] = expected[2, 4] = expected[2, 5] = False
    assert np.array_equal(cfg.walkable, expected) and np.array_equal(cfg.walls, ~expected)
    assert not cfg.walkable.flags.writeable and not cfg.walls.flags.writeable
    assert cfg.walls.sum() == 3 and cfg.walkable.sum() == 42


def test_a_scenario_gives_the_mission_its_grid_sensor_starts_altitude_area_and_known_count() -> None:
    area = _area()
    scenario = Scenario(grid=STUDY_GRID, targets=((0, 1), (3, 3), (4, 4)), sensor=SensorModel(0.2, 0.05),
                        person_start=(1, 1), drone_starts=((4, 8), (0, 0)), survey_alt_m=25.0, area=area)
    cfg = MissionConfig.for_scenario("sim-1", scenario, pacing="live")
    assert (cfg.mission_id, cfg.grid, cfg.sensor, cfg.person_start, cfg.drone_starts) == (
        "sim-1", STUDY_GRID, SensorModel(0.2, 0.05), (1, 1), ((4, 8), (0, 0)))
    assert (cfg.survey_alt_m, cfg.scenario, cfg.area, cfg.pacing) == (25.0, scenario, area, "live")
    assert cfg.expected_targets == 3.0 and type(cfg.expected_targets) is float and cfg.drone_ids == (1, 2)
    told = MissionConfig.for_scenario("sim-2", scenario, expected_targets=2.5, drone_ids=(7, 9))
    assert told.expected_targets == 2.5 and told.drone_ids == (7, 9)


def test_the_stored_dictionary_holds_every_field() -> None:
    cfg = MissionConfig("m-1", STUDY_GRID, sensor=SensorModel(0.2, 0.05), expected_targets=3.0,
                        targets_known=False, prior=((0.25,) * 9,) * 5, pacing="live", condition="arrow",
                        drone_ids=(3, 5), drone_starts=((1, 2), (3, 4)), person_start=(2, 2),
                        drone_planner="greedy", guidance="mars-paper", cells_per_leg=7, survey_alt_m=30.0,
                        cruise_speed_m_s=4.5, name="north field", tak_publish=False, tak_person_uid="uid-1",
                        tak_person_callsign="BRAVO")
    assert cfg.to_dict() == {
        "mission_id": "m-1", "grid": STUDY_GRID.to_dict(), "fp_rate": 0.2, "fn_rate": 0.05,
        "expected_targets": 3.0, "targets_known": False, "prior": [[0.25] * 9] * 5, "pacing": "live",
        "condition": "arrow", "drone_ids": [3, 5], "drone_starts": [[1, 2], [3, 4]], "person_start": [2, 2],
        "drone_planner": "greedy", "guidance": "mars-paper", "cells_per_leg": 7, "survey_alt_m": 30.0,
        "cruise_speed_m_s": 4.5, "name": "north field", "scenario": None, "area": None, "prior_layer": None,
        "tak_publish": False, "tak_person_uid": "uid-1", "tak_person_callsign": "BRAVO"}
    again = MissionConfig.from_dict(cfg.to_dict())
    assert again == cfg and again.to_dict() == cfg.to_dict()


def test_the_scenario_area_and_prior_layer_are_stored_and_read_back() -> None:
    area = _area()
    scenario = Scenario(grid=STUDY_GRID, targets=((0, 1),), area=area)
    layer = PriorLayer.parse({"kind": "lkp", "lat_deg": 47.3978, "lon_deg": 8.5457, "rings_m": [10, 20, 40],
                              "percentiles": [25, 50, 75]})
    cfg = MissionConfig.for_scenario("m", scenario, prior_layer=layer)
    data = cfg.to_dict()
    assert data["scenario"] == scenario.to_dict() and data["area"] == area.to_dict()
    assert data["prior_layer"] == layer.to_dict() and data["prior"] is None
    again = MissionConfig.from_dict(data)
    assert again.to_dict() == data and again.prior_layer == layer and again.scenario is not None
    assert again.area is not None and np.array_equal(again.area.inside, area.inside)
    assert np.array_equal(again.area.blocked, area.blocked)


def test_an_old_log_without_the_newer_fields_reads_back_with_what_it_was_played_with() -> None:
    cfg = MissionConfig.from_dict({"mission_id": "old", "grid": STUDY_GRID.to_dict()})
    assert cfg.sensor == SensorModel(0.10, 0.01)
    assert (cfg.expected_targets, cfg.targets_known, cfg.prior, cfg.pacing, cfg.condition) == (4.0, True, None,
                                                                                               "turns", "combined")
    assert (cfg.drone_ids, cfg.drone_starts, cfg.person_start) == ((1,), ((4, 8),), (0, 0))
    assert (cfg.drone_planner, cfg.guidance) == ("mars", "mars")  # not today's defaults
    assert (cfg.cells_per_leg, cfg.survey_alt_m, cfg.cruise_speed_m_s, cfg.name) == (3, 10.0, 3.0, "")
    assert (cfg.scenario, cfg.area, cfg.prior_layer) == (None, None, None)
    assert (cfg.tak_publish, cfg.tak_person_uid, cfg.tak_person_callsign) == (True, "", "")
    assert MissionConfig.from_dict({"mission_id": "old", "grid": STUDY_GRID.to_dict(), "prior_layer": None}
                                   ).prior_layer is None


def test_a_stored_dictionary_is_read_with_its_values_converted() -> None:
    quarter = np.float32(0.25)  # exact in float32: read back as the Python float 0.25
    data = {"mission_id": "m", "grid": STUDY_GRID.to_dict(), "fp_rate": 0.2, "fn_rate": 0.05,
            "expected_targets": 2, "targets_known": 0, "prior": [[quarter] * 9] + [[0.5] * 9] * 4,
            "drone_ids": ["3", 4.0], "drone_starts": [["1", "2"], [3.0, 4]], "person_start": ["2", 3.0],
            "cells_per_leg": "4", "survey_alt_m": "12", "cruise_speed_m_s": 2, "name": 17, "tak_publish": 0,
            "tak_person_uid": 5, "tak_person_callsign": 6}
    cfg = MissionConfig.from_dict(data)
    assert cfg.sensor == SensorModel(0.2, 0.05) and cfg.expected_targets == 2.0 and cfg.targets_known is False
    assert cfg.prior == ((0.25,) * 9,) + ((0.5,) * 9,) * 4
    assert cfg.drone_ids == (3, 4) and cfg.drone_starts == ((1, 2), (3, 4)) and cfg.person_start == (2, 3)
    assert cfg.cells_per_leg == 4 and cfg.survey_alt_m == 12.0 and type(cfg.survey_alt_m) is float
    assert cfg.cruise_speed_m_s == 2.0 and type(cfg.cruise_speed_m_s) is float
    assert (cfg.name, cfg.tak_publish, cfg.tak_person_uid, cfg.tak_person_callsign) == ("17", False, "5", "6")
    assert all(type(i) is int for i in cfg.drone_ids) and all(type(v) is int for d in cfg.drone_starts for v in d)
    assert all(type(p) is float for row in cfg.prior for p in row)
    assert all(type(v) is int for v in cfg.person_start)


def test_a_config_is_frozen() -> None:
    cfg = MissionConfig("m", STUDY_GRID)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.name = "x"  # type: ignore[misc]
