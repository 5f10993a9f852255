"""What the pure vehicle pieces return: messages and where they go."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from mavlink_io.dialect import mars as mavlink


@dataclass(frozen=True, slots=True)
class Peer:
    """Who sent a message: its MAVLink ids and an opaque transport address (e.g. ``(host, port)``)."""

    system_id: int
    component_id: int
    address: Any = None


@dataclass(frozen=True, slots=True)
class Out:
    """One message to send: to one peer's address, or (``to is None``) to every known peer."""

    msg: mavlink.MAVLink_message
    to: Peer | None = None
