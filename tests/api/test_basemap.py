"""``mars serve --basemap``: PMTiles by HTTP range (206), MBTiles by z/x/y with the TMS row flipped, XYZ
templates passed to the viewer, and a clear start-up error for a missing or wrong archive."""

from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

import httpx
import pytest
from fastapi import FastAPI
from PIL import Image

from api.basemap import BasemapError, install_basemap, open_basemap
from tests.api.basemap_tiles import FIELD, plain, write_mbtiles, write_pmtiles

BBOX = (8.544, 47.396, 8.548, 47.399)


@pytest.mark.anyio
async def test_pmtiles_is_served_by_range_and_described_to_the_viewer(tmp_path: Path) -> None:
    path = tmp_path / "map.pmtiles"
    assert write_pmtiles(path, BBOX, range(15, 18)) > 3
    bm = open_basemap(str(path))
    assert (bm.kind, bm.tile_format, bm.minzoom, bm.maxzoom) == ("pmtiles", "png", 15, 17)
    app = FastAPI()
    install_basemap(app, bm)
    async with httpx.AsyncClient(transport=httpx.ASGITransport(app=app), base_url="http://mars.test") as c:
        cfg = (await c.get("/api/v1/basemap")).json()
        assert cfg["kind"] == "pmtiles" and cfg["url"] == "/basemap/map.pmtiles"
        r = await c.get("/basemap/map.pmtiles", headers={"Range": "bytes=0-126"})
        assert r.status_code == 206 and len(r.content) == 127 and r.content.startswith(b"PMTiles\x03")
        size = path.stat().st_size
        assert r.headers["content-range"] == f"bytes 0-126/{size}" and r.headers["accept-ranges"] == "bytes"
        tail = await c.get("/basemap/map.pmtiles", headers={"Range": "bytes=-10"})
        assert tail.status_code == 206 and tail.content == path.read_bytes()[-10:]
        bad = await c.get("/basemap/map.pmtiles", headers={"Range": f"bytes={size}-"})
        assert bad.status_code == 416


@pytest.mark.anyio
async def test_mbtiles_rows_are_flipped_from_tms(tmp_path: Path) -> None:
    red = io.BytesIO()
    Image.new("RGB", (256, 256), (255, 0, 0)).save(red, "PNG")
    path = tmp_path / "map.mbtiles"
    write_mbtiles(path, {(3, 4, 1): plain(3, 4, 1), (3, 4, 6): red.getvalue()})
    app = FastAPI()
    install_basemap(app, open_basemap(str(path)))
    async with httpx.AsyncClient(transport=httpx.ASGITransport(app=app), base_url="http://mars.test") as c:
        north = await c.get("/basemap/tiles/3/4/1")
        assert north.status_code == 200 and north.headers["content-type"] == "image/png"
        assert Image.open(io.BytesIO(north.content)).getpixel((128, 128)) == FIELD
        south = await c.get("/basemap/tiles/3/4/6")
        assert Image.open(io.BytesIO(south.content)).getpixel((128, 128)) == (255, 0, 0)
        assert (await c.get("/basemap/tiles/3/4/2")).status_code == 404
        assert (await c.get("/basemap/tiles/3/9/1")).status_code == 404


def test_xyz_templates_and_bad_archives(tmp_path: Path) -> None:
    assert open_basemap("https://tile.example/{z}/{x}/{y}.png").viewer_config()["url"] == \
        "https://tile.example/{z}/{x}/{y}.png"
    with pytest.raises(BasemapError, match="needs"):
        open_basemap("https://tile.example/tiles.png")
    with pytest.raises(BasemapError, match="no such file"):
        open_basemap(str(tmp_path / "missing.pmtiles"))
    (tmp_path / "junk.pmtiles").write_bytes(b"not an archive at all")
    with pytest.raises(BasemapError, match="neither a PMTiles nor an MBTiles"):
        open_basemap(str(tmp_path / "junk.pmtiles"))
    vector = tmp_path / "v.mbtiles"
    write_mbtiles(vector, {(0, 0, 0): b"\x1a\x00"}, fmt="pbf")
    with pytest.raises(BasemapError, match="not an image"):
        open_basemap(str(vector))


def test_mars_serve_refuses_a_bad_basemap_at_start_up(tmp_path: Path) -> None:
    (tmp_path / "junk.mbtiles").write_bytes(b"SQLite format 3\x00" + b"\x00" * 200)
    proc = subprocess.run([sys.executable, "-m", "mars", "serve", "--port", "0", "--db", str(tmp_path / "m.db"),
                           "--basemap", str(tmp_path / "junk.mbtiles")], capture_output=True, text=True,
                          timeout=60, check=False)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1].startswith("mars serve: error: --basemap")
