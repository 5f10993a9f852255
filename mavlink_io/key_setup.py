"""Provisioning a vehicle's signing key with ``SETUP_SIGNING`` (MAVLink has no acknowledgement for it).

:func:`setup_signing` sends the key and the current signing timestamp, switches our own link to the key, and
resends until a heartbeat passes the new key's check: only then does the vehicle sign with it. Send it over a
link you trust (USB, or a radio in the workshop): ``SETUP_SIGNING`` itself carries the key in the clear, and a
vehicle that already holds a key takes a new one only in a frame signed with the old one.
"""

from __future__ import annotations

import asyncio

from mavlink_io.errors import TimeoutError_
from mavlink_io.link import AUTOPILOT_COMPONENT_ID, Link
from mavlink_io.signing import signing_timestamp


class SigningSetupError(TimeoutError_):
    def __init__(self, system_id: int, timeout_s: float) -> None:
        super().__init__(f"vehicle {system_id} sent no heartbeat signed with the new key within {timeout_s:g} s "
                         "(does it support MAVLink 2 signing? if it holds another key, pass that one as "
                         "--signing-key)")
        self.system_id = system_id


async def setup_signing(link: Link, system_id: int, key: bytes, *, timeout_s: float = 5.0,
                        resend_s: float = 0.5) -> None:
    """Give vehicle ``system_id`` the signing ``key`` and sign ``link`` with it; raises
    :class:`SigningSetupError` if no heartbeat signed with it comes back within ``timeout_s``."""
    loop = asyncio.get_running_loop()
    msg = link.codec.mav.setup_signing_encode(system_id, AUTOPILOT_COMPONENT_ID, list(key), signing_timestamp())
    link.send(msg, system_id=system_id)  # under the link's current key (or none)
    link.set_signing_key(key)
    switched = loop.time()
    deadline = switched + timeout_s
    while loop.time() < deadline:
        vehicle = link.vehicles.get(system_id)
        if vehicle is not None and vehicle.last_heartbeat_s > switched:
            return  # it passed the new key's check
        link.send(link.codec.mav.setup_signing_encode(system_id, AUTOPILOT_COMPONENT_ID, list(key),
                                                      signing_timestamp()), system_id=system_id)
        await asyncio.sleep(resend_s)
    raise SigningSetupError(system_id, timeout_s)
