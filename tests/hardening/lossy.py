"""A ``mars demo`` round with the link engineer's lossy UDP proxy between the service and the simulated fleet.

:class:`ProxiedRound` is :class:`mars.commands.demo.DemoRun` (same fleet, service, adapter, uvicorn server and
simulated person) except that the vehicle adapter reaches the fleet through a :class:`LossyProxy`, and every
reading a simulated vehicle produces is recorded as ``(system id, seq, row, col, present)``: the sim's own
record of what it sent, to compare with the store.
"""

from __future__ import annotations

import asyncio
from typing import Any, Self

from mars.commands.demo import DemoOptions, DemoRun
from sim_vehicle.sensor import Reading as SimReading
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

    async def __aenter__(self) -> Self:
        import uvicorn

        from api.app import create_app
        from api.service import MissionService
        from api.vehicles import VehicleAdapter, install_turn_route
        from mars.commands.demo import _bind
        from mission import EventStore
        from sim_vehicle import SimFleet

        opts = self.opts
        sock = _bind(0)
        self.fleet = SimFleet(self.scenario, "udpin://127.0.0.1:0", opts.drones, speedup=opts.speedup, seed=opts.seed)
        await self.fleet.start()
        for sid, vehicle in self.fleet.vehicles.items():
            self._record(sid, vehicle)
        self.proxy = LossyProxy(("127.0.0.1", self.fleet.port), up=self.up, down=self.down, rng=self.proxy_seed,
                                max_lifetime_s=self.max_lifetime_s).start()
        self.store = EventStore(self.db_path)
        self.service = MissionService(self.store, queue_size=self.settings.ws_queue_size,
                                      history=self.settings.ws_history, drone_source="vehicles")
        leg_timeout_s = opts.leg_timeout_s or max(10.0, 600.0 / opts.speedup)
        self.adapter = VehicleAdapter(self.service, [f"udpout://127.0.0.1:{self.proxy.port}"],
                                      leg_timeout_s=leg_timeout_s, takeoff_timeout_s=max(10.0, 300.0 / opts.speedup))
        app = create_app(self.settings, service=self.service, extensions=[lambda _svc: self.adapter])
        app.state.vehicle_adapter = self.adapter
        install_turn_route(app)
        self.server = uvicorn.Server(uvicorn.Config(app, log_level="warning", lifespan="on"))
        self.server.install_signal_handlers = lambda: None
        self._server_task = asyncio.create_task(self.server.serve(sockets=[sock]), name="hardening-http")
        self.base_url = f"http://127.0.0.1:{sock.getsockname()[1]}"
        for _ in range(1000):
            if self.server.started or self._server_task.done():
                break
            await asyncio.sleep(0.01)
        if not self.server.started:
            await self.__aexit__()
            raise RuntimeError("the HTTP server did not start")
        return self

    async def __aexit__(self, *exc: object) -> None:
        await super().__aexit__(*exc)
        if self.proxy is not None:
            self.proxy.stop()

    def _record(self, sid: int, vehicle: Any) -> None:
        outbox = vehicle.detections
        add = outbox.add

        def recording_add(reading: SimReading, now_s: float) -> None:
            self.produced.append((sid, reading.seq, reading.row, reading.col, reading.present))
            add(reading, now_s)

        outbox.add = recording_add
