"""A ``mars demo`` round with the link engineer's lossy UDP proxy between the service and the simulated fleet.

:class:`ProxiedRound` is :class:`mars.demo_run.DemoRun` (same fleet, composition root, adapter, uvicorn
server and simulated person) except that the vehicle adapter reaches the fleet through a :class:`LossyProxy`
with the spec's default transfer timeouts, and every
reading a simulated vehicle produces is recorded as ``(system id, seq, row, col, present)``: the sim's own
record of what it sent, to compare with the store.
"""

from __future__ import annotations

from typing import Any

from mars.demo_run import DemoOptions, DemoRun
from sim_vehicle.sensor import SensorReading
from tests.mavlink_io.lossy_proxy import Faults, LossyProxy

Produced = tuple[int, int, int, int, bool]


class ProxiedRound(DemoRun):
    def __init__(self, opts: DemoOptions, *, up: Faults, down: Faults, proxy_seed: int,
                 max_lifetime_s: float = 120.0) -> None:
        super().__init__(opts)
        self.up, self.down, self.proxy_seed = up, down, proxy_seed
        self.max_lifetime_s = max_lifetime_s
        self.proxy: LossyProxy | None = None
        self.produced: list[Produced] = []

    async def vehicle_urls(self) -> list[str]:
        """The fleet, behind the lossy proxy; every reading the vehicles make is recorded first."""
        for sid, vehicle in self.fleet.vehicles.items():
            self._record(sid, vehicle)
        self.proxy = LossyProxy(("127.0.0.1", self.fleet.port), up=self.up, down=self.down, rng=self.proxy_seed,
                                max_lifetime_s=self.max_lifetime_s).start()
        return [f"udpout://127.0.0.1:{self.proxy.port}"]

    def vehicle_options(self) -> dict[str, Any]:
        """The adapter's default transfer and command timeouts (the MAVLink spec's): loss needs them."""
        opts = self.opts
        return {"leg_timeout_s": opts.leg_timeout_s or max(10.0, 600.0 / opts.speedup),
                "takeoff_timeout_s": max(10.0, 300.0 / opts.speedup)}

    async def __aexit__(self, *exc: object) -> None:
        await super().__aexit__(*exc)
        if self.proxy is not None:
            self.proxy.stop()

    def _record(self, sid: int, vehicle: Any) -> None:
        outbox = vehicle.detections
        add = outbox.add

        def recording_add(reading: SensorReading, now_s: float) -> None:
            self.produced.append((sid, reading.seq, reading.row, reading.col, reading.present))
            add(reading, now_s)

        outbox.add = recording_add
