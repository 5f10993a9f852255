"""`/xr` is served by the app itself: the page, its scripts and the three.js build that `make assets` put into the
package (nothing from a CDN), and the walking rules pass under node's test runner."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import httpx
import pytest

from api.app import STATIC_DIR, create_app
from api.settings import Settings

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def anyio_backend() -> str:
    return "asyncio"


@pytest.mark.anyio
async def test_xr_serves_the_page_its_modules_and_the_packaged_three(tmp_path: Path) -> None:
    app = create_app(Settings(operator_token="op-token-1", viewer_token="view-token-1", db_path=tmp_path / "m.db"))
    transport = httpx.ASGITransport(app=app)
    async with app.router.lifespan_context(app), httpx.AsyncClient(transport=transport, base_url="http://t") as c:
        r = await c.get("/xr?mission=m-1&token=t")
        assert r.status_code in (301, 307) and r.headers["location"].endswith("/xr/?mission=m-1&token=t")
        page = await c.get("/xr/")
        assert page.status_code == 200 and "MARS headset" in page.text
        scripts = set(re.findall(r'src="([^"]+)"', page.text))
        assert scripts == {"main.js"}
        main = (await c.get("/xr/main.js")).text
        modules = set(re.findall(r'from "\./([^"]+)"', main))
        assert modules >= {"stream.js", "scene.js", "hud.js", "placement.js", "walk.js", "actions.js"}
        for name in modules:
            assert (await c.get(f"/xr/{name}")).status_code == 200, name
        assert 'from "../vendor/three/three.module.js"' in main
        three = await c.get("/vendor/three/three.module.js")
        assert three.status_code == 200 and "three.core.js" in three.text
        assert (await c.get("/vendor/three/three.core.js")).status_code == 200
    for path in (STATIC_DIR / "xr").glob("*"):  # nothing loaded from outside the served package
        assert not re.search(r'(from|import|src=|href=)\s*\(?["\'](https?:)?//', path.read_text()), path


def test_the_walking_rules_under_node() -> None:
    node = shutil.which("node")
    assert node, "node (Node.js) is needed: `make assets` installs the npm packages with it"
    proc = subprocess.run([node, "--test", "tests/xr/"], cwd=ROOT, capture_output=True, text=True, timeout=60,
                          check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert re.search(r"^# pass [1-9]", proc.stdout, re.MULTILINE) and re.search(r"^# fail 0$", proc.stdout, re.MULTILINE)
