"""Fixtures of the hardening tests: the guidance app in-process, a live uvicorn server, tokens that are easy to spot.

The tokens are long random-looking strings on purpose: the log tests search every captured line for them.
"""

from __future__ import annotations

from collections.abc import AsyncIterator, Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from api.app import create_app
from api.settings import Settings
from tests.api.conftest import LiveServer
from tests.hardening.loop import LoopThread

OPERATOR = "op-hardening-7f3c9a1e5b2d"
VIEWER = "view-hardening-0c4e8d2a6f1b"
OP = {"Authorization": f"Bearer {OPERATOR}"}
VIEW = {"Authorization": f"Bearer {VIEWER}"}


def hardening_settings(db: Path, **changes: Any) -> Settings:
    return Settings(operator_token=OPERATOR, viewer_token=VIEWER, db_path=db, **changes)


@pytest.fixture
def anyio_backend() -> str:
    return "asyncio"


@pytest.fixture
async def client(tmp_path: Path) -> AsyncIterator[httpx.AsyncClient]:
    """The app in-process (its lifespan runs) with a study mission ``m1`` (simulated, seed 5) already created."""
    app = create_app(hardening_settings(tmp_path / "mars.db"))
    transport = httpx.ASGITransport(app=app)
    async with app.router.lifespan_context(app), httpx.AsyncClient(transport=transport, base_url="http://mars.test") as c:
        r = await c.post("/api/v1/missions", headers=OP, json={"mission_id": "m1", "simulation": {"seed": 5}})
        assert r.status_code == 201, r.text
        yield c


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    """A real uvicorn server on an ephemeral loopback port, shared by the tests of one module."""
    db = tmp_path_factory.mktemp("live") / "mars.db"
    server = LiveServer(hardening_settings(db, ws_ping_interval_s=0.5)).start()
    try:
        yield server
    finally:
        server.stop()


@pytest.fixture(scope="module")
def loop() -> Iterator[LoopThread]:
    """An asyncio loop on a background thread, for tests that drive the fleet and the service from sync code."""
    lt = LoopThread()
    try:
        yield lt
    finally:
        lt.close()
