"""The fleet's clock on a busy machine: sim time runs ``speedup`` times the wall clock, except that one tick never
simulates more than a few ticks' worth, so an overloaded machine slows the simulation instead of freezing it."""

from __future__ import annotations

import asyncio
import socket
import time

import pytest
from hypothesis import given
from hypothesis import strategies as st

from mavlink_io.dialect import mars as mavlink
from sim_vehicle import SimFleet
from sim_vehicle.clock import MAX_TICKS_CAUGHT_UP, sim_step
from tests.waiting import until


@given(st.floats(0.0, 100.0), st.floats(0.1, 1000.0), st.floats(0.001, 1.0))
def test_a_tick_simulates_the_wall_time_it_covers_up_to_a_few_ticks_worth(wall_dt: float, speedup: float,
                                                                          tick_s: float) -> None:
    step = sim_step(wall_dt, speedup, tick_s)
    assert 0.0 <= step <= MAX_TICKS_CAUGHT_UP * tick_s * speedup * (1 + 1e-12)
    if wall_dt <= MAX_TICKS_CAUGHT_UP * tick_s:
        assert step == pytest.approx(wall_dt * speedup)
    assert sim_step(wall_dt + 0.01, speedup, tick_s) >= step  # more wall time never simulates less
    assert sim_step(-wall_dt, speedup, tick_s) == 0.0  # a clock that stepped back simulates nothing


@pytest.mark.integration
def test_a_fleet_held_up_for_a_second_does_not_jump_a_hundred_seconds() -> None:
    async def main() -> tuple[float, float]:
        async with SimFleet(n=1, seed=3, speedup=100.0, tick_hz=50.0) as fleet:
            await until(lambda: fleet.status(1).sim_time_s > 1.0, "the vehicle to boot and its clock to run")
            tick = asyncio.Event()
            vehicle = fleet.vehicles[1]
            real_tick = vehicle.tick

            def counting(wall_s: float, sim_dt_s: float) -> list[object]:
                tick.set()
                return real_tick(wall_s, sim_dt_s)  # type: ignore[return-value]

            vehicle.tick = counting  # type: ignore[method-assign]
            await tick.wait()
            tick.clear()
            before = fleet.status(1).sim_time_s
            time.sleep(1.0)  # noqa: ASYNC251 -- on purpose: the event loop is held up for a second, no tick runs
            await tick.wait()  # the first tick after it
            after = fleet.status(1).sim_time_s
            return before, after

    before, after = asyncio.run(asyncio.wait_for(main(), 60))
    # before the cap this tick simulated the whole second at 100x (100 s), and a slower tick simulated more still
    # (the bound allows one more ordinary tick between the two reads)
    assert after - before <= (MAX_TICKS_CAUGHT_UP + 1) * 0.02 * 100.0 + 1e-6, (before, after)


@pytest.mark.integration
def test_a_fleet_behind_its_clock_reads_every_datagram_that_came_during_a_tick_before_the_next() -> None:
    """Next to two busy processes the soak's fleet ticked 8 times a second, each tick behind, and read one datagram
    a pass of its event loop (asyncio's datagram transport): the ground station's mission items and commands
    queued in the socket by the thousand, each answered minutes late, and the uploads failed."""
    requests = 20
    gcs = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    heartbeat = gcs.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(gcs)

    async def main() -> list[int]:
        async with SimFleet(n=1, seed=3, speedup=10.0, tick_hz=200.0) as fleet:
            await until(lambda: fleet.status(1).sim_time_s > 0.1, "the vehicle to boot and its clock to run")
            vehicle = fleet.vehicles[1]
            real_tick = vehicle.tick
            read_at_tick: list[int] = []  # datagrams the fleet had read when each tick began
            sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            done = asyncio.Event()

            def slow(wall_s: float, sim_dt_s: float) -> list[object]:
                read_at_tick.append(fleet.datagrams_in)
                if len(read_at_tick) == 1:  # the ground station's requests arrive while this tick runs
                    for _ in range(requests):
                        sender.sendto(heartbeat, fleet.address)
                if len(read_at_tick) >= requests + 3:
                    done.set()
                # every tick overruns its slot, so the fleet is always behind its clock (a loaded machine)
                time.sleep(2 * fleet.tick_s)  # on purpose: a slow tick holds the event loop
                return real_tick(wall_s, sim_dt_s)  # type: ignore[return-value]

            vehicle.tick = slow  # type: ignore[method-assign]
            try:
                await asyncio.wait_for(done.wait(), 30)
            finally:
                vehicle.tick = real_tick  # type: ignore[method-assign]
                sender.close()
            return [n - read_at_tick[0] for n in read_at_tick]

    read = asyncio.run(asyncio.wait_for(main(), 60))
    # one datagram a pass read them over 20 ticks; now the first pass after the tick reads them all (the bound
    # allows one more tick, in case the kernel had not queued the last of them yet)
    assert read[2] >= requests, read
