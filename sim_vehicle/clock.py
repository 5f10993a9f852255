"""The simulated fleet's clock on a busy machine: how much sim time one tick may advance, and how often a vehicle
may resend in wall time, whatever the speedup (:class:`sim_vehicle.fleet.SimFleet` applies both)."""

from __future__ import annotations

#: An unacknowledged detection is resent at most this often in wall time, whatever the speedup (its back-off runs
#: on sim time: at 100x a vehicle resent each pending detection 25 times a wall second, and a service already
#: behind drowned in the resends of what it had not stored yet).
DETECTION_RESEND_WALL_S = 0.25

#: At most this many ticks' worth of wall time is simulated in one tick.
MAX_TICKS_CAUGHT_UP = 5

#: A fleet behind its clock waits at least this many times as long as its last tick took before the next one.
REST_PER_TICK = 1.0


def next_tick_at(slot_s: float, tick_started_s: float, now_s: float) -> float:
    """When the next tick starts: at its slot (``slot_s``, one tick after the last slot), but never sooner than
    :data:`REST_PER_TICK` times the last tick's length after it ended. A fleet on a machine too busy for its
    speedup ticked back to back and kept its event loop to itself: next to two busy processes the soak's 4
    vehicles at 100x left its 50 WebSocket clients and 60 short-lived ones one pass of the loop a tick (8 a
    second), and the short-lived ones could not connect and leave in two minutes. So the fleet takes at most half
    its loop; the simulation runs slower than asked instead (a tick simulates at most :func:`sim_step`'s cap)."""
    return max(slot_s, now_s + REST_PER_TICK * max(0.0, now_s - tick_started_s))


def sim_step(wall_dt_s: float, speedup: float, tick_s: float) -> float:
    """The sim time one tick advances after ``wall_dt_s`` of wall time: ``speedup`` times it, but never more than
    :data:`MAX_TICKS_CAUGHT_UP` ticks' worth. On a machine too busy for the speedup, the simulation then runs
    slower than asked instead of spiralling: a longer tick would simulate more, which takes longer still, until
    one tick holds the event loop for seconds (seen as a soak test whose 50 clients could not connect in two
    minutes, and a fleet that could not be stopped)."""
    return min(max(0.0, wall_dt_s), MAX_TICKS_CAUGHT_UP * tick_s) * speedup


__all__ = ["DETECTION_RESEND_WALL_S", "MAX_TICKS_CAUGHT_UP", "REST_PER_TICK", "next_tick_at", "sim_step"]
