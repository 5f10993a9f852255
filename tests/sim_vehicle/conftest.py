"""Shared helpers for the simulated-vehicle tests: a MAVSDK ground station against an in-process fleet."""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections.abc import AsyncIterator
from typing import Any

import pytest

from sim_vehicle import SimFleet


@pytest.fixture
def anyio_backend() -> str:
    return "asyncio"


@pytest.fixture(scope="session", autouse=True)
def _quiet_mavsdk() -> Any:
    """MAVSDK logs every discovery to stdout; keep warnings and errors only."""
    try:
        import mavsdk
    except ImportError:  # pragma: no cover
        yield
        return
    mavsdk.log_subscribe(lambda level, msg, file, line: level < mavsdk.LogLevel.WARN)
    yield
    with contextlib.suppress(Exception):
        mavsdk.log_unsubscribe()


@contextlib.asynccontextmanager
async def mavsdk_gcs(fleet: SimFleet, *, systems: int = 1, healthy: bool = True,
                     timeout_s: float = 15.0) -> AsyncIterator[tuple[Any, list[Any]]]:
    """A MAVSDK ground station connected to ``fleet``; yields ``(mavsdk, [system, ...])`` once ``systems``
    autopilots are discovered (and, with ``healthy``, report all-ok health including home)."""
    from mavsdk import ComponentType
    from mavsdk.asyncio import Configuration, Mavsdk
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as m:
        await m.add_any_connection(fleet.gcs_url())
        deadline = time.monotonic() + timeout_s
        found: list[Any] = []
        while time.monotonic() < deadline:
            found = [s for s in await m.get_systems() if await s.has_autopilot() and await s.is_connected()]
            if len(found) >= systems:
                break
            await asyncio.sleep(0.1)
        assert len(found) >= systems, f"MAVSDK discovered {len(found)} of {systems} vehicles"
        found.sort(key=lambda s: s._system.get_system_id())
        if healthy:
            for system in found:
                tel = TelemetryAsync(system)
                while True:
                    assert time.monotonic() < deadline, "vehicle never reported healthy"
                    if await tel.health_all_ok():
                        h = await tel.health()
                        if h.is_home_position_ok:
                            break
                    await asyncio.sleep(0.1)
        yield m, found


async def wait_for(predicate: Any, timeout_s: float, what: str, poll_s: float = 0.05) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        await asyncio.sleep(poll_s)
