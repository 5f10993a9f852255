"""Errors of the simulated vehicle.

Hierarchy::

    SimError
     +-- SimConfigError     an invalid fleet or vehicle configuration (``field`` names the culprit)
     +-- UnknownVehicleError a system id that the fleet does not host (``system_id``)
     +-- SimStateError      an operation in the wrong lifecycle state (``expected``/``got``)
"""

from __future__ import annotations


class SimError(Exception):
    """Base of every error raised by :mod:`sim_vehicle`."""


class SimConfigError(SimError, ValueError):
    """An invalid configuration value; ``field`` names it."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field


class UnknownVehicleError(SimError, KeyError):
    """The fleet hosts no vehicle with this system id."""

    def __init__(self, system_id: int) -> None:
        super().__init__(f"no simulated vehicle with system id {system_id}")
        self.system_id = system_id


class SimStateError(SimError, RuntimeError):
    """An operation that the current lifecycle state does not allow."""

    def __init__(self, expected: str, got: str) -> None:
        super().__init__(f"expected {expected}, got {got}")
        self.expected = expected
        self.got = got
