"""``mars plan``: a survey of a grid written as a mission file (.plan, WPL, GeoJSON or KML), with a summary."""

from __future__ import annotations

import argparse
import math
import re
import sys
from typing import Any

from mars.cli import CliError
from mars.commands._area import add_area_options, load_search_area
from mavlink_io.items import Cmd, Frame

FORMAT_NAMES = {"plan": "QGC plan", "wpl": "QGC WPL 110", "geojson": "GeoJSON", "kml": "KML"}


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "plan",
        help="plan a grid survey and write it as a mission file",
        description=(
            "Plan a drone survey over a grid of square cells and write it as a mission file: takeoff, cruise "
            "speed, one waypoint per cell centre, then RTL or land; with a fence around the grid and a rally "
            "point at home. The format follows the extension of -o: .plan (QGroundControl), .waypoints or .txt "
            "(QGC WPL 110, with .fence/.rally sidecars), .geojson, .kml."
        ),
        epilog="examples: mars plan --grid 9x5 --cell-size 4 --origin 47.3977,8.5456 --alt 12 --planner mars -o m.plan\n"
               "          mars plan --area search.kml --no-go pond.geojson --cell-size 10 -o survey.plan",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--grid", default="9x5", metavar="COLSxROWS", help="grid size, columns x rows (default 9x5)")
    p.add_argument("--cell-size", type=float, default=4.0, metavar="M", help="cell side in metres (default 4)")
    p.add_argument("--origin", default=None, metavar="LAT,LON",
                   help="WGS84 position of the outer corner of cell (0, 0) (the north-west corner at heading 0); "
                        "south or west: --origin -33.86,151.21 or --origin=-33.86,151.21")
    p.add_argument("--origin-alt", type=float, default=0.0, metavar="M",
                   help="ground altitude above mean sea level at the origin (default 0)")
    p.add_argument("--heading", type=float, default=0.0, metavar="DEG",
                   help="grid rotation, degrees clockwise from north (default 0)")
    p.add_argument("--alt", type=float, default=12.0, metavar="M", help="survey altitude above home (default 12)")
    p.add_argument("--speed", type=float, default=5.0, metavar="M/S", help="cruise ground speed (default 5)")
    p.add_argument("--planner", choices=("lawnmower", "mars"), default="lawnmower",
                   help="lawnmower: every cell row by row; mars: the MARS robot MDP on a uniform prior")
    p.add_argument("--start", default=None, metavar="ROW,COL",
                   help="first cell, under home (default 0,0; with --area the open cell nearest it)")
    p.add_argument("--cells", type=int, default=None, metavar="N", help="stop after N cells (default: all)")
    p.add_argument("--home", default=None, metavar="LAT,LON[,ALT]",
                   help="launch point (default: centre of the start cell at --origin-alt)")
    p.add_argument("--flavour", "--flavor", choices=("px4", "ardupilot"), default="px4",
                   help="autopilot layout; ardupilot puts home at seq 0 (default px4)")
    p.add_argument("--end", choices=("rtl", "land"), default="rtl", help="after the last cell (default rtl)")
    p.add_argument("--hold", type=float, default=1.0, metavar="S", help="hover time at each cell (default 1)")
    p.add_argument("--acceptance", type=float, default=None, metavar="M",
                   help="waypoint acceptance radius, under half a cell (default a quarter cell)")
    p.add_argument("--fence-margin", type=float, default=5.0, metavar="M",
                   help="fence distance outside the grid (default 5)")
    add_area_options(p)
    p.add_argument("--warn-distance", type=float, default=500.0, metavar="M",
                   help="warn when the first waypoint is farther than this from home (default 500)")
    p.add_argument("-o", "--output", required=True, metavar="FILE", help="file to write; format by extension")
    # Let "--origin -33.86,151.21" through: argparse takes a leading "-" for an option unless the whole word
    # looks like a negative number, and "-33.86,151.21" does not by its default pattern. (Private attribute:
    # without it the "--origin=-33.86,151.21" form still works, as the help says.)
    if hasattr(p, "_negative_number_matcher"):
        p._negative_number_matcher = re.compile(r"^-\d+$|^-\d*\.?\d+(,-?\d*\.?\d+)*$")
    p.set_defaults(func=run)


def _floats(text: str, option: str, counts: tuple[int, ...], what: str) -> list[float]:
    parts = [s.strip() for s in text.split(",")]
    try:
        values = [float(s) for s in parts]
    except ValueError:
        raise CliError(f"{option} must be {what}, got {text!r}") from None
    if len(values) not in counts or not all(math.isfinite(v) for v in values):
        raise CliError(f"{option} must be {what}, got {text!r}")
    return values


