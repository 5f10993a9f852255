"""One vehicle's standing across missions (lost, rebooted, disarmed, released), sans-IO like
:mod:`api.vehicle_control`; the pilot (:mod:`api.vehicle_pilot`) keeps one per vehicle. Not
:class:`mission.VehicleStatus`, which is what a mission's log says of a vehicle (battery, link state)."""

from __future__ import annotations


class VehicleStanding:
    """One vehicle's standing, whatever mission it flies: ``interrupted`` (lost, rebooted or disarmed during a
    leg, at ``interrupted_at`` on the caller's clock, until the pilot's next attempt; ``cause`` says which of
    the three happened last), ``unavailable`` (why it cannot fly legs now, until it reboots or reconnects), and its
    ``reboots`` and ``losses``."""

    def __init__(self) -> None:
        self.interrupted, self.interrupted_at = False, 0.0
        self.cause: str | None = None  # "lost", "rebooted" or "disarmed": the last interruption's
        self.unavailable: str | None = None
        self.reboots = self.losses = 0

    def link(self, state: str, now_s: float) -> None:
        """Its link state (``LinkState`` values): a loss interrupts it, a reconnection frees it to fly again."""
        if state == "lost":
            self.losses += 1
            self._interrupt(now_s, "lost")
        elif state == "reconnected":
            self.unavailable = None

    def rebooted(self, now_s: float) -> None:
        self.reboots, self.unavailable = self.reboots + 1, None
        self._interrupt(now_s, "rebooted")

    def disarmed(self, now_s: float) -> None:
        """It disarmed during a leg (landed on its own, e.g. a failsafe): its flight starts over."""
        self._interrupt(now_s, "disarmed")

    def _interrupt(self, now_s: float, cause: str) -> None:
        if self.interrupted and self.cause != "lost":
            cause = self.cause or cause  # a reboot or disarm during an outage: the vehicle lost its flight
        self.interrupted, self.interrupted_at, self.cause = True, now_s, cause

    @property
    def only_lost(self) -> bool:
        """Interrupted by a link loss alone (no reboot or disarm since the last attempt): the vehicle may still
        hold and fly its mission."""
        return self.interrupted and self.cause == "lost"

    def attempt(self) -> None:
        """The pilot starts an attempt at its leg (after waiting for it to be back)."""
        self.interrupted = False

    def release(self, reason: str) -> None:
        self.unavailable = reason
