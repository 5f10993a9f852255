"""The viewer's offline base map: a PMTiles or MBTiles archive served by MARS itself, or an XYZ URL template.

- PMTiles (v3): the file is served at ``/basemap/map.pmtiles`` with HTTP range requests (``206 Partial
  Content``); the browser's pmtiles library reads the header, directories and tiles by range.
- MBTiles: tiles are served at ``/basemap/tiles/{z}/{x}/{y}`` from the SQLite file; MBTiles rows count from the
  south (TMS), so row ``2^z - 1 - y`` is read.
- ``http(s)://.../{z}/{x}/{y}...``: the viewer fetches tiles from there itself (where a network exists).

``GET /api/v1/basemap`` tells the viewer which one (``{"kind": "none"}`` without a base map). Archives are raster
(PNG, JPEG or WebP tiles). :func:`open_basemap` checks the archive at start-up and raises :class:`BasemapError`
naming what is wrong.
"""

from __future__ import annotations

import re
import sqlite3
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fastapi import APIRouter, FastAPI, HTTPException, Request
from fastapi.responses import Response
from starlette.routing import Mount

PMTILES_MAGIC = b"PMTiles"
#: PMTiles v3 tile types that are images (1 = MVT vector tiles, not drawable without a style).
_PMTILES_IMAGES = {2: "png", 3: "jpg", 4: "webp", 5: "avif"}
_MEDIA = {"png": "image/png", "jpg": "image/jpeg", "jpeg": "image/jpeg", "webp": "image/webp", "avif": "image/avif"}
_RANGE = re.compile(r"^bytes=(\d*)-(\d*)$")
MAX_RANGE_BYTES = 16 << 20


class BasemapError(ValueError):
    """A base map that cannot be served (missing file, wrong format, vector tiles, bad template)."""


@dataclass(frozen=True)
class Basemap:
    """What ``--basemap`` names: ``kind`` ``pmtiles``, ``mbtiles`` or ``xyz``."""

    kind: str
    source: str
    tile_format: str = "png"
    minzoom: int = 0
    maxzoom: int = 22
    attribution: str = ""
    bounds: tuple[float, float, float, float] | None = None
    _path: Path | None = field(default=None, repr=False)

    def viewer_config(self) -> dict[str, Any]:
        url = {"pmtiles": "/basemap/map.pmtiles", "mbtiles": "/basemap/tiles/{z}/{x}/{y}",
               "xyz": self.source}[self.kind]
        return {"kind": self.kind, "url": url, "minzoom": self.minzoom, "maxzoom": self.maxzoom,
                "attribution": self.attribution, "bounds": list(self.bounds) if self.bounds else None}


def open_basemap(spec: str) -> Basemap:
    """Check ``spec`` (a .pmtiles or .mbtiles file, or an XYZ template URL) and describe it."""
    if spec.startswith(("http://", "https://")):
        if not all(k in spec for k in ("{z}", "{x}", "{y}")):
            raise BasemapError(f"--basemap {spec}: an XYZ URL template needs {{z}}, {{x}} and {{y}}")
        return Basemap(kind="xyz", source=spec)
    path = Path(spec)
    if not path.is_file():
        raise BasemapError(f"--basemap {spec}: no such file (give a .pmtiles or .mbtiles archive, or an "
                           "http(s) XYZ URL template)")
    with path.open("rb") as f:
        head = f.read(127)
    if head.startswith(PMTILES_MAGIC):
        return _pmtiles(spec, path, head)
    if head.startswith(b"SQLite format 3\x00"):
        return _mbtiles(spec, path)
    raise BasemapError(f"--basemap {spec}: neither a PMTiles nor an MBTiles archive")


def _pmtiles(spec: str, path: Path, head: bytes) -> Basemap:
    if len(head) < 127 or head[7] != 3:
        raise BasemapError(f"--basemap {spec}: only PMTiles version 3 is supported")
    tile_type = head[99]
    if tile_type not in _PMTILES_IMAGES:
        raise BasemapError(f"--basemap {spec}: its tiles are not images (PMTiles tile type {tile_type}; vector "
                           "tiles need a style MARS does not ship)")

    def e7(offset: int) -> float:
        return int.from_bytes(head[offset:offset + 4], "little", signed=True) / 1e7

    bounds = (e7(102), e7(106), e7(110), e7(114))  # min lon, min lat, max lon, max lat
    return Basemap(kind="pmtiles", source=spec, tile_format=_PMTILES_IMAGES[tile_type], minzoom=head[100],
                   maxzoom=head[101], bounds=bounds, _path=path)


