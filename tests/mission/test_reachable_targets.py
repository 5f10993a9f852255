"""An area cut in two by a no-go zone: a target on the far side can never be found, so a round on it never ends.
A random scenario places its targets on the person's side only; a scenario file or a ``mars eval --maps`` line
naming a far-side target is refused word for word before anything is played; a stored mission still replays."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mars.cli import main
from mission import Scenario, SpecError
from mission.area import AreaSpec, SearchArea
from mission.grid import GridSpec
from mission.scenario import reachable_from
from planner.errors import ConfigError
from planner.evaluate import parse_maps

G = GridSpec(rows=3, cols=5, cell_size_m=5.0, origin_lat_deg=47.0, origin_lon_deg=8.0)
_SPEC = AreaSpec.parse({"type": "Polygon", "coordinates": [[[8.0, 47.0], [8.1, 47.0], [8.1, 47.1], [8.0, 47.0]]]})


def _split() -> SearchArea:
    """Column 2 is a no-go strip from top to bottom: columns 0-1 (the person's corner) and 3-4 apart."""
    blocked = np.zeros(G.shape, bool)
    blocked[:, 2] = True
    return SearchArea(_SPEC, G, np.ones(G.shape, bool), blocked)


def _flood(open_: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    seen = np.zeros(open_.shape, bool)
    seen[start] = True
    todo = [start]
    while todo:
        r, c = todo.pop()
        for nr, nc in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
            if 0 <= nr < open_.shape[0] and 0 <= nc < open_.shape[1] and open_[nr, nc] and not seen[nr, nc]:
                seen[nr, nc] = True
                todo.append((nr, nc))
    return seen


@settings(max_examples=60, deadline=None)
@given(st.lists(st.booleans(), min_size=20, max_size=20), st.integers(0, 19))
def test_the_reachable_cells_are_a_flood_fill_from_the_start(cells: list[bool], start: int) -> None:
    open_ = np.array(cells).reshape(4, 5)
    s = (start // 5, start % 5)
    assert np.array_equal(reachable_from(open_, s), _flood(open_ | (np.arange(20).reshape(4, 5) == start), s))


def test_a_random_scenario_places_targets_only_where_the_person_can_walk() -> None:
    area = _split()
    for seed in range(40):
        s = Scenario.random(G, 3, seed, area=area)
        assert s.area is area and s.person_start == (0, 0) and all(c < 2 for _, c in s.targets), (seed, s.targets)
    with pytest.raises(SpecError) as info:
        Scenario.random(G, 6, 0, area=area)  # the person's side has 6 open cells
    assert str(info.value) == "n_targets: must be in [1, 5], got 6"


def test_a_far_side_target_is_refused_where_a_scenario_comes_in(tmp_path: Path) -> None:
    area = _split()
    far = Scenario(grid=G, targets=((0, 1), (2, 4)), person_start=(0, 0), drone_starts=((0, 0),), area=area)
    with pytest.raises(SpecError) as info:
        far.check_reachable()
    assert str(info.value) == ("targets: cell (2, 4) cannot be reached from the person's start (0, 0): no-go zones or "
                               "the area's edge cut it off")
    Scenario(grid=G, targets=((2, 1),), person_start=(0, 0), drone_starts=((0, 0),), area=area).check_reachable()
    # a scenario file: refused on loading (a stored mission's own copy is built without the check, so it replays)
    path = tmp_path / "far.json"
    path.write_text(json.dumps(far.to_dict()), encoding="utf-8")
    assert Scenario.from_dict(far.to_dict()).targets == ((0, 1), (2, 4))
    with pytest.raises(SpecError, match=r"cell \(2, 4\) cannot be reached"):
        Scenario.load(path)


def test_a_maps_line_with_a_far_side_target_is_refused_naming_its_line() -> None:
    lines = ['{"targets": [[1, 1]]}', "", '{"targets": [[0, 0], [1, 3]], "person_start": [2, 0]}']
    with pytest.raises(ConfigError) as info:
        parse_maps(lines, G, area=_split(), where="--maps")
    assert str(info.value) == ("--maps: line 3: targets: cell (1, 3) cannot be reached from the person's start "
                               "(2, 0): no-go zones or the area's edge cut it off")
    # from the far side, the far side is reachable; without an area every cell is
    assert len(parse_maps(['{"targets": [[1, 3]], "person_start": [0, 4]}'], G, area=_split())) == 1
    assert len(parse_maps(['{"targets": [[1, 3]]}'], G)) == 1


def test_mars_eval_refuses_such_a_map_before_playing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    area = tmp_path / "area.geojson"  # a 60 x 20 m box, cut by a no-go strip down its middle
    lon0, lat0, dlon, dlat = 8.5, 47.4, 60 / 75_300, 20 / 111_200
    area.write_text(json.dumps({"type": "Polygon", "coordinates": [[
        [lon0, lat0], [lon0 + dlon, lat0], [lon0 + dlon, lat0 + dlat], [lon0, lat0 + dlat], [lon0, lat0]]]}))
    nogo = tmp_path / "strip.geojson"
    mid, half = lon0 + dlon / 2, 6 / 75_300
    nogo.write_text(json.dumps({"type": "Polygon", "coordinates": [[
        [mid - half, lat0 - dlat], [mid + half, lat0 - dlat], [mid + half, lat0 + 2 * dlat], [mid - half, lat0 + 2 * dlat],
        [mid - half, lat0 - dlat]]]}))
    maps = tmp_path / "maps.jsonl"
    out = tmp_path / "r.json"
    base = ["eval", "--area", str(area), "--no-go", str(nogo), "--area-heading", "0", "--cell-size", "4",
            "--drone-planner", "none", "--human", "greedy", "--maps", str(maps), "--no-progress", "--json", str(out)]
    maps.write_text('{"targets": [[0, 0]]}\n{"targets": [[0, 14]]}\n', encoding="utf-8")
    assert main(base) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("mars eval: error: --maps: line 2: targets: cell (0, 14) cannot be reached from the "
                          "person's start ("), err
    assert not out.exists()
