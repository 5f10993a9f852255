"""The headset page on an emulated Meta Quest 3: a real `mars serve`, Debian's Chromium driven by Playwright, and
Meta's WebXR emulator (the npm package `iwer`, pinned in package-lock.json) installed into the page.

Shared by the browser tests (tests/xr) and `mars bench xr`. The emulator is added by the test, not by the served
page: Playwright's init scripts load it into the page before the page's own scripts run, and install `new XRDevice(metaQuest3)` with `installRuntime({forceInstall: true})` (Chromium has a `navigator.xr` of
its own: without forceInstall the emulator would install nothing).
"""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = Path("/usr/bin/chromium")
IWER = ROOT / "node_modules" / "iwer" / "build" / "iwer.js"  # the UMD build: defines the global IWER
THREE = ROOT / "api" / "static" / "vendor" / "three" / "three.module.js"
ARGS = ["--headless", "--no-sandbox", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--no-first-run"]
EMULATE = """(() => { const device = new IWER.XRDevice(IWER.metaQuest3);
  device.installRuntime({ forceInstall: true }); window.xrDevice = device; })();"""


def missing() -> str | None:
    """Why the headset page cannot be emulated here (None when it can)."""
    if not CHROMIUM.exists():
        return f"needs {CHROMIUM} (Debian's chromium)"
    if not THREE.exists() or not IWER.exists():
        return "needs the npm packages: run `make assets` (npm ci)"
    try:
        import playwright  # noqa: F401
    except ImportError:
        return "needs the Python package playwright (pip install -e '.[dev]')"
    return None


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class MarsServe:
    """`mars serve` in its own process on a fixed loopback port (so a restart comes back at the same address)."""

    def __init__(self, db: Path, port: int, operator: str, viewer: str) -> None:
        self.db, self.port, self.operator, self.viewer = db, port, operator, viewer
        self.proc: subprocess.Popen[str] | None = None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start(self) -> MarsServe:
        env = {k: v for k, v in os.environ.items() if not k.startswith("MARS_")}
        env.update(MARS_OPERATOR_TOKEN=self.operator, MARS_VIEWER_TOKEN=self.viewer, MARS_WS_PING_S="1")
        self.proc = subprocess.Popen([sys.executable, "-m", "mars", "serve", "--port", str(self.port), "--db",
                                      str(self.db)], cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.PIPE, text=True)
        assert self.proc.stderr is not None
        deadline = time.monotonic() + 60
        while not re.search(r"listening on", self.proc.stderr.readline()):
            if time.monotonic() > deadline or self.proc.poll() is not None:
                raise RuntimeError(f"mars serve did not start (exit {self.proc.poll()})")
        with httpx.Client(base_url=self.url, timeout=5) as h:
            while True:
                try:
                    if h.get("/api/v1/health").status_code == 200:
                        return self
                except httpx.TransportError:
                    if time.monotonic() > deadline:
                        raise
                    time.sleep(0.05)

    def kill(self) -> None:
        """SIGKILL: the server dies without closing its sockets cleanly."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait(timeout=15)
        if self.proc is not None and self.proc.stderr is not None:
            self.proc.stderr.close()

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                pass
        self.kill()

    def http(self, token: str | None = None) -> httpx.Client:
        return httpx.Client(base_url=self.url, headers={"Authorization": f"Bearer {token or self.operator}"},
                            timeout=20)


@contextmanager
def browser() -> Iterator[Any]:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        try:
            yield b
        finally:
            b.close()


def headset_page(b: Any, url: str, *, emulate: bool = True, width: int = 960, height: int = 640) -> Any:
    """A page on ``url`` (the /xr/ page) with the emulated Quest 3 installed before the page's own script."""
    page = b.new_page(viewport={"width": width, "height": height})
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    page.errors = errors
    if emulate:  # init scripts run in every document before its own scripts
        page.add_init_script(path=str(IWER))
        page.add_init_script(EMULATE)
    page.goto(url)
    return page


def wait_frames(page: Any, n: int = 3, timeout_ms: int = 60000) -> None:
    """Until the page's XR frame loop ran ``n`` more frames (``timeout_ms`` bounds a hang, not a frame rate:
    software rendering on two loaded cores has run a 128 x 128 grid at under 3 frames a second)."""
    start = int(page.evaluate("window.marsXr.frameCount"))
    page.wait_for_function(f"window.marsXr.frameCount >= {start + n}", timeout=timeout_ms)


def enter_session(page: Any) -> None:
    page.wait_for_function("!document.getElementById('enter').disabled", timeout=20000)
    page.click("#enter")
    page.wait_for_function("window.marsXr.session !== null && window.marsXr.frameCount > 3", timeout=20000)


def set_head(page: Any, x: float, z: float, *, y: float = 1.6, pitch_deg: float = 0.0, yaw_deg: float = 0.0) -> None:
    """Put the emulated head at (x, y, z) of the floor frame, turned yaw (left, about +y) then pitched (down < 0)."""
    page.evaluate(
        """([x, y, z, pitch, yaw]) => {
            const d = window.xrDevice; d.position.set(x, y, z);
            const hy = yaw * Math.PI / 360, hp = pitch * Math.PI / 360;
            // q = q_yaw * q_pitch
            const [cy, sy, cp, sp] = [Math.cos(hy), Math.sin(hy), Math.cos(hp), Math.sin(hp)];
            d.quaternion.set(cy * sp, sy * cp, -sy * sp, cy * cp); }""",
        [x, y, z, pitch_deg, yaw_deg],
    )
    wait_frames(page)


def select(page: Any) -> None:
    """One press and release of the right controller's trigger: the session's `select`."""
    page.evaluate("window.xrDevice.controllers.right.updateButtonValue('trigger', 1)")
    wait_frames(page)
    page.evaluate("window.xrDevice.controllers.right.updateButtonValue('trigger', 0)")
    wait_frames(page)


def place_grid(page: Any, cell_m: float) -> None:
    """Ground placement as a person does it: select on the origin corner, then on the corner at the end of row 0
    (here: the floor frame's +x axis, so the grid's cell (r, c) spans x in [c, c+1) and z in [r, r+1) cells)."""
    set_head(page, 0.0, 0.0)
    select(page)
    set_head(page, 3 * cell_m, 0.0)
    select(page)
    page.wait_for_function("window.marsXr.placement.placed", timeout=10000)


def aim_at_cell(page: Any, row: int, col: int, *, height: float = 0.3) -> None:
    """Hold the right controller ``height`` metres above a cell's centre, pointing straight down."""
    page.evaluate(
        """([row, col, h]) => { const [x, y, z] = window.marsXr.cellWorld(row, col);
            const c = window.xrDevice.controllers.right; c.position.set(x, y + h, z);
            const a = -Math.PI / 4; c.quaternion.set(Math.sin(a), 0, 0, Math.cos(a)); }""",
        [row, col, height],
    )
    wait_frames(page)
