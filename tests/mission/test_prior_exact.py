"""Prior layers by hand on a one-row grid: the rings' masses cell by cell, the floor of cells a layer leaves out,
the cap at MAX_P with its excess handed on, and the refusals word for word (an operator's layer JSON)."""

from __future__ import annotations

import numpy as np
import pytest

from mission import Grid, GridSpec, SpecError
from mission.prior import FLOOR, MAX_P, PriorLayer, layer_weights, prior_pmf

RINGS = (
    "prior.rings_m: give as many ring radii (metres) as percentiles, e.g. rings_m [200, 500, 1200, 3000] "
    "with percentiles [25, 50, 75, 95]"
)
FEATURES = (
    "prior.features: must be a GeoJSON FeatureCollection (or list of Features) with a 'weight' property each"
)
ROW = GridSpec(rows=1, cols=10, cell_size_m=10.0, origin_lat_deg=0.0, origin_lon_deg=0.0)
OPEN = np.ones(ROW.shape, dtype=bool)


def _lkp(u: float, v: float, rings: list[float], pcts: list[float]) -> PriorLayer:
    lat, lon = Grid(ROW).uv_to_latlon(u, v)
    return PriorLayer.parse({"kind": "lkp", "lat_deg": float(lat), "lon_deg": float(lon), "rings_m": rings,
                             "percentiles": pcts})  # fmt: skip


def test_the_rings_masses_cell_by_cell() -> None:
    # the last known point at the grid's corner: cell centres at 7.1, 15.8, 25.5, 35.4, 45.3, 55.2, 65.2, ... m
    layer = _lkp(0.0, 0.0, [20, 60], [50, 90])
    w = layer_weights(layer, ROW, OPEN)
    assert w[0].tolist() == pytest.approx(
        [0.25, 0.25, 0.1, 0.1, 0.1, 0.1, 0.025, 0.025, 0.025, 0.025], abs=1e-12
    )
    assert prior_pmf(layer, ROW, OPEN, 1.0)[0].tolist() == pytest.approx(w[0].tolist(), abs=1e-12)
    # from a point on the row's edge line the centres are 5 + 10c m away
    edge = _lkp(0.0, 5.0, [10, 30], [50, 100])
    assert layer_weights(edge, ROW, OPEN)[0].tolist() == pytest.approx(
        [0.5, 0.25, 0.25, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], abs=1e-12)  # fmt: skip
    # 100% within the last ring: nothing beyond it, so those cells get only the floor
    p = prior_pmf(edge, ROW, OPEN, 1.0)
    assert p[0, 3:].tolist() == pytest.approx([FLOOR * 1.0 / 10 / (1 + 7 * FLOOR / 10)] * 7, rel=1e-9)


def test_a_ring_without_cells_or_mass_gives_nothing_and_walls_get_nothing() -> None:
    layer = _lkp(
        0.0, 0.0, [1, 20, 60], [10, 50, 90]
    )  # no centre within 1 m: the 10% of the first ring is lost
    w = layer_weights(layer, ROW, OPEN)
    assert w[0, :2].tolist() == pytest.approx([0.2, 0.2], abs=1e-12) and w.sum() == pytest.approx(0.9)
    walls = OPEN.copy()
    walls[0, 0] = False
    w = layer_weights(_lkp(0.0, 0.0, [20, 60], [50, 90]), ROW, walls)
    assert w[0, 0] == 0.0 and w[0, 1] == pytest.approx(0.5)
    p = prior_pmf(_lkp(0.0, 0.0, [20, 60], [50, 90]), ROW, walls, 1.0)
    assert p[0, 0] == 0.0 and p.sum() == pytest.approx(1.0)


def test_uniform_weights_are_one_on_open_cells() -> None:
    walls = OPEN.copy()
    walls[0, 4] = False
    assert layer_weights(PriorLayer(), ROW, walls)[0].tolist() == [1.0] * 4 + [0.0] + [1.0] * 5
    assert prior_pmf(PriorLayer(), ROW, walls, 2.7)[0].tolist() == pytest.approx(
        [0.3] * 4 + [0.0] + [0.3] * 5
    )


