"""Prior layers: last-known-point rings hold their percentiles, regions their weights, the total the expected
targets over the open cells; stored in the first event and rebuilt bit-identically by replay."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission import Grid, GridSpec, MissionConfig, SpecError
from mission.events import MissionCreated, event_from_dict, event_to_dict
from mission.prior import MAX_P, PriorLayer, prior_pmf
from mission.state import initial_state

GRID = GridSpec(rows=60, cols=80, cell_size_m=10.0, origin_lat_deg=47.4, origin_lon_deg=8.5)
OPEN = np.ones(GRID.shape, dtype=bool)


def _latlon(u: float, v: float) -> tuple[float, float]:
    lat, lon = Grid(GRID).uv_to_latlon(u, v)
    return float(lat), float(lon)


def _distances(u0: float, v0: float) -> np.ndarray:
    r, c = np.indices(GRID.shape)
    return np.hypot((c + 0.5) * 10.0 - u0, (r + 0.5) * 10.0 - v0)


def test_last_known_point_rings_hold_their_percentiles() -> None:
    lat, lon = _latlon(400.0, 300.0)
    layer = PriorLayer.parse({"kind": "lkp", "lat_deg": lat, "lon_deg": lon, "rings_m": [40, 100, 200, 280],
                              "percentiles": [25, 50, 75, 95]})
    p = prior_pmf(layer, GRID, OPEN, 1.0)
    d = _distances(400.0, 300.0)
    assert p.sum() == pytest.approx(1.0)
    for radius, pct in ((40, 25), (100, 50), (200, 75), (280, 95)):
        assert p[d < radius].sum() == pytest.approx(pct / 100, abs=1e-6)
    assert p[d < 40].min() > p[(d >= 40) & (d < 100)].max() > p[d >= 280].max()  # denser nearer


def test_regions_share_mass_by_weight_and_background() -> None:
    def box(u0: float, v0: float, u1: float, v1: float) -> dict[str, object]:
        pts = [_latlon(u, v) for u, v in ((u0, v0), (u1, v0), (u1, v1), (u0, v1), (u0, v0))]
        return {"type": "Polygon", "coordinates": [[[lo, la] for la, lo in pts]]}
    layer = PriorLayer.parse({"kind": "regions", "background": 1.0, "features": {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"weight": 6, "name": "drainage"}, "geometry": box(0, 0, 200, 100)},
        {"type": "Feature", "properties": {"weight": 3}, "geometry": box(400, 300, 500, 400)}]}})
    p = prior_pmf(layer, GRID, OPEN, 2.0)
    assert p[:10, :20].sum() == pytest.approx(2.0 * 6 / 10)
    assert p[30:40, 40:50].sum() == pytest.approx(2.0 * 3 / 10)
    assert p.sum() == pytest.approx(2.0)
    assert np.allclose(p[:10, :20], p[0, 0])  # spread by area within a region


@settings(max_examples=30, deadline=None)
@given(expected=st.floats(0.1, 40.0), ring=st.floats(5.0, 400.0))
def test_every_prior_stays_a_probability_and_sums_to_the_expected_targets(expected: float, ring: float) -> None:
    lat, lon = _latlon(123.0, 77.0)
    layer = PriorLayer.parse({"kind": "lkp", "lat_deg": lat, "lon_deg": lon, "rings_m": [ring], "percentiles": [90]})
    open_cells = OPEN.copy()
    open_cells[:, 60:] = False
    p = prior_pmf(layer, GRID, open_cells, expected)
    assert p.sum() == pytest.approx(expected, rel=1e-9)
    assert p.max() <= MAX_P and p[open_cells].min() > 0 and np.all(p[~open_cells] == 0)


def test_the_layer_is_in_the_first_event_and_replay_rebuilds_the_prior() -> None:
    lat, lon = _latlon(200.0, 150.0)
    layer = PriorLayer.parse({"kind": "lkp", "lat_deg": lat, "lon_deg": lon, "rings_m": [50, 150],
                              "percentiles": [50, 90]})
    cfg = MissionConfig(mission_id="m", grid=GRID, prior_layer=layer, expected_targets=1.0, drone_starts=((0, 0),))
    created = MissionCreated(t_s=0.0, config=cfg)
    back = event_from_dict(json.loads(json.dumps(event_to_dict(created))))
    assert isinstance(back, MissionCreated)
    a, b = initial_state(created).belief, initial_state(back).belief
    assert a.same_as(b)
    pmf = a.pmf()
    assert pmf[15, 20] == pmf.max() and pmf[0, 0] < pmf[15, 20] / 100  # the cell of the last known point
    assert pmf.sum() == pytest.approx(1.0)


@pytest.mark.parametrize("bad, match", [
    ({"kind": "nope"}, "uniform, regions, lkp"),
    ({"kind": "lkp", "lat_deg": 47.4, "lon_deg": 8.5, "rings_m": [100, 50], "percentiles": [25, 50]}, "increasing"),
    ({"kind": "lkp", "lat_deg": 47.4, "lon_deg": 8.5, "rings_m": [100], "percentiles": [120]}, "within"),
    ({"kind": "regions", "features": []}, "FeatureCollection"),
])
def test_bad_layers_are_refused_naming_the_field(bad: dict[str, object], match: str) -> None:
    with pytest.raises(SpecError, match=match):
        PriorLayer.parse(bad)


_JSON = st.recursive(st.none() | st.booleans() | st.floats(allow_nan=True) | st.integers() | st.text(max_size=5),
                     lambda inner: st.lists(inner, max_size=4) | st.dictionaries(
                         st.sampled_from(["kind", "features", "properties", "weight", "geometry", "type",
                                          "coordinates", "lat_deg", "lon_deg", "rings_m", "percentiles",
                                          "background"]), inner, max_size=5), max_leaves=20)


@settings(max_examples=300, deadline=None)
@given(data=_JSON, kind=st.sampled_from(["uniform", "regions", "lkp", "x"]))
def test_any_json_for_a_prior_is_parsed_or_refused_with_a_spec_error(data: object, kind: str) -> None:
    try:
        PriorLayer.parse({**data, "kind": kind} if isinstance(data, dict) else data)
    except SpecError:
        pass
