"""Search areas from the files operators draw them in, exactly: what is read from a KML document and a QGC
``.plan`` (which polygon is the area, which are no-go zones), and every refusal word for word, as the operator
reads it when an upload is refused."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from mission.area_formats import MAX_FILE_BYTES, kml_polygons, load_area, parse_area, plan_area
from mission.errors import SpecError

SQUARE = [[8.0, 47.0], [8.001, 47.0], [8.001, 47.001], [8.0, 47.001], [8.0, 47.0]]
HOLE = [[8.0002, 47.0002], [8.0004, 47.0002], [8.0004, 47.0004], [8.0002, 47.0002]]
SQUARE2 = [[9.0, 46.0], [9.001, 46.0], [9.001, 46.001], [9.0, 46.0]]


def refused(words: str, fn: Any, *args: Any, field: str = "area") -> None:
    with pytest.raises(SpecError) as err:
        fn(*args)
    assert str(err.value) == f"{field}: {words}" and err.value.field == field


def _coords(ring: list[list[float]], alt: bool = True) -> str:
    return " ".join(f"{lon},{lat},0" if alt else f"{lon},{lat}" for lon, lat in ring)


def _kml(body: str, ns: str = ' xmlns="http://www.opengis.net/kml/2.2"') -> str:
    return f'<?xml version="1.0" encoding="UTF-8"?>\n<kml{ns}><Document>{body}</Document></kml>'


def _polygon(outer: list[list[float]], *holes: list[list[float]], alt: bool = True) -> str:
    inner = "".join(f"<innerBoundaryIs><LinearRing><coordinates>{_coords(h, alt)}</coordinates></LinearRing>"
                    "</innerBoundaryIs>" for h in holes)
    return (f"<Placemark><Polygon><extrude>1</extrude><outerBoundaryIs><LinearRing><coordinates>\n"
            f"  {_coords(outer, alt)}\n</coordinates></LinearRing></outerBoundaryIs>{inner}</Polygon></Placemark>")


# -- KML ------------------------------------------------------------------------------------------------------
def test_a_kml_polygon_with_a_hole_is_read_in_any_namespace_or_none() -> None:
    for ns in (' xmlns="http://www.opengis.net/kml/2.2"', ' xmlns="http://earth.google.com/kml/2.1"', ""):
        assert kml_polygons(_kml(_polygon(SQUARE, HOLE), ns)) == [[[tuple(p) for p in SQUARE],
                                                                   [tuple(p) for p in HOLE]]]


def test_kml_coordinates_without_an_altitude_and_several_polygons_in_folders() -> None:
    body = f"<Folder><Folder>{_polygon(SQUARE, alt=False)}</Folder></Folder>{_polygon(SQUARE2)}"
    assert kml_polygons(_kml(body)) == [[[tuple(p) for p in SQUARE]], [[tuple(p) for p in SQUARE2]]]
    area, no_go = parse_area(_kml(body))
    assert area == {"type": "MultiPolygon", "coordinates": [[SQUARE], [SQUARE2]]} and no_go == []


def test_a_kml_polygon_ignores_its_other_children() -> None:
    """``extrude``, ``tessellate`` or an ``altitudeMode`` before the boundaries are no ring."""
    doc = _kml(_polygon(SQUARE).replace("<extrude>1</extrude>", "<extrude>1</extrude><tessellate>1</tessellate>"
                                        "<altitudeMode>clampToGround</altitudeMode>"))
    assert kml_polygons(doc) == [[[tuple(p) for p in SQUARE]]]


def test_bad_kml_is_refused_word_for_word() -> None:
    with pytest.raises(SpecError) as err:  # then expat's own words, with the line and column
        kml_polygons("<kml><Document></kml>")
    assert str(err.value).startswith("area: is not valid KML: ") and str(err.value).endswith("line 1, column 17")
    refused("the KML document holds no Polygon", kml_polygons, _kml("<Placemark><Point/></Placemark>"))
    refused("a KML Polygon has no outerBoundaryIs ring", kml_polygons,
            _kml("<Placemark><Polygon><innerBoundaryIs><LinearRing><coordinates>"
                 f"{_coords(HOLE)}</coordinates></LinearRing></innerBoundaryIs></Polygon></Placemark>"))
    refused("a KML Polygon has no outerBoundaryIs ring", kml_polygons,
            _kml("<Placemark><Polygon><outerBoundaryIs><LinearRing/></outerBoundaryIs></Polygon></Placemark>"))
    refused("bad KML coordinate '8.5' (expected lon,lat[,alt])", kml_polygons,
            _kml(_polygon(SQUARE).replace("8.001,47.0,0", "8.5")))
    refused("bad KML coordinate '8.5,north,0' (expected lon,lat[,alt])", kml_polygons,
            _kml(_polygon(SQUARE).replace("8.001,47.0,0", "8.5,north,0")))
    refused("bad KML coordinate 'x,47' (expected lon,lat[,alt])", kml_polygons,
            _kml(_polygon(SQUARE).replace("8.001,47.0,0", "x,47")))
    refused("a ring needs at least 3 distinct vertices, got 2", kml_polygons,
            _kml(_polygon(SQUARE[:2] + [SQUARE[0]])))


def test_a_kml_error_names_the_field_it_was_given() -> None:
    refused("the KML document holds no Polygon", kml_polygons, _kml(""), "no_go[2]", field="no_go[2]")
    refused("bad KML coordinate '1' (expected lon,lat[,alt])", kml_polygons,
            _kml(_polygon(SQUARE).replace("8.001,47.0,0", "1")), "upload", field="upload")
    with pytest.raises(SpecError) as err:  # then expat's own words
        kml_polygons("<", "upload")
    assert str(err.value).startswith("upload: is not valid KML: ") and err.value.field == "upload"


# -- QGroundControl .plan ---------------------------------------------------------------------------------------
def _latlon(ring: list[list[float]]) -> list[list[float]]:
    return [[lat, lon] for lon, lat in ring[:-1]]  # .plan stores open rings of [lat, lon]


def _plan(items: list[Any] | None = None, polygons: list[Any] | None = None, circles: list[Any] | None = None
          ) -> dict[str, Any]:
    return {"fileType": "Plan", "mission": {"items": items or []},
            "geoFence": {"polygons": polygons or [], "circles": circles or []}}


def test_a_plans_survey_polygons_are_the_area_and_its_exclusions_the_no_go_zones() -> None:
    survey = {"type": "ComplexItem", "complexItemType": "survey", "polygon": _latlon(SQUARE)}
    plan = _plan(items=[{"type": "SimpleItem"}, survey, "junk", {"type": "ComplexItem", "polygon": []},
                        {"type": "ComplexItem", "polygon": _latlon(SQUARE2)}],
                 polygons=[{"inclusion": True, "polygon": _latlon(HOLE)},
                           {"inclusion": False, "polygon": _latlon(HOLE)}, "junk"],
                 circles=[{"inclusion": False, "circle": {"center": [47.0005, 8.0005], "radius": 12.5}},
                          {"inclusion": True, "circle": {"center": [47.0, 8.0], "radius": 99.0}}, 7])
    area, no_go = plan_area(plan)
    assert area == {"type": "MultiPolygon", "coordinates": [[SQUARE], [SQUARE2]]}  # the fence is not the area
    assert no_go == [{"type": "Polygon", "coordinates": [HOLE[:-1]]},  # open, as the .plan has it
                     {"circle": {"lat_deg": 47.0005, "lon_deg": 8.0005, "radius_m": 12.5}}]
    assert parse_area(plan) == (area, no_go) and parse_area(json.dumps(plan)) == (area, no_go)


def test_without_a_survey_the_plans_inclusion_fence_is_the_area() -> None:
    plan = _plan(polygons=[{"polygon": _latlon(SQUARE)}, {"inclusion": False, "polygon": _latlon(HOLE)},
                           {"inclusion": True, "polygon": _latlon(SQUARE2)}])
    area, no_go = plan_area(plan)
    assert area == {"type": "MultiPolygon", "coordinates": [[SQUARE], [SQUARE2]]}
    assert no_go == [{"type": "Polygon", "coordinates": [HOLE[:-1]]}]
    one, _ = plan_area(_plan(polygons=[{"polygon": _latlon(SQUARE)}]))
    assert one == {"type": "Polygon", "coordinates": [SQUARE]}


@pytest.mark.parametrize("plan", [
    _plan(), {"fileType": "Plan"}, {"fileType": "Plan", "mission": [], "geoFence": "x"},
    _plan(polygons=[{"inclusion": False, "polygon": _latlon(SQUARE)}]),
    {"fileType": "Plan", "mission": {"items": "x"}, "geoFence": {"polygons": {"a": 1}}},
])
def test_a_plan_without_an_area_is_refused(plan: dict[str, Any]) -> None:
    refused("the .plan has no Survey polygon and no inclusion fence polygon", plan_area, plan)


@pytest.mark.parametrize("points", ["x", [[47.0]], [["north", 8.0]], [None], {"lat": 1}])
def test_a_plan_polygon_that_is_not_lat_lon_points_is_refused(points: Any) -> None:
    refused("a .plan polygon must be a list of [lat, lon] points", plan_area, _plan(polygons=[{"polygon": points}]))
    refused("a .plan polygon must be a list of [lat, lon] points", plan_area,
            _plan(polygons=[{"polygon": _latlon(SQUARE)}, {"inclusion": False, "polygon": points}]))


@pytest.mark.parametrize("centre", [None, [47.0], [47.0, 8.0, 1.0], "47,8"])
def test_an_exclusion_circle_without_a_lat_lon_centre_is_refused(centre: Any) -> None:
    plan = _plan(polygons=[{"polygon": _latlon(SQUARE)}],
                 circles=[{"inclusion": False, "circle": {"center": centre, "radius": 5.0}}])
    refused("a .plan fence circle needs a center [lat, lon]", plan_area, plan)
    refused("a .plan fence circle needs a center [lat, lon]", plan_area,
            _plan(polygons=[{"polygon": _latlon(SQUARE)}], circles=[{"inclusion": False, "circle": "x"}]))


def test_a_plan_fence_circle_without_an_inclusion_flag_is_an_inclusion_not_a_no_go_zone() -> None:
    """QGC's default for a fence shape is inclusion: only ``"inclusion": false`` makes a circle a no-go zone."""
    circles = [{"circle": {"center": [47.0005, 8.0005], "radius": 12.5}},
               {"inclusion": None, "circle": {"center": [47.0, 8.0], "radius": 3.0}},
               {"inclusion": False, "circle": {"center": [47.0002, 8.0002], "radius": 4.0}}]
    area, no_go = plan_area(_plan(polygons=[{"polygon": _latlon(SQUARE)}], circles=circles))
    assert area == {"type": "Polygon", "coordinates": [SQUARE]}
    assert no_go == [{"circle": {"lat_deg": 47.0, "lon_deg": 8.0, "radius_m": 3.0}},
                     {"circle": {"lat_deg": 47.0002, "lon_deg": 8.0002, "radius_m": 4.0}}]
    _, none = plan_area(_plan(polygons=[{"polygon": _latlon(SQUARE)}], circles=circles[:1]))
    assert none == []


