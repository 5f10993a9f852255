"""The heatmap as a KMZ ground overlay (ATAK, Google Earth and CalTopo import it): the PNG of
:func:`api.heatmap.heatmap_png` without its legend, georeferenced by the grid's corners.

A grid at heading 0 gets a ``LatLonBox``; a turned grid a ``gx:LatLonQuad`` of its four corners (the box's
rotation would be only approximately the same on the ellipsoid).
"""

from __future__ import annotations

import io
import zipfile
from xml.sax.saxutils import escape

import numpy.typing as npt

from api.heatmap import heatmap_png
from mission.grid import Grid

IMAGE = "files/pmf.png"


def overlay_kml(grid: Grid, name: str) -> str:
    """The KML document of the overlay of ``grid`` (the image at :data:`IMAGE`)."""
    nw, ne, se, sw = grid.outline()  # corners clockwise from the origin: row 0 / col 0 first
    if grid.spec.heading_deg % 360 == 0:
        where = (f"<LatLonBox><north>{nw[0]!r}</north><south>{sw[0]!r}</south><east>{ne[1]!r}</east>"
                 f"<west>{nw[1]!r}</west><rotation>0</rotation></LatLonBox>")
    else:  # image corners counter-clockwise from its lower left: the grid's last row is the image's bottom
        quad = " ".join(f"{lon!r},{lat!r}" for lat, lon in (sw, se, ne, nw))
        where = f"<gx:LatLonQuad><coordinates>{quad}</coordinates></gx:LatLonQuad>"
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            '<kml xmlns="http://www.opengis.net/kml/2.2" xmlns:gx="http://www.google.com/kml/ext/2.2">'
            f"<Document><name>{escape(name)}</name><GroundOverlay><name>{escape(name)}</name>"
            f"<color>b4ffffff</color><Icon><href>{IMAGE}</href></Icon>{where}</GroundOverlay></Document></kml>")


def pmf_kmz(grid: Grid, pmf: npt.ArrayLike, *, name: str) -> bytes:
    """A KMZ (zip: ``doc.kml`` first, then the PNG) of the PMF of shape ``(rows, cols)`` over ``grid``."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as kmz:
        kmz.writestr("doc.kml", overlay_kml(grid, name))
        kmz.writestr(IMAGE, heatmap_png(pmf, legend=False))
    return buf.getvalue()
