"""The headset page's frame budget: JavaScript time of one XR frame on an emulated Meta Quest 3 (iwer, headless
Chromium), beside one frame of the 2D viewer on the same mission, same browser, same run.

An XR frame is the page's whole frame callback, timed with performance.now(): viewer pose, placement, walking
check, changed-cell texture writes when a `pmf` message came, the HUD fades, and three.js's render call (it
issues the GL commands; the GPU's own time is not in it). The 2D viewer's frame is its full redraw of the canvas
(what it does on every message). Both on the 9 x 5 study grid and on a 128 x 128 grid; frames with a PMF update
are counted apart (a detection POSTed, drawn on the next frame). A p99 is reported only from at least
``MIN_P99_SAMPLES`` frames (the default run times that many of each kind); a shorter run shows the maximum instead.
"""

from __future__ import annotations

import argparse
import secrets
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from bench.report import MIN_P99_SAMPLES
from bench._xrpage import (
    MarsServe,
    browser,
    enter_session,
    free_port,
    headset_page,
    missing,
    place_grid,
    set_head,
    wait_frames,
)

VIEWER_FRAMES_JS = """async (n) => { const v = window.marsViewer, out = [];
  for (let i = 0; i < n; i++) { const t0 = performance.now(); v.render(); out.push(performance.now() - t0);
    if (i % 20 === 19) await new Promise((r) => requestAnimationFrame(r)); }
  return out; }"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--frames", type=int, default=MIN_P99_SAMPLES,
                        help=f"frames timed per figure (default {MIN_P99_SAMPLES}: a p99 needs that many)")
    parser.add_argument("--updates", type=int, default=MIN_P99_SAMPLES,
                        help=f"detections posted per grid, one PMF update each (default {MIN_P99_SAMPLES})")


def _pct(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def _frames(n: int) -> str:
    return f"{n} frame" if n == 1 else f"{n} frames"


def _rows(figure: str, values: list[float], viewer: list[float]) -> list[dict[str, Any]]:
    """The median of ``values`` beside the 2D viewer's, then the p99 (both from >= ``MIN_P99_SAMPLES`` frames) or,
    from fewer, the maximum of each: the worst frame seen, not a percentile."""
    tail = "p99" if min(len(values), len(viewer)) >= MIN_P99_SAMPLES else "max"
    out = []
    for name in ("p50", tail):
        v, base = ((statistics.median(values), statistics.median(viewer)) if name == "p50" else
                   (_pct(values, 0.99), _pct(viewer, 0.99)) if name == "p99" else (max(values), max(viewer)))
        n = f" ({_frames(len(values))})" if name != "p50" else ""
        out.append({"figure": f"{figure}, {name}{n}", "value": v, "unit": "ms",
                    "baseline": f"2D viewer frame (full canvas redraw), same grid, {name} ({_frames(len(viewer))})",
                    "baseline_value": base, "ratio": v / base if base else None,
                    "goal": "< 11.1 ms (a 90 Hz frame)" if name != "p50" else None,
                    "met": bool(v < 11.1) if name != "p50" else None})
    return out


def _grid(server: MarsServe, b: Any, spec: dict[str, Any], frames: int, updates: int) -> dict[str, list[float]]:
    with server.http() as h:
        r = h.post("/api/v1/missions", json=spec)
        r.raise_for_status()
        mid = r.json()["mission_id"]
        grid = r.json()["grid"]
    rows, cols, size = grid["rows"], grid["cols"], grid["cell_size_m"]
    page = headset_page(b, f"{server.url}/xr/?mission={mid}&token={server.viewer}")
    try:
        enter_session(page)
        page.wait_for_function("window.marsXr.stream.state !== null", timeout=20000)
        place_grid(page, size)
        w, d = cols * size, rows * size
        set_head(page, w / 2, d / 2, y=max(w, d) * 0.6, pitch_deg=-90.0)
        wait_frames(page, 30)  # shaders compiled, textures uploaded
        wait_frames(page, frames, timeout_ms=frames * 200)
        idle = page.evaluate(f"""(() => {{ const x = window.marsXr, a = [];
            for (let i = 0; i < {frames}; i++) a.push(x.frames[(x.frameCount - 1 - i) % x.frames.length]);
            return a; }})()""")
        n0 = int(page.evaluate("window.marsXr.pmfFrames.length"))
        with server.http() as h:
            for i in range(updates):
                r_, c_ = (i * 7) % rows, (i * 3) % cols
                h.post(f"/api/v1/missions/{mid}/detections", json={"row": r_, "col": c_, "present": i % 2 == 0})
                page.wait_for_function(f"window.marsXr.pmfFrames.length > {n0 + i}", timeout=20000)
        upd = page.evaluate(f"window.marsXr.pmfFrames.slice({n0})")
    finally:
        page.close()
    view = b.new_page(viewport={"width": 1200, "height": 720})
    try:
        view.goto(f"{server.url}/?mission={mid}&token={server.viewer}")
        view.wait_for_function("document.getElementById('grid').dataset.heatmap === '1'", timeout=20000)
        view.evaluate(VIEWER_FRAMES_JS, 30)
        flat = view.evaluate(VIEWER_FRAMES_JS, frames)
    finally:
        view.close()
    return {"xr": idle, "xr_update": [u["ms"] for u in upd], "changed": [u["changed"] for u in upd], "viewer": flat}


def run(args: argparse.Namespace) -> dict[str, Any]:
    why = missing()
    if why:
        raise RuntimeError(f"bench xr {why}")
    frames, updates = (60, 4) if args.quick else (args.frames, args.updates)
    operator, viewer = secrets.token_urlsafe(12), secrets.token_urlsafe(12)
    grids: dict[str, dict[str, Any]] = {
        "9x5 study grid": {"simulation": {"seed": 5}},
        "128x128 grid": {"grid": {"rows": 128, "cols": 128, "cell_size_m": 1.0, "origin_lat_deg": 47.0,
                                  "origin_lon_deg": 8.0}, "simulation": {"seed": 5, "n_targets": 4},
                         "expected_targets": 4},
    }
    rows: list[dict[str, Any]] = []
    extra: dict[str, Any] = {"frames": frames, "updates": updates}
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        server = MarsServe(Path(tmp) / "bench.db", free_port(), operator, viewer).start()
        try:
            with browser() as b:
                for label, spec in grids.items():
                    m = _grid(server, b, spec, frames, updates)
                    for what, values in (("XR frame", m["xr"]), ("XR frame with a PMF update", m["xr_update"])):
                        rows += _rows(f"{what}, JS time, {label}", values, m["viewer"])
                    extra[label] = {"xr_frames": len(m["xr"]), "update_frames": len(m["xr_update"]),
                                    "cells_written_per_update_max": max(m["changed"]),
                                    "cells_written_per_update_median": statistics.median(m["changed"]),
                                    "xr_max_ms": max(m["xr"]), "viewer_frames": len(m["viewer"])}
        finally:
            server.stop()
    extra["wall_s"] = time.perf_counter() - t0
    extra["setup"] = ("headless Debian Chromium, iwer metaQuest3 (mono, 960x640), viewer token, head above the grid "
                      "looking down; performance.now() resolution in this browser is 0.1 ms")
    return {"name": "xr", "rows": rows, "extra": extra}
