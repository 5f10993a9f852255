"""A simulated MAVLink 2 multicopter fleet that MAVSDK and MAVProxy accept as real autopilots.

``SimFleet`` (asyncio, one UDP socket for N vehicles) is the entry point; ``SimVehicle`` is one vehicle's
socket-free protocol and flight logic.
"""

from sim_vehicle.errors import SimConfigError, SimError, SimStateError, UnknownVehicleError
from sim_vehicle.faults import LinkFaults
from sim_vehicle.fleet import SimFleet, VehicleStatus
from sim_vehicle.modes import Flavour, Mode
from sim_vehicle.vehicle import SimVehicle, VehicleConfig

__all__ = [
    "Flavour", "LinkFaults", "Mode", "SimConfigError", "SimError", "SimFleet", "SimStateError", "SimVehicle",
    "UnknownVehicleError", "VehicleConfig", "VehicleStatus",
]