def test_no_cell_exceeds_max_p_and_the_excess_goes_to_the_others() -> None:
    layer = _lkp(0.0, 0.0, [20], [90])  # 90% on two cells: with 2.5 targets each would hold 1.125
    p = prior_pmf(layer, ROW, OPEN, 2.5)
    assert p[0, :2].tolist() == [MAX_P, MAX_P]
    assert p[0, 2:].tolist() == pytest.approx([(2.5 - 2 * MAX_P) / 8] * 8)
    assert p.sum() == pytest.approx(2.5)
    with pytest.raises(SpecError) as err:
        prior_pmf(layer, ROW, OPEN, 9.9)
    assert str(err.value) == "expected_targets: must be in (0, 9.9) for 10 open cells"
    with pytest.raises(SpecError):
        prior_pmf(layer, ROW, OPEN, 0.0)
    assert prior_pmf(layer, ROW, OPEN, 9.89).max() <= MAX_P


def test_a_layer_with_no_weight_on_the_open_cells_is_refused() -> None:
    far = _lkp(0.0, 0.0, [20], [100])
    walls = OPEN.copy()
    walls[0, :2] = False
    with pytest.raises(SpecError) as err:
        prior_pmf(far, ROW, walls, 1.0)
    assert (
        str(err.value) == "prior: the layer gives no weight to any open cell (all regions outside the area?)"
    )


@pytest.mark.parametrize(
    "data, message",
    [
        ("lkp", "prior: must be an object with a 'kind' of uniform, regions or lkp"),
        ({"kind": "heat"}, "prior.kind: must be one of uniform, regions, lkp, got 'heat'"),
        ({"kind": "lkp", "lon_deg": 1.0, "rings_m": [1]}, "prior.lat_deg: must be a number, got None"),
        (
            {"kind": "lkp", "lat_deg": 1.0, "lon_deg": "x", "rings_m": [1]},
            "prior.lon_deg: must be a number, got 'x'",
        ),
        ({"kind": "lkp", "lat_deg": float("inf"), "lon_deg": 1.0}, "prior.lat_deg: must be finite, got inf"),
        (
            {"kind": "lkp", "lat_deg": 91.0, "lon_deg": 1.0, "rings_m": [1]},
            "prior: last known point (91.0, 1.0) is not a position",
        ),
        (
            {"kind": "lkp", "lat_deg": 1.0, "lon_deg": -181.0, "rings_m": [1]},
            "prior: last known point (1.0, -181.0) is not a position",
        ),
        (
            {"kind": "lkp", "lat_deg": 1.0, "lon_deg": 1.0, "rings_m": [100, 200]},
            RINGS,
        ),
        (
            {"kind": "lkp", "lat_deg": 1.0, "lon_deg": 1.0, "rings_m": [], "percentiles": []},
            RINGS,
        ),
        (
            {"kind": "lkp", "lat_deg": 1.0, "lon_deg": 1.0, "rings_m": [0, 5], "percentiles": [10, 20]},
            "prior.rings_m: must be positive and increasing, got [0.0, 5.0]",
        ),
        (
            {"kind": "lkp", "lat_deg": 1.0, "lon_deg": 1.0, "rings_m": [5, 5], "percentiles": [10, 20]},
            "prior.rings_m: must be positive and increasing, got [5.0, 5.0]",
        ),
        (
            {"kind": "lkp", "lat_deg": 1.0, "lon_deg": 1.0, "rings_m": [5, 6], "percentiles": [0, 20]},
            "prior.percentiles: must increase within (0, 100], got [0.0, 20.0]",
        ),
        (
            {"kind": "lkp", "lat_deg": 1.0, "lon_deg": 1.0, "rings_m": [5, 6], "percentiles": [20, 20]},
            "prior.percentiles: must increase within (0, 100], got [20.0, 20.0]",
        ),
        (
            {"kind": "lkp", "lat_deg": 1.0, "lon_deg": 1.0, "rings_m": [5, 6], "percentiles": [20, 100.5]},
            "prior.percentiles: must increase within (0, 100], got [20.0, 100.5]",
        ),
        (
            {"kind": "regions"},
            FEATURES,
        ),
        (
            {"kind": "regions", "features": [{"properties": {"weight": -1}}]},
            "prior.features[0].properties.weight: must be >= 0, got -1.0",
        ),
        (
            {"kind": "regions", "features": [{"properties": {}}]},
            "prior.features[0].properties.weight: must be a number, got None",
        ),
        (
            {"kind": "regions", "features": [{"type": "Feature"}] * 1001},
            "prior.features: at most 1000 regions",
        ),
    ],
)
def test_a_bad_layer_is_refused_in_words(data: object, message: str) -> None:
    with pytest.raises(SpecError) as err:
        PriorLayer.parse(data)
    assert str(err.value) == message


