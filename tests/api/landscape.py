"""A drawn landscape for the README screenshot: fields in a few greens, a road, woods and a pond (where the
mission's no-go zone is), rendered per tile in Web Mercator."""

from __future__ import annotations

import io
import math
from collections.abc import Callable
from typing import Any

from PIL import Image, ImageDraw, ImageFilter


def _world(lon: float, lat: float, z: int) -> tuple[float, float]:
    size = 256 * 2 ** z
    s = math.sin(math.radians(lat))
    return (lon + 180) / 360 * size, (0.5 - math.log((1 + s) / (1 - s)) / (4 * math.pi)) * size


def landscape_painter(pond: dict[str, Any]) -> Callable[[int, int, int], bytes]:
    ring = pond["coordinates"][0]
    lon0, lat0 = ring[0]

    def paint(z: int, x: int, y: int) -> bytes:
        img = Image.new("RGB", (256, 256), (120, 160, 80))
        d = ImageDraw.Draw(img)
        ox, oy = x * 256, y * 256
        m_px = 256 * 2 ** z / 40075016.7 / math.cos(math.radians(lat0))  # pixels per metre
        cx, cy = _world(lon0, lat0, z)
        for i in range(-12, 13):  # field strips 40 m wide, tilted, in alternating greens
            for j in range(-12, 13):
                colour = [(118, 158, 78), (140, 170, 90), (104, 146, 70), (150, 176, 104)][(i * 3 + j) % 4]
                u, v = cx + i * 40 * m_px - ox, cy + j * 30 * m_px - oy
                d.polygon([(u, v), (u + 40 * m_px, v + 4 * m_px), (u + 40 * m_px, v + 34 * m_px),
                           (u, v + 30 * m_px)], fill=colour)
        for k in range(40):  # woods in the north-east
            u = cx + (170 + (k * 37) % 90) * m_px - ox
            v = cy + (-60 + (k * 53) % 80) * m_px - oy
            r = (6 + k % 5) * m_px
            d.ellipse([u - r, v - r, u + r, v + r], fill=(52, 96, 48))
        road_y = cy + 115 * m_px - oy  # a road south of the area
        d.line([(-10, road_y - 40 * m_px), (266, road_y + 20 * m_px)], fill=(190, 184, 170), width=max(2, int(7 * m_px)))
        pts = [(_world(lo, la, z)[0] - ox, _world(lo, la, z)[1] - oy) for lo, la in ring]
        d.polygon(pts, fill=(64, 118, 170))  # the pond
        img = img.filter(ImageFilter.GaussianBlur(0.6))
        out = io.BytesIO()
        img.save(out, "PNG")
        return out.getvalue()

    return paint
