"""One vehicle's standing across missions (lost, rebooted, disarmed, released), sans-IO like
:mod:`api.vehicle_control`; the pilot (:mod:`api.vehicle_pilot`) keeps one per vehicle. Not
:class:`mission.VehicleStatus`, which is what a mission's log says of a vehicle (battery, link state)."""

from __future__ import annotations


class VehicleStanding:
    """One vehicle's standing, whatever mission it flies: ``interrupted`` (lost, rebooted or disarmed during a
    leg, at ``interrupted_at`` on the caller's clock, until the pilot's next attempt), ``unavailable`` (why it
    cannot fly legs now, until it reboots or reconnects), and its ``reboots`` and ``losses``."""

    def __init__(self) -> None:
        self.interrupted, self.interrupted_at = False, 0.0
        self.unavailable: str | None = None
        self.reboots = self.losses = 0

    def link(self, state: str, now_s: float) -> None:
        """Its link state (``LinkState`` values): a loss interrupts it, a reconnection frees it to fly again."""
        if state == "lost":
            self.losses += 1
            self._interrupt(now_s)
        elif state == "reconnected":
            self.unavailable = None

    def rebooted(self, now_s: float) -> None:
        self.reboots, self.unavailable = self.reboots + 1, None
        self._interrupt(now_s)

    def disarmed(self, now_s: float) -> None:
        """It disarmed during a leg (landed on its own, e.g. a failsafe): its flight starts over."""
        self._interrupt(now_s)

    def _interrupt(self, now_s: float) -> None:
        self.interrupted, self.interrupted_at = True, now_s

    def attempt(self) -> None:
        """The pilot starts an attempt at its leg (after waiting for it to be back)."""
        self.interrupted = False

    def release(self, reason: str) -> None:
        self.unavailable = reason
