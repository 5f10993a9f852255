"""Test base maps built here: PNG tiles drawn with Pillow over a lon/lat box, written as PMTiles (with the
``pmtiles`` package) or MBTiles (sqlite3, rows flipped to TMS)."""

from __future__ import annotations

import io
import math
import sqlite3
from collections.abc import Callable, Iterator
from pathlib import Path

from PIL import Image, ImageDraw
from pmtiles.tile import Compression, TileType, zxy_to_tileid
from pmtiles.writer import Writer

#: The plain test colour of every tile pixel (a field green nothing else in the viewer uses).
FIELD = (46, 160, 67)
Painter = Callable[[int, int, int], bytes]


def tile_range(bbox: tuple[float, float, float, float], z: int) -> Iterator[tuple[int, int]]:
    """Tile ``(x, y)`` of zoom ``z`` covering ``bbox`` = (min lon, min lat, max lon, max lat)."""
    def xy(lon: float, lat: float) -> tuple[int, int]:
        n = 1 << z
        s = math.sin(math.radians(lat))
        return int((lon + 180) / 360 * n), int((0.5 - math.log((1 + s) / (1 - s)) / (4 * math.pi)) * n)

    x0, y0 = xy(bbox[0], bbox[3])
    x1, y1 = xy(bbox[2], bbox[1])
    for x in range(x0, x1 + 1):
        for y in range(y0, y1 + 1):
            yield x, y


def plain(z: int, x: int, y: int) -> bytes:
    """A solid FIELD tile with a thin darker border (so tile seams are visible to a person)."""
    img = Image.new("RGB", (256, 256), FIELD)
    ImageDraw.Draw(img).rectangle([0, 0, 255, 255], outline=(36, 130, 54))
    out = io.BytesIO()
    img.save(out, "PNG")
    return out.getvalue()


def write_pmtiles(path: Path, bbox: tuple[float, float, float, float], zooms: range,
                  painter: Painter = plain) -> int:
    """Write the tiles of ``bbox`` at ``zooms``; returns how many."""
    n = 0
    tiles = sorted((zxy_to_tileid(z, x, y), z, x, y) for z in zooms for x, y in tile_range(bbox, z))
    with path.open("wb") as f:
        w = Writer(f)
        for tid, z, x, y in tiles:
            w.write_tile(tid, painter(z, x, y))
            n += 1
        w.finalize({"tile_type": TileType.PNG, "tile_compression": Compression.NONE,
                    "min_lon_e7": int(bbox[0] * 1e7), "min_lat_e7": int(bbox[1] * 1e7),
                    "max_lon_e7": int(bbox[2] * 1e7), "max_lat_e7": int(bbox[3] * 1e7),
                    "center_zoom": zooms.start, "center_lon_e7": int((bbox[0] + bbox[2]) / 2 * 1e7),
                    "center_lat_e7": int((bbox[1] + bbox[3]) / 2 * 1e7)},
                   {"name": "test base map", "attribution": "drawn by the test"})
    return n


def write_mbtiles(path: Path, tiles: dict[tuple[int, int, int], bytes], fmt: str = "png") -> None:
    """``tiles`` by XYZ ``(z, x, y)``; stored with TMS rows as the MBTiles spec says."""
    with sqlite3.connect(path) as db:
        db.execute("CREATE TABLE metadata (name TEXT, value TEXT)")
        db.execute("CREATE TABLE tiles (zoom_level INTEGER, tile_column INTEGER, tile_row INTEGER, tile_data BLOB)")
        db.executemany("INSERT INTO metadata VALUES (?, ?)", [("name", "test"), ("format", fmt)])
        db.executemany("INSERT INTO tiles VALUES (?, ?, ?, ?)",
                       [(z, x, (1 << z) - 1 - y, data) for (z, x, y), data in tiles.items()])