def parse_grid(text: str) -> tuple[int, int]:
    """``COLSxROWS`` -> ``(rows, cols)``."""
    parts = text.lower().split("x")
    try:
        cols, rows = (int(s) for s in parts)
    except ValueError:
        raise CliError(f"--grid must be COLSxROWS such as 9x5, got {text!r}") from None
    if cols < 1 or rows < 1:
        raise CliError(f"--grid needs at least one column and one row, got {text!r}")
    return rows, cols


def _parse_cell(text: str) -> tuple[int, int]:
    try:
        row, col = (int(s) for s in text.split(","))
    except ValueError:
        raise CliError(f"--start must be ROW,COL such as 0,0, got {text!r}") from None
    return row, col


def run(args: argparse.Namespace) -> int:
    from mavlink_io.files import MissionFileError, format_of, write_mission
    from mavlink_io.geofence import area_fence_items, fence_problem
    from mavlink_io.waypoints import Home, WaypointError, build_plan, summarize
    from mission.errors import SpecError
    from mission.grid import Grid, GridSpec, geodesic_distance_m
    from planner import PlannerError, coverage_path
    from planner.reach import unreachable

    try:
        fmt = format_of(args.output)
    except MissionFileError as exc:
        raise CliError(str(exc)) from None
    if args.cells is not None and args.cells < 1:
        raise CliError(f"--cells must be at least 1, got {args.cells}")
    if not math.isfinite(args.cell_size) or args.cell_size <= 0:
        raise CliError(f"--cell-size must be positive (metres), got {args.cell_size}")
    area = load_search_area(args, args.cell_size, args.origin_alt)
    if area is not None:
        if args.origin is not None:
            raise CliError("--origin and --area exclude each other: the grid is laid over the area")
        grid = Grid(area.grid)
        rows, cols = grid.shape
    else:
        if args.origin is None:
            raise CliError("give --origin LAT,LON (the grid's corner) or --area FILE (a polygon to survey)")
        rows, cols = parse_grid(args.grid)
        lat, lon = _floats(args.origin, "--origin", (2,), "LAT,LON")
        try:
            grid = Grid(GridSpec(rows=rows, cols=cols, cell_size_m=args.cell_size, origin_lat_deg=lat,
                                 origin_lon_deg=lon, origin_alt_m=args.origin_alt, heading_deg=args.heading))
        except SpecError as exc:
            raise CliError(_option_message(exc, _GRID_OPTIONS)) from None
    start = _parse_cell(args.start) if args.start is not None else _default_start(area)
    if not grid.contains(*start):
        raise CliError(f"--start {start[0]},{start[1]} is outside the grid of {rows} rows x {cols} columns")
    if area is not None and not area.walkable[start]:
        where = "in a no-go zone" if area.blocked[start] else "outside the area"
        raise CliError(f"--start {start[0]},{start[1]} is {where}")
    home = None
    if args.home is not None:
        h = _floats(args.home, "--home", (2, 3), "LAT,LON or LAT,LON,ALT")
        try:
            home = Home(h[0], h[1], h[2] if len(h) == 3 else args.origin_alt)
        except WaypointError as exc:
            raise CliError(f"--home: {exc}") from None
    limit = None if args.cells is None else args.cells - 1
    walls = area.walls if area is not None else None
    try:
        rest = coverage_path(grid.shape, start, method=args.planner, n_cells=limit,
                             walls=walls) if limit != 0 else []
    except PlannerError as exc:
        raise CliError(f"planner: {exc}") from None
    path = [start, *rest]
    fence = area_fence_items(area) if area is not None else None
    try:
        plan = build_plan(grid, path, alt_m=args.alt, speed_m_s=args.speed, home=home, flavour=args.flavour,
                          end=args.end, hold_s=args.hold, acceptance_m=args.acceptance,
                          fence_margin_m=args.fence_margin, fence=fence)
    except WaypointError as exc:
        raise CliError(_option_message(exc, _OPTIONS)) from None
    if fence is not None:
        track = [(plan.home.lat_deg, plan.home.lon_deg), *[(float(a), float(b)) for a, b in
                                                          (grid.cell_center(r, c) for r, c in path)]]
        problem = fence_problem(grid, fence, track)
        if problem is not None:
            raise CliError(f"the vehicle would refuse this mission: {problem}")
    try:
        written = write_mission(args.output, plan)
    except OSError as exc:
        raise CliError(f"cannot write {args.output}: {exc.strerror or exc}") from None
    except MissionFileError as exc:
        raise CliError(f"cannot write {args.output}: {exc}") from None
    s = summarize(plan)
    print(f"wrote {', '.join(str(p) for p in written)} ({FORMAT_NAMES[fmt]}, {plan.flavour.value})", file=sys.stderr)
    minutes, seconds = divmod(round(s.flight_time_s), 60)
    print(f"mission           {item_breakdown(plan.mission)}; fence {_plural(len(plan.fence), 'vertex', 'vertices')}; "
          f"rally {_plural(len(plan.rally), 'point')}")
    print(f"path length       {s.path_length_m:.1f} m")
    print(f"est. flight time  {s.flight_time_s:.0f} s ({minutes} min {seconds:02d} s)")
    first_lat, first_lon = (float(x) for x in grid.cell_center(*path[0]))
    print(f"home              {plan.home.lat_deg:.7f}, {plan.home.lon_deg:.7f} (lat, lon)")
    print(f"first waypoint    {first_lat:.7f}, {first_lon:.7f} (lat, lon), cell {path[0][0]},{path[0][1]}")
    if area is not None:
        cut = int(unreachable(area.walls, start).sum())
        print(f"area              {area.spec.area_m2:.0f} m2 (geodesic), grid {cols}x{rows} of {args.cell_size:g} m: "
              f"{int(area.walkable.sum())} open cells, {int((area.inside & area.blocked).sum())} in no-go zones")
        if cut:
            print(f"warning: {_plural(cut, 'open cell')} cannot be reached from the start (cut off by no-go "
                  "zones or the area's shape) and are not flown", file=sys.stderr)
    away = geodesic_distance_m(plan.home.lat_deg, plan.home.lon_deg, first_lat, first_lon)
    if away > args.warn_distance:
        print(f"warning: the first waypoint is {away:.0f} m from home (over --warn-distance {args.warn_distance:g} m); "
              "are latitude and longitude swapped?", file=sys.stderr)
    return 0


