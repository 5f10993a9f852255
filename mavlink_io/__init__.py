"""MARS's MAVLink edge: the private dialect, wire<->domain codec, UDP link, mission and command protocol
clients, telemetry in, waypoints and mission files. See docs/mavlink.md.

The names below are imported lazily (on first use), so ``import mavlink_io.items`` stays cheap and nothing
heavy happens at import time.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "MissionItem": "mavlink_io.items",
    "MissionType": "mavlink_io.items",
    "missions_match": "mavlink_io.items",
    "parse_url": "mavlink_io.urls",
    "Link": "mavlink_io.link",
    "LinkState": "mavlink_io.link",
    "VehicleClient": "mavlink_io.client",
    "MavlinkClient": "mavlink_io.client",
    "connect": "mavlink_io.client",
    "TelemetryIn": "mavlink_io.telemetry",
    "MavlinkIoError": "mavlink_io.errors",
}

__all__ = ["Link", "LinkState", "MavlinkClient", "MavlinkIoError", "MissionItem", "MissionType", "TelemetryIn",
           "VehicleClient", "connect", "missions_match", "parse_url"]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'mavlink_io' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