def test_the_edges_of_a_layer_are_accepted_and_round_trip() -> None:
    lkp = PriorLayer.parse(
        {"kind": "lkp", "lat_deg": -90, "lon_deg": 180, "rings_m": [5], "percentiles": [100]}
    )
    assert (lkp.lkp_lat_deg, lkp.lkp_lon_deg, lkp.rings_m, lkp.percentiles) == (
        -90.0,
        180.0,
        (5.0,),
        (100.0,),
    )
    assert PriorLayer.parse(lkp.to_dict()) == lkp
    default = PriorLayer.parse({"kind": "lkp", "lat_deg": 1, "lon_deg": 2, "rings_m": [1, 2, 3, 4]})
    assert default.percentiles == (25.0, 50.0, 75.0, 95.0)
    assert PriorLayer.parse({}) == PriorLayer() and PriorLayer().to_dict() == {"kind": "uniform"}
    assert lkp.to_dict() == {"kind": "lkp", "lat_deg": -90.0, "lon_deg": 180.0, "rings_m": [5.0],
                             "percentiles": [100.0]}  # fmt: skip


def test_a_regions_layer_is_stored_as_a_feature_collection_and_read_back() -> None:
    g = Grid(ROW)

    def box(u0: float, u1: float) -> dict[str, object]:
        pts = [g.uv_to_latlon(u, v) for u, v in ((u0, 0.0), (u1, 0.0), (u1, 10.0), (u0, 10.0), (u0, 0.0))]
        return {"type": "Polygon", "coordinates": [[[float(lo), float(la)] for la, lo in pts]]}

    layer = PriorLayer.parse({"kind": "regions", "background": 2, "features": [
        {"type": "Feature", "properties": {"weight": 6}, "geometry": box(0.0, 20.0)},
        {"type": "Feature", "properties": {"weight": 0}, "geometry": box(50.0, 60.0)}]})  # fmt: skip
    stored = layer.to_dict()
    assert stored["kind"] == "regions" and stored["background"] == 2.0
    assert stored["features"]["type"] == "FeatureCollection"
    assert [f["type"] for f in stored["features"]["features"]] == ["Feature", "Feature"]
    assert [f["properties"] for f in stored["features"]["features"]] == [{"weight": 6.0}, {"weight": 0.0}]
    assert [f["geometry"]["type"] for f in stored["features"]["features"]] == ["Polygon", "Polygon"]
    assert PriorLayer.parse(stored) == layer
    w = layer_weights(layer, ROW, OPEN)[0]
    # 6 over the first two cells, nothing on cell 5 (weight 0), the background 2 over the other seven
    assert w.tolist() == pytest.approx([3.0, 3.0] + [2 / 7] * 3 + [0.0] + [2 / 7] * 4)


def _box(u0: float, u1: float) -> dict[str, object]:
    g = Grid(ROW)
    pts = [g.uv_to_latlon(u, v) for u, v in ((u0, 0.0), (u1, 0.0), (u1, 10.0), (u0, 10.0), (u0, 0.0))]
    return {"type": "Polygon", "coordinates": [[[float(lo), float(la)] for la, lo in pts]]}


@pytest.mark.parametrize(
    "data, message",
    [
        ({"kind": "regions", "features": []}, FEATURES),
        ({"kind": "regions", "features": {"type": "FeatureCollection"}}, FEATURES),
        (
            {"kind": "regions", "features": ["x"]},
            "prior.features[0].properties.weight: must be a number, got None",
        ),
        (
            {"kind": "regions", "features": [{"properties": "heavy"}]},
            "prior.features[0].properties.weight: must be a number, got None",
        ),
        (
            {"kind": "regions", "features": [{"properties": {"weight": 1}, "geometry": 5}]},
            "prior.features[0]: must be a GeoJSON Polygon or MultiPolygon, got type None",
        ),
        (
            {
                "kind": "regions",
                "background": -1,
                "features": [{"type": "Feature", "properties": {"weight": 1}, "geometry": _box(0.0, 10.0)}],
            },
            "prior.background: must be >= 0, got -1.0",
        ),
        (
            {
                "kind": "regions",
                "background": "x",
                "features": [{"type": "Feature", "properties": {"weight": 1}, "geometry": _box(0.0, 10.0)}],
            },
            "prior.background: must be a number, got 'x'",
        ),
        ({"kind": "lkp", "lat_deg": 1.0, "lon_deg": 1.0, "rings_m": "5", "percentiles": [50]}, RINGS),
        ({"kind": "lkp", "lat_deg": 1.0, "lon_deg": 1.0, "rings_m": [5], "percentiles": "5"}, RINGS),
        (
            {"kind": "lkp", "lat_deg": 1.0, "lon_deg": 1.0, "rings_m": ["a"], "percentiles": [50]},
            "prior.rings_m: must be a number, got 'a'",
        ),
        (
            {"kind": "lkp", "lat_deg": 1.0, "lon_deg": 1.0, "rings_m": [5], "percentiles": ["b"]},
            "prior.percentiles: must be a number, got 'b'",
        ),
        (
            {"kind": "lkp", "lat_deg": -90.5, "lon_deg": 1.0, "rings_m": [1]},
            "prior: last known point (-90.5, 1.0) is not a position",
        ),
        (
            {"kind": "lkp", "lat_deg": 1.0, "lon_deg": 180.5, "rings_m": [1]},
            "prior: last known point (1.0, 180.5) is not a position",
        ),
    ],
)
def test_more_bad_layers_are_refused_in_words(data: object, message: str) -> None:
    with pytest.raises(SpecError) as err:
        PriorLayer.parse(data)
    assert str(err.value) == message