def _default_start(area: Any) -> tuple[int, int]:
    if area is None:
        return (0, 0)
    from mission.scenario import default_starts
    person, _ = default_starts(area.grid, 1, area)
    return person


_OPTIONS = {"alt_m": "--alt", "speed_m_s": "--speed", "hold_s": "--hold", "acceptance_m": "--acceptance",
            "fence_margin_m": "--fence-margin", "home": "--home", "path": "--start/--cells"}


_GRID_OPTIONS = {"rows": "--grid", "cols": "--grid", "cell_size_m": "--cell-size", "origin_lat_deg": "--origin",
                 "origin_lon_deg": "--origin", "origin_alt_m": "--origin-alt", "heading_deg": "--heading"}


_ITEM_NAMES: dict[int, str] = {Cmd.NAV_WAYPOINT: "waypoint", Cmd.NAV_TAKEOFF: "takeoff", Cmd.DO_CHANGE_SPEED: "speed",
                                               Cmd.NAV_RETURN_TO_LAUNCH: "RTL", Cmd.NAV_LAND: "land", Cmd.DO_SET_HOME: "home",
                               Cmd.NAV_LOITER_UNLIM: "loiter"}


def item_breakdown(items: Any) -> str:
    """``"48 items (45 waypoints + takeoff + speed + RTL)"``: the parts add up to the total.

    ArduPilot's item 0 (home, a ``NAV_WAYPOINT`` in the global frame) is named ``home``, not counted as a waypoint.
    """
    counts: dict[str, int] = {}
    for item in items:
        name = _ITEM_NAMES.get(int(item.command), f"command {int(item.command)}")
        if name == "waypoint" and int(item.seq) == 0 and int(item.frame) == Frame.GLOBAL:
            name = "home"
        counts[name] = counts.get(name, 0) + 1
    parts = [_plural(n, name) if name == "waypoint" else (name if n == 1 else f"{n} x {name}")
             for name, n in counts.items()]
    return f"{_plural(len(items), 'item')} ({' + '.join(parts)})"


def _plural(n: int, word: str, many: str | None = None) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {many or word + 's'}"


def _option_message(exc: Any, options: dict[str, str]) -> str:
    """A field error as the option the user typed: ``alt_m: must be ...`` -> ``--alt must be ...``."""
    option = options.get(getattr(exc, "field", ""), "")
    text = str(exc)
    field = getattr(exc, "field", "")
    if option and text.startswith(f"{field}: "):
        text = text[len(field) + 2:]
    return f"{option} {text}" if option else text
