"""``--area FILE [--no-go FILE]``, shared by ``mars plan`` and ``mars eval``: a search area from the files an
operator drew (GeoJSON, KML, QGC .plan), laid as a grid of ``--cell-size`` cells."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from mars.cli import CliError


def add_area_options(p: argparse.ArgumentParser, *, cell_help: str | None = None) -> None:
    p.add_argument("--area", type=Path, default=None, metavar="FILE",
                   help="search area polygon: .geojson/.json (Polygon, MultiPolygon, holes honoured), .kml, or a QGC "
                        ".plan (its Survey polygon, its exclusion fences as no-go); the grid is laid over it")
    p.add_argument("--no-go", type=Path, action="append", default=None, metavar="FILE",
                   help="no-go zones (every polygon of the file); repeatable")
    p.add_argument("--area-heading", type=float, default=None, metavar="DEG",
                   help="with --area: grid heading (default: the area's minimum-area bounding rectangle's)")


def load_search_area(args: argparse.Namespace, cell_size_m: float, origin_alt_m: float = 0.0) -> Any:
    """The :class:`mission.SearchArea` of ``--area``/``--no-go``, or None without ``--area``."""
    from mission.area import AreaSpec, SearchArea
    from mission.area_formats import load_area
    from mission.errors import SpecError

    if args.area is None:
        if args.no_go:
            raise CliError("--no-go needs --area (the polygon searched)")
        return None
    try:
        geometry, zones = load_area(args.area, "--area")
        for path in args.no_go or []:
            no_go, more = load_area(path, "--no-go")
            parts = no_go["coordinates"] if no_go["type"] == "MultiPolygon" else [no_go["coordinates"]]
            zones.extend({"type": "Polygon", "coordinates": part} for part in parts)
            zones.extend(more)
        spec = AreaSpec.parse(geometry, zones, args.area_heading)
        return SearchArea.laid(spec, cell_size_m, origin_alt_m=origin_alt_m)
    except SpecError as exc:
        raise CliError(str(exc)) from None
