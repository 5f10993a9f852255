"""Fixtures of the TAK tests: a service on a temporary store, the relay, a bridge attached to it."""

from __future__ import annotations

from collections.abc import AsyncIterator
from pathlib import Path

import pytest

from api.service import MissionService
from mission import EventStore


@pytest.fixture
def anyio_backend() -> str:
    return "asyncio"


@pytest.fixture
async def service(tmp_path: Path) -> AsyncIterator[MissionService]:
    store = EventStore(tmp_path / "mars.db")
    svc = MissionService(store)
    await svc.start()
    try:
        yield svc
    finally:
        await svc.stop()
        store.close()