def test_a_plan_error_names_the_field_it_was_given() -> None:
    refused("a .plan polygon must be a list of [lat, lon] points", plan_area,
            _plan(items=[{"type": "ComplexItem", "polygon": "x"}]), "up", field="up")
    refused("a .plan polygon must be a list of [lat, lon] points", plan_area,
            _plan(items=[{"type": "ComplexItem", "polygon": [[47.0]]}]), "up", field="up")
    refused("the .plan has no Survey polygon and no inclusion fence polygon", plan_area, _plan(), "up",
            field="up")
    refused("a .plan polygon must be a list of [lat, lon] points", plan_area, _plan(polygons=[{"polygon": "x"}]),
            "up", field="up")
    refused("a ring needs at least 3 distinct vertices, got 2", plan_area,
            _plan(polygons=[{"polygon": _latlon(SQUARE)[:2]}]), "up", field="up")
    refused("a .plan fence circle needs a center [lat, lon]", plan_area,
            _plan(polygons=[{"polygon": _latlon(SQUARE)}], circles=[{"inclusion": False, "circle": {}}]), "up",
            field="up")
    refused("the .plan has no Survey polygon and no inclusion fence polygon", parse_area, _plan(), "up", field="up")


# -- any document, any file -----------------------------------------------------------------------------------
def test_a_document_is_kml_text_json_text_a_plan_or_geojson() -> None:
    geo = {"type": "Polygon", "coordinates": [SQUARE]}
    assert parse_area(geo) == (geo, [])
    assert parse_area({"type": "Feature", "geometry": geo, "properties": {}}) == (geo, [])
    assert parse_area("  \n " + json.dumps(geo)) == (geo, [])
    assert parse_area("\n\t " + _kml(_polygon(SQUARE))) == (geo, [])
    assert parse_area({"fileType": "Plan", "type": "Polygon", "coordinates": [SQUARE],
                       "geoFence": {"polygons": [{"polygon": _latlon(SQUARE2)}]}}) == (
        {"type": "Polygon", "coordinates": [SQUARE2]}, [])  # a .plan is read as one, whatever else it holds


