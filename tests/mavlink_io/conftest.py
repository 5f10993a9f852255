"""Peers for the integration tests: MAVSDK's vehicle-side MissionRawServer on an ephemeral loopback port."""

from __future__ import annotations

import socket
import threading
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import pytest


def free_udp_port() -> int:
    """An ephemeral loopback port for peers that cannot bind port 0 themselves (MAVSDK)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


@dataclass
class MissionServerPeer:
    port: int
    server: Any
    incoming: list[list[Any]] = field(default_factory=list)
    cleared: list[int] = field(default_factory=list)
    got: threading.Event = field(default_factory=threading.Event)


@pytest.fixture
def mission_raw_server() -> Iterator[MissionServerPeer]:
    """A MAVSDK autopilot (system 1, component 1) with MissionRawServer, listening on udpin://127.0.0.1:PORT."""
    from mavsdk import ComponentType, Configuration, Mavsdk, log_subscribe
    from mavsdk.plugins.mission_raw_server.mission_raw_server import MissionRawServer

    log_subscribe(lambda level, message, file, line: True)  # keep MAVSDK's console log out of test output
    port = free_udp_port()
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT))
    assert int(mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")) == 0
    server = MissionRawServer(mavsdk.server_component())
    peer = MissionServerPeer(port, server)

    def on_mission(result: Any, plan: Any, _ud: Any) -> None:
        peer.incoming.append(list(plan.mission_items))
        peer.got.set()

    server.subscribe_incoming_mission(on_mission)
    server.subscribe_clear_all(lambda mission_type, _ud: peer.cleared.append(int(mission_type)))
    try:
        yield peer
    finally:
        server.destroy()
        mavsdk.destroy()
