"""Mission files: QGC ``.plan``, ``QGC WPL 110`` (``.waypoints``/``.txt``), GeoJSON and KML.

:func:`write_mission` and :func:`read_mission` choose the format by the file's extension (case-insensitive).
Every format can be written; ``.plan`` and WPL can also be read back into a
:class:`~mavlink_io.waypoints.MissionPlan`.
"""

from __future__ import annotations

from pathlib import Path

from mavlink_io.files.errors import MalformedFileError, MissionFileError, UnknownFormatError
from mavlink_io.files.geojson import write_geojson
from mavlink_io.files.kml import write_kml
from mavlink_io.files.plan import read_plan, write_plan
from mavlink_io.files.wpl import read_wpl_plan, write_wpl_plan
from mavlink_io.waypoints import MissionPlan

#: extension -> format name
FORMATS = {".plan": "plan", ".waypoints": "wpl", ".txt": "wpl", ".geojson": "geojson", ".kml": "kml"}
READABLE = (".plan", ".waypoints", ".txt")


def format_of(path: str | Path, *, readable: bool = False) -> str:
    ext = Path(path).suffix.lower()
    known = READABLE if readable else tuple(FORMATS)
    if ext not in known:
        if readable and ext in FORMATS:
            raise MissionFileError(path, f"{ext} files can be written but not read; read one of {', '.join(known)}")
        raise UnknownFormatError(path, ext, known)
    return FORMATS[ext]


def write_mission(path: str | Path, plan: MissionPlan) -> list[Path]:
    """Write ``plan`` in the format named by ``path``'s extension; returns every file written (a WPL mission
    also writes ``.fence``/``.rally`` sidecars)."""
    fmt = format_of(path)
    if fmt == "wpl":
        return write_wpl_plan(path, plan)
    {"plan": write_plan, "geojson": write_geojson, "kml": write_kml}[fmt](path, plan)
    return [Path(path)]


def read_mission(path: str | Path) -> MissionPlan:
    """Read a ``.plan`` or WPL file. Raises :class:`UnknownFormatError`, :class:`MalformedFileError` (naming the
    line or field) or :class:`MissionFileError` (missing or unreadable file)."""
    fmt = format_of(path, readable=True)
    try:
        return read_plan(path) if fmt == "plan" else read_wpl_plan(path)
    except FileNotFoundError:
        raise MissionFileError(path, "no such file") from None
    except (UnicodeDecodeError, IsADirectoryError, PermissionError) as exc:
        raise MissionFileError(path, f"cannot be read: {type(exc).__name__}") from None


__all__ = ["FORMATS", "MalformedFileError", "MissionFileError", "UnknownFormatError", "format_of", "read_mission",
           "write_mission"]