def test_a_document_that_is_neither_is_refused_word_for_word() -> None:
    refused("is neither KML nor JSON: line 1: Expecting value", parse_area, "polygon please")
    refused("is neither KML nor JSON: line 3: Expecting value", parse_area, '{"type":\n\n  nope}')
    refused("is neither KML nor JSON: line 1: Expecting value", parse_area, "x", "upload", field="upload")
    with pytest.raises(SpecError) as err:
        parse_area(" <kml>", "upload")
    assert str(err.value).startswith("upload: is not valid KML: ") and err.value.field == "upload"
    refused("must be a GeoJSON Polygon or MultiPolygon, got type 'Point'", parse_area,
            '{"type": "Point", "coordinates": [8, 47]}', "upload", field="upload")
    refused("must be a GeoJSON object, got list", parse_area, "[1, 2]")
    refused("must be a GeoJSON object, got list", parse_area, [1, 2])


def test_files_are_read_as_utf8_by_their_content(tmp_path: Path) -> None:
    geo = {"type": "Polygon", "coordinates": [SQUARE]}
    (tmp_path / "a.kml").write_text(_kml(_polygon(SQUARE).replace("<Placemark>", "<Placemark><name>Zürich Süd"
                                                                  "</name>")), encoding="utf-8")
    (tmp_path / "a.json").write_text(json.dumps(geo), encoding="utf-8")
    (tmp_path / "a.plan").write_text(json.dumps(_plan(polygons=[{"polygon": _latlon(SQUARE)}])), encoding="utf-8")
    for name in ("a.kml", "a.json", "a.plan"):
        assert load_area(tmp_path / name) == (geo, [])
        assert load_area(str(tmp_path / name)) == (geo, [])
    (tmp_path / "b.geojson").write_text(json.dumps({"type": "Point"}), encoding="utf-8")
    refused("must be a GeoJSON Polygon or MultiPolygon, got type 'Point'", load_area, tmp_path / "b.geojson",
            "upload", field="upload")


