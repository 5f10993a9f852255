"""The descriptive guidance as pictures: a log-scaled heatmap PNG with a legend, and the PMF as GeoJSON.

Colour scale (paper section 4.2): dark purple for a low probability, bright yellow for a high one, interpolated on
a *logarithmic* scale so that the differences near 0 that decisions depend on stay visible. The scale is fixed
from :data:`P_MIN` to 1 (four decades), so one colour means the same probability on every turn and every client;
probabilities below :data:`P_MIN` (a cleared cell is exactly 0) take the darkest colour.

The stops are those of the perceptually uniform "viridis" map; the viewer gets the same stops from
``GET /api/v1/colormap``, so the browser and the PNG agree.
"""

from __future__ import annotations

import io
import math
from typing import Any

import numpy as np
import numpy.typing as npt
from PIL import Image, ImageDraw, ImageFont

from mission.grid import Grid

P_MIN = 1e-4
LEGEND_TITLE = "P(target), log scale"
#: (position in [0, 1], (r, g, b)) from dark purple to bright yellow.
STOPS: tuple[tuple[float, tuple[int, int, int]], ...] = (
    (0.000, (68, 1, 84)),
    (0.125, (72, 40, 120)),
    (0.250, (62, 73, 137)),
    (0.375, (49, 104, 142)),
    (0.500, (38, 130, 142)),
    (0.625, (31, 158, 137)),
    (0.750, (53, 183, 121)),
    (0.875, (110, 206, 88)),
    (1.000, (253, 231, 37)),
)


def colormap_spec() -> dict[str, Any]:
    """What a client needs to draw the same colours: the log range and the stops."""
    return {
        "scale": "log10",
        "p_min": P_MIN,
        "p_max": 1.0,
        "stops": [{"at": at, "rgb": list(rgb)} for at, rgb in STOPS],
        "ticks": [10.0**k for k in range(int(math.log10(P_MIN)), 1)],
    }