def test_a_regions_layer_without_background_leaves_the_rest_to_the_floor_and_takes_up_to_1000_regions() -> (
    None
):
    one = {"type": "Feature", "properties": {"weight": 1}, "geometry": _box(0.0, 20.0)}
    layer = PriorLayer.parse({"kind": "regions", "features": [one]})
    assert layer.background == 0.0 and layer_weights(layer, ROW, OPEN)[0].tolist() == [0.5, 0.5] + [0.0] * 8
    half = PriorLayer.parse({"kind": "regions", "background": 0.5, "features": [one]})
    assert half.background == 0.5
    assert len(PriorLayer.parse({"kind": "regions", "features": [one] * 1000}).regions) == 1000
    corner = PriorLayer.parse(
        {"kind": "lkp", "lat_deg": 90, "lon_deg": -180, "rings_m": [5], "percentiles": [50]}
    )
    assert (corner.lkp_lat_deg, corner.lkp_lon_deg) == (90.0, -180.0)
    small = PriorLayer.parse(
        {"kind": "lkp", "lat_deg": 1, "lon_deg": 2, "rings_m": [5, 9], "percentiles": [0.5, 50]}
    )
    assert small.percentiles == (0.5, 50.0)  # any share above 0 % may open the rings


def test_a_point_on_a_centre_away_from_the_corner_rings_its_neighbours() -> None:
    # the last known point on cell 4's centre (45, 5): cell 4 is 0 m away, cells 3 and 5 10 m, the rest 20 m or more
    w = layer_weights(_lkp(45.0, 5.0, [4.9, 16], [50, 100]), ROW, OPEN)[0]
    assert w.tolist() == pytest.approx([0.0, 0.0, 0.0, 0.25, 0.5, 0.25, 0.0, 0.0, 0.0, 0.0], abs=1e-12)


def test_the_cap_is_applied_again_as_the_excess_moves_on_and_a_lone_open_cell_takes_it_all() -> None:
    p = prior_pmf(_lkp(0.0, 0.0, [10, 20], [60, 90]), ROW, OPEN, 2.5)  # 60% on cell 0, 30% on cell 1
    # cell 0 is capped first; its excess pushes cell 1 over MAX_P too; the rest share what is left
    assert p[0].tolist() == pytest.approx([MAX_P, MAX_P] + [(2.5 - 2 * MAX_P) / 8] * 8, rel=1e-12)
    lone = np.zeros(ROW.shape, dtype=bool)
    lone[0, 7] = True
    assert prior_pmf(PriorLayer(), ROW, lone, 0.5)[0].tolist() == [0.0] * 7 + [0.5, 0.0, 0.0]
    ints = prior_pmf(_lkp(0.0, 0.0, [10, 20], [60, 90]), ROW, OPEN.astype(int), 2.5)  # type: ignore[arg-type]
    assert ints.tolist() == p.tolist()


def test_the_floor_is_a_share_of_the_total_weight() -> None:
    one = {"type": "Feature", "properties": {"weight": 6}, "geometry": _box(0.0, 20.0)}
    p = prior_pmf(PriorLayer.parse({"kind": "regions", "features": [one]}), ROW, OPEN, 1.0)[0]
    floor = FLOOR * 6.0 / 10  # weights 3, 3 and eight cells at the floor
    assert p[2:].tolist() == pytest.approx([floor / (6.0 + 8 * floor)] * 8, rel=1e-9)
    with pytest.raises(SpecError) as err:
        PriorLayer.parse({"kind": "regions", "features": {"type": "FeatureCollection", "features": []}})
    assert str(err.value) == FEATURES