def test_files_are_read_as_utf8_whatever_the_machines_locale(tmp_path: Path) -> None:
    """A KML with ``Zürich`` in it, loaded by a MARS started under the plain C locale (ASCII), as on a bare
    server: read as UTF-8 all the same, not refused as undecodable."""
    kml = tmp_path / "zurich.kml"
    kml.write_text(_kml(_polygon(SQUARE).replace("<Placemark>", "<Placemark><name>Zürich Süd</name>")),
                   encoding="utf-8")
    geo = {"type": "Polygon", "coordinates": [SQUARE]}
    assert load_area(kml) == (geo, [])
    env = {**os.environ, "LC_ALL": "C", "LANG": "C", "PYTHONCOERCECLOCALE": "0", "PYTHONUTF8": "0",
           "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
    code = ("import json, locale, sys\n"
            "from mission.area_formats import load_area\n"
            "print(locale.getpreferredencoding(False))\n"
            "print(json.dumps(load_area(sys.argv[1])))\n")
    out = subprocess.run([sys.executable, "-X", "utf8=0", "-c", code, str(kml)], env=env, capture_output=True,
                         text=True, timeout=120, check=False)
    lines = out.stdout.splitlines()
    if not lines or lines[0].lower() not in ("ansi_x3.4-1968", "ascii", "us-ascii"):
        pytest.skip(f"LC_ALL=C gives no ASCII locale here: {out.stdout!r} {out.stderr[-300:]!r}")
    assert out.returncode == 0, out.stderr
    assert len(lines) == 2 and json.loads(lines[1]) == [geo, []]


def test_unreadable_files_are_refused_word_for_word(tmp_path: Path) -> None:
    missing = tmp_path / "missing.kml"
    refused(f"file not found: {missing}", load_area, missing)
    refused(f"file not found: {missing}", load_area, missing, "no_go", field="no_go")
    refused(f"cannot read {tmp_path}: IsADirectoryError", load_area, tmp_path)
    latin = tmp_path / "latin1.kml"
    latin.write_bytes("<kml>Zürich</kml>".encode("latin-1"))
    refused(f"cannot read {latin}: UnicodeDecodeError", load_area, latin, "up", field="up")
    refused(f"cannot read {tmp_path}: IsADirectoryError", load_area, tmp_path, "up", field="up")


def test_a_file_over_20_mb_is_refused_before_it_is_read(tmp_path: Path) -> None:
    big = tmp_path / "big.json"
    with big.open("wb") as f:  # sparse: no 20 MB written
        f.truncate(MAX_FILE_BYTES + 1)
    refused(f"{big} is larger than 20 MB", load_area, big)
    refused(f"{big} is larger than 20 MB", load_area, big, "up", field="up")
    assert MAX_FILE_BYTES == 20_000_000
    edge = tmp_path / "edge.json"  # exactly the limit: read (and refused for what it holds)
    with edge.open("wb") as f:
        f.write(b" " * 10)
        f.truncate(MAX_FILE_BYTES)
    assert os.path.getsize(edge) == MAX_FILE_BYTES
    refused("is neither KML nor JSON: line 1: Expecting value", load_area, edge)
