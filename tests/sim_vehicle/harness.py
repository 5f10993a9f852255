"""Drive one SimVehicle without sockets: messages in, messages out, a fake wall clock."""

from __future__ import annotations

from typing import Any

from mavlink_io import codec
from mavlink_io.dialect import mars as mavlink
from sim_vehicle.outbox import Out, Peer
from sim_vehicle.vehicle import SimVehicle

GCS_SYS, GCS_COMP = 245, 190


class Harness:
    """A ground station (245/190 at address "gcs") talking to one vehicle; ``speedup`` scales sim time."""

    def __init__(self, vehicle: SimVehicle, *, speedup: float = 1.0, address: Any = "gcs",
                 system_id: int = GCS_SYS, component_id: int = GCS_COMP) -> None:
        self.v = vehicle
        self.gcs = codec.Codec(system_id, component_id)
        self.mav = self.gcs.mav
        self.peer = Peer(system_id, component_id, address)
        self.wall_s = 0.0
        self.speedup = speedup
        self.out: list[Out] = []

    def wire(self, msg: mavlink.MAVLink_message) -> mavlink.MAVLink_message:
        """The message as the vehicle would receive it (packed, then parsed: header ids filled in)."""
        [parsed] = codec.Codec.parse(self.gcs.pack(msg))
        return parsed

    def send(self, msg: mavlink.MAVLink_message) -> list[Out]:
        parsed = self.wire(msg)
        if not self.v.accepts(parsed):
            return []
        outs = self.v.handle(parsed, self.peer, self.wall_s)
        self.out.extend(outs)
        return outs

    def command(self, command: int, *params: float, confirmation: int = 0) -> list[Out]:
        p = list(params) + [0.0] * (7 - len(params))
        return self.send(self.mav.command_long_encode(self.v.system_id, 1, command, confirmation, *p))

    def ack_result(self, outs: list[Out], command: int) -> int:
        acks = [o.msg for o in outs if o.msg.get_type() == "COMMAND_ACK" and o.msg.command == command]
        assert len(acks) == 1, f"expected one COMMAND_ACK for {command}, got {acks}"
        return int(acks[0].result)

    def run(self, wall_s: float, *, dt_s: float = 0.02) -> list[Out]:
        """Advance the wall clock by ``wall_s`` in ticks of ``dt_s`` (sim time ``speedup`` times faster)."""
        collected: list[Out] = []
        steps = max(1, round(wall_s / dt_s))
        for _ in range(steps):
            self.wall_s += dt_s
            collected.extend(self.v.tick(self.wall_s, dt_s * self.speedup))
        self.out.extend(collected)
        return collected

    def run_until(self, predicate: Any, *, max_wall_s: float, dt_s: float = 0.02) -> list[Out]:
        collected: list[Out] = []
        t_end = self.wall_s + max_wall_s
        while not predicate():
            assert self.wall_s < t_end, "condition not reached in time"
            collected.extend(self.run(dt_s, dt_s=dt_s))
        return collected


def of_type(outs: list[Out], name: str) -> list[mavlink.MAVLink_message]:
    return [o.msg for o in outs if o.msg.get_type() == name]