def log_position(p: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Position on the colour scale in [0, 1] of probabilities ``p`` (any shape): log10 from P_MIN to 1."""
    arr = np.clip(np.asarray(p, dtype=np.float64), P_MIN, 1.0)
    arr = np.where(np.isfinite(arr), arr, P_MIN)
    return (np.log10(arr) - math.log10(P_MIN)) / -math.log10(P_MIN)


def colours(p: npt.ArrayLike) -> npt.NDArray[np.uint8]:
    """RGB colours of probabilities ``p`` of shape S: an array of shape S + (3,), dtype uint8."""
    t = log_position(p)
    at = np.array([s[0] for s in STOPS])
    rgb = np.array([s[1] for s in STOPS], dtype=np.float64)
    out = np.stack([np.interp(t, at, rgb[:, k]) for k in range(3)], axis=-1)
    return np.rint(out).astype(np.uint8)


def _font(size: int) -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow without FreeType: the fixed bitmap font
        return ImageFont.load_default()


def _tick_label(p: float) -> str:
    return "1" if p >= 1 else f"{p:g}"


def heatmap_png(pmf: npt.ArrayLike, *, cell_px: int | None = None, legend: bool = True,
                walls: npt.ArrayLike | None = None) -> bytes:
    """PNG of a PMF of shape ``(rows, cols)`` (row 0 at the top), nearest-neighbour cells, with a colour bar;
    ``walls`` ``(rows, cols)`` (outside the search area, no-go) are hatched grey instead of coloured."""
    grid = np.asarray(pmf, dtype=np.float64)
    if grid.ndim != 2 or grid.size == 0:
        raise ValueError(f"pmf must have shape (rows, cols), got {grid.shape}")
    rows, cols = grid.shape
    if cell_px is None:
        cell_px = max(1, min(64, 640 // max(rows, cols)))
    img_cells = np.repeat(np.repeat(colours(grid), cell_px, axis=0), cell_px, axis=1)
    if cell_px >= 8:  # a thin darker line on each cell's north and west edge keeps equal neighbours apart
        img_cells[::cell_px, :, :] = (img_cells[::cell_px, :, :] * 0.7).astype(np.uint8)
        img_cells[:, ::cell_px, :] = (img_cells[:, ::cell_px, :] * 0.7).astype(np.uint8)
    if walls is not None:
        wall = np.repeat(np.repeat(np.asarray(walls, dtype=bool), cell_px, axis=0), cell_px, axis=1)
        yy, xx = np.indices(wall.shape)
        stripe = ((xx + yy) // max(2, cell_px // 6)) % 2 == 0
        img_cells[wall] = (40, 38, 46)
        img_cells[wall & stripe] = (150, 150, 160)
    heat = Image.fromarray(img_cells, "RGB")
    if not legend:
        return _png_bytes(heat)
    h = max(heat.height, 160)
    bar_w, pad, label_w = 18, 12, 64
    font = _font(11)
    x0 = heat.width + 2 * pad
    title_w = math.ceil(ImageDraw.Draw(Image.new("RGB", (1, 1))).textlength(LEGEND_TITLE, font=font))
    width = max(x0 + bar_w + pad + label_w, x0 - 2 + title_w + pad)  # the title is never cut off
    out = Image.new("RGB", (width, h + 2 * pad), (255, 255, 255))
    out.paste(heat, (pad, pad))
    draw = ImageDraw.Draw(out)
    bar_h = h - 2 * pad
    positions = np.linspace(1.0, 0.0, bar_h)
    at = np.array([s[0] for s in STOPS])
    rgb = np.array([s[1] for s in STOPS], dtype=np.float64)
    column = np.stack([np.interp(positions, at, rgb[:, k]) for k in range(3)], axis=-1).astype(np.uint8)
    bar = Image.fromarray(np.repeat(column[:, None, :], bar_w, axis=1), "RGB")
    top = pad + pad
    out.paste(bar, (x0, top))
    draw.rectangle((x0 - 1, top - 1, x0 + bar_w, top + bar_h), outline=(0, 0, 0))
    for tick in colormap_spec()["ticks"]:
        y = top + round((1.0 - float(log_position(tick))) * (bar_h - 1))
        draw.line((x0 + bar_w, y, x0 + bar_w + 4, y), fill=(0, 0, 0))
        draw.text((x0 + bar_w + 6, y - 6), _tick_label(tick), fill=(0, 0, 0), font=font)
    draw.text((x0 - 2, 2), LEGEND_TITLE, fill=(0, 0, 0), font=font)
    return _png_bytes(out)


def _png_bytes(img: Image.Image) -> bytes:
    buf = io.BytesIO()
    img.save(buf, format="PNG", optimize=False)
    return buf.getvalue()


def pmf_geojson(grid: Grid, pmf: npt.ArrayLike, walls: npt.ArrayLike | None = None) -> dict[str, Any]:
    """A GeoJSON FeatureCollection: one Polygon per cell (lon, lat order, closed ring) with ``row``, ``col``, ``p``
    and ``open`` (False on ``walls``: outside the search area or in a no-go zone).

    Rings run counter-clockwise (north-west, south-west, south-east, north-east), as RFC 7946 asks of exteriors.
    """
    values = np.asarray(pmf, dtype=np.float64)
    rows, cols = grid.shape
    if values.shape != (rows, cols):
        raise ValueError(f"pmf must have shape {(rows, cols)}, got {values.shape}")
    s = grid.cell_size_m
    vv, uu = np.indices((rows + 1, cols + 1), dtype=np.float64)
    lat, lon = grid.uv_to_latlon(uu * s, vv * s)  # corners, shape (rows + 1, cols + 1)
    shut = np.zeros((rows, cols), dtype=bool) if walls is None else np.asarray(walls, dtype=bool)
    features = []
    for r in range(rows):
        for c in range(cols):
            ring = [
                [float(lon[r, c]), float(lat[r, c])],
                [float(lon[r + 1, c]), float(lat[r + 1, c])],
                [float(lon[r + 1, c + 1]), float(lat[r + 1, c + 1])],
                [float(lon[r, c + 1]), float(lat[r, c + 1])],
                [float(lon[r, c]), float(lat[r, c])],
            ]
            features.append(
                {
                    "type": "Feature",
                    "geometry": {"type": "Polygon", "coordinates": [ring]},
                    "properties": {"row": r, "col": c, "p": float(values[r, c]), "open": not bool(shut[r, c])},
                }
            )
    return {"type": "FeatureCollection", "features": features}
