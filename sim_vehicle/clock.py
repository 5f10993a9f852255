"""The simulated fleet's clock on a busy machine: how much sim time one tick may advance, and how often a vehicle
may resend in wall time, whatever the speedup (:class:`sim_vehicle.fleet.SimFleet` applies both)."""

from __future__ import annotations

#: An unacknowledged detection is resent at most this often in wall time, whatever the speedup (its back-off runs
#: on sim time: at 100x a vehicle resent each pending detection 25 times a wall second, and a service already
#: behind drowned in the resends of what it had not stored yet).
DETECTION_RESEND_WALL_S = 0.25

#: At most this many ticks' worth of wall time is simulated in one tick.
MAX_TICKS_CAUGHT_UP = 5


def sim_step(wall_dt_s: float, speedup: float, tick_s: float) -> float:
    """The sim time one tick advances after ``wall_dt_s`` of wall time: ``speedup`` times it, but never more than
    :data:`MAX_TICKS_CAUGHT_UP` ticks' worth. On a machine too busy for the speedup, the simulation then runs
    slower than asked instead of spiralling: a longer tick would simulate more, which takes longer still, until
    one tick holds the event loop for seconds (seen as a soak test whose 50 clients could not connect in two
    minutes, and a fleet that could not be stopped)."""
    return min(max(0.0, wall_dt_s), MAX_TICKS_CAUGHT_UP * tick_s) * speedup


__all__ = ["DETECTION_RESEND_WALL_S", "MAX_TICKS_CAUGHT_UP", "sim_step"]
