"""The fleet's clock on a busy machine: sim time runs ``speedup`` times the wall clock, except that one tick never
simulates more than a few ticks' worth, so an overloaded machine slows the simulation instead of freezing it."""

from __future__ import annotations

import asyncio
import itertools
import time

import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim_vehicle import SimFleet
from sim_vehicle.clock import MAX_TICKS_CAUGHT_UP, REST_PER_TICK, next_tick_at, sim_step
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



@given(st.floats(0.0, 10.0), st.floats(0.0, 1.0), st.floats(0.0, 10.0))
def test_the_next_tick_waits_for_its_slot_and_after_a_long_tick_as_long_again(slot: float, busy: float,
                                                                             started: float) -> None:
    now = started + busy
    at = next_tick_at(slot, started, now)
    assert at >= slot  # never before its slot
    assert at >= now + REST_PER_TICK * busy - 1e-9  # and the loop gets as long as the tick took
    assert at == pytest.approx(max(slot, now + REST_PER_TICK * busy))  # no longer than that


@pytest.mark.integration
def test_a_fleet_behind_its_clock_leaves_its_event_loop_as_long_as_each_tick_took() -> None:
    """Next to two busy processes the soak's fleet ticked back to back, 8 ticks a second, and what shared its
    event loop (50 WebSocket clients, 60 short-lived ones connecting one after the other) got one pass a tick."""

    async def main() -> tuple[list[tuple[float, float]], list[int]]:
        async with SimFleet(n=1, seed=3, speedup=10.0, tick_hz=200.0) as fleet:
            await until(lambda: fleet.status(1).sim_time_s > 0.1, "the vehicle to boot and its clock to run")
            loop = asyncio.get_running_loop()
            vehicle = fleet.vehicles[1]
            real_tick = vehicle.tick
            ticks: list[tuple[float, float]] = []  # (start, end) of each tick, loop time
            passes_between: list[int] = []  # passes of another task between two ticks
            passes = 0
            done = asyncio.Event()

            def slow(wall_s: float, sim_dt_s: float) -> list[object]:
                nonlocal passes
                start = loop.time()
                if ticks:
                    passes_between.append(passes)
                passes = 0
                time.sleep(2 * fleet.tick_s)  # on purpose: every tick overruns its slot (a loaded machine)
                out = real_tick(wall_s, sim_dt_s)
                ticks.append((start, loop.time()))
                if len(ticks) >= 12:
                    done.set()
                return out  # type: ignore[no-any-return]

            async def other() -> None:  # another task on the loop: a client that wants to be served
                nonlocal passes
                while not done.is_set():
                    passes += 1
                    await asyncio.sleep(0)

            vehicle.tick = slow  # type: ignore[method-assign]
            try:
                await asyncio.wait_for(asyncio.gather(done.wait(), other()), 30)
            finally:
                vehicle.tick = real_tick  # type: ignore[method-assign]
            return ticks, passes_between

    ticks, passes_between = asyncio.run(asyncio.wait_for(main(), 60))
    for (start, end), (next_start, _) in itertools.pairwise(ticks[1:]):
        assert next_start - end >= (end - start) * REST_PER_TICK - 1e-3, ticks  # a rest as long as the tick
    assert min(passes_between[1:]) > 1, passes_between  # back to back, the other task got one pass a tick