def _mbtiles(spec: str, path: Path) -> Basemap:
    try:
        with sqlite3.connect(f"file:{path}?mode=ro", uri=True) as db:
            meta = dict(db.execute("SELECT name, value FROM metadata").fetchall())
            zooms = db.execute("SELECT MIN(zoom_level), MAX(zoom_level) FROM tiles").fetchone()
    except sqlite3.Error as exc:
        raise BasemapError(f"--basemap {spec}: not a readable MBTiles file ({exc})") from None
    fmt = str(meta.get("format", "png")).lower()
    if fmt not in _MEDIA:
        raise BasemapError(f"--basemap {spec}: tile format {fmt!r} is not an image (vector MBTiles need a style "
                           "MARS does not ship)")
    if zooms is None or zooms[0] is None:
        raise BasemapError(f"--basemap {spec}: the MBTiles file has no tiles")
    bounds = None
    if meta.get("bounds"):
        try:
            b = [float(v) for v in str(meta["bounds"]).split(",")]
            bounds = (b[0], b[1], b[2], b[3])
        except (ValueError, IndexError):
            bounds = None
    return Basemap(kind="mbtiles", source=spec, tile_format=fmt, minzoom=int(zooms[0]), maxzoom=int(zooms[1]),
                   attribution=str(meta.get("attribution", "")), bounds=bounds, _path=path)


def _byte_range(header: str | None, size: int) -> tuple[int, int] | None:
    """``(start, end)`` inclusive of one ``bytes=`` range, or None for the whole file; 416 when unsatisfiable."""
    if not header:
        return None
    m = _RANGE.match(header.strip())
    if m is None or (not m.group(1) and not m.group(2)):
        raise HTTPException(416, "only one bytes=START-END range is supported", {"Content-Range": f"bytes */{size}"})
    if m.group(1):
        start = int(m.group(1))
        end = min(int(m.group(2)), size - 1) if m.group(2) else size - 1
    else:
        start, end = max(0, size - int(m.group(2))), size - 1
    if start >= size or end < start or end - start + 1 > MAX_RANGE_BYTES:
        raise HTTPException(416, "range not satisfiable", {"Content-Range": f"bytes */{size}"})
    return start, end


def router(basemap: Basemap | None) -> APIRouter:
    r = APIRouter(tags=["basemap"])

    @r.get("/api/v1/basemap", summary="The viewer's base map: pmtiles, mbtiles, xyz or none")
    async def config() -> dict[str, Any]:
        return basemap.viewer_config() if basemap is not None else {"kind": "none"}

    if basemap is not None and basemap.kind == "pmtiles":
        path = basemap._path
        assert path is not None

        @r.get("/basemap/map.pmtiles", include_in_schema=False)
        async def pmtiles(request: Request) -> Response:
            size = path.stat().st_size
            span = _byte_range(request.headers.get("range"), size)
            headers = {"Accept-Ranges": "bytes", "Cache-Control": "public, max-age=3600"}
            if span is None:
                return Response(path.read_bytes(), media_type="application/octet-stream", headers=headers)
            start, end = span
            with path.open("rb") as f:
                f.seek(start)
                data = f.read(end - start + 1)
            headers["Content-Range"] = f"bytes {start}-{end}/{size}"
            return Response(data, status_code=206, media_type="application/octet-stream", headers=headers)

    if basemap is not None and basemap.kind == "mbtiles":
        db_path = basemap._path
        media = _MEDIA[basemap.tile_format]

        @r.get("/basemap/tiles/{z}/{x}/{y}", include_in_schema=False)
        async def tile(z: int, x: int, y: int) -> Response:
            if not (0 <= z <= 30 and 0 <= x < 1 << z and 0 <= y < 1 << z):
                raise HTTPException(404, "no such tile")
            with sqlite3.connect(f"file:{db_path}?mode=ro", uri=True) as db:
                row = db.execute("SELECT tile_data FROM tiles WHERE zoom_level=? AND tile_column=? AND tile_row=?",
                                 (z, x, (1 << z) - 1 - y)).fetchone()  # TMS: rows count from the south
            if row is None:
                raise HTTPException(404, "no such tile")
            return Response(bytes(row[0]), media_type=media, headers={"Cache-Control": "public, max-age=3600"})

    return r


def install_basemap(app: FastAPI, basemap: Basemap | None) -> None:
    """Serve ``basemap`` (and its config route) ahead of the viewer's catch-all static mount."""
    app.include_router(router(basemap))
    routes = app.router.routes
    for mount in [r for r in routes if isinstance(r, Mount)]:
        routes.remove(mount)
        routes.append(mount)
