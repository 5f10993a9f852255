"""The vehicle's parameter table: a few real names per flavour, each mapped onto a flight setting.

Values on the wire are float32; integer parameters are encoded bytewise for PX4 (the int32's bytes in the
float) and by C cast for ArduPilot, as the real autopilots do (MAVSDK picks the decoding by autopilot type).
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from sim_vehicle.flight_state import FlightSettings
from sim_vehicle.modes import Flavour

REAL32, INT32 = 9, 6  # MAV_PARAM_TYPE


@dataclass(frozen=True, slots=True)
class ParamDef:
    name: str
    kind: int
    setting: str | None = None  # attribute of FlightSettings it drives (None: stored only)
    scale: float = 1.0  # wire value = setting * scale
    default: float = 0.0  # for stored-only parameters


_PX4 = (
    ParamDef("MIS_TAKEOFF_ALT", REAL32, "takeoff_alt_m"),
    ParamDef("MPC_XY_CRUISE", REAL32, "cruise_speed_m_s"),
    ParamDef("NAV_ACC_RAD", REAL32, "acceptance_radius_m"),
    ParamDef("RTL_RETURN_ALT", REAL32, "rtl_alt_m"),
    ParamDef("GF_ACTION", INT32, "fence_action"),
    ParamDef("BAT_CRIT_THR", REAL32, "battery_crit_frac"),
    ParamDef("BAT_EMERGEN_THR", REAL32, "battery_emergency_frac"),
    ParamDef("COM_RC_IN_MODE", INT32, None, default=1.0),
    ParamDef("SYS_AUTOSTART", INT32, None, default=4001.0),
    ParamDef("MAV_SYS_ID", INT32, None, default=1.0),
)
_APM = (
    ParamDef("PILOT_TKOFF_ALT", REAL32, "takeoff_alt_m", 100.0),
    ParamDef("WPNAV_SPEED", REAL32, "cruise_speed_m_s", 100.0),
    ParamDef("WPNAV_RADIUS", REAL32, "acceptance_radius_m", 100.0),
    ParamDef("RTL_ALT", REAL32, "rtl_alt_m", 100.0),
    ParamDef("FENCE_ACTION", INT32, None, default=1.0),
    ParamDef("BATT_LOW_VOLT", REAL32, None, default=14.0),
    ParamDef("FRAME_CLASS", INT32, None, default=1.0),
    ParamDef("SYSID_THISMAV", INT32, None, default=1.0),
)


class ParamTable:
    """Named parameters of one vehicle, read and written through the MAVLink parameter protocol."""

    def __init__(self, flavour: Flavour, settings: FlightSettings, *, system_id: int) -> None:
        self.flavour = flavour
        self.settings = settings
        self.defs = _PX4 if flavour is Flavour.PX4 else _APM
        self._index = {d.name: i for i, d in enumerate(self.defs)}
        self._stored = {d.name: d.default for d in self.defs if d.setting is None}
        for name in ("MAV_SYS_ID", "SYSID_THISMAV"):
            if name in self._stored:
                self._stored[name] = float(system_id)

    def __len__(self) -> int:
        return len(self.defs)

    def index_of(self, name: str) -> int | None:
        return self._index.get(name)

    def value(self, index: int) -> float:
        d = self.defs[index]
        if d.setting is None:
            return self._stored[d.name]
        return float(getattr(self.settings, d.setting)) * d.scale

    def set(self, index: int, value: float) -> None:
        d = self.defs[index]
        if d.kind == INT32:
            value = float(int(value))
        if d.setting is None:
            self._stored[d.name] = value
        else:
            current = getattr(self.settings, d.setting)
            new = value / d.scale
            setattr(self.settings, d.setting, int(new) if isinstance(current, int) else new)

    def encode(self, index: int) -> float:
        """The float32 carried in ``PARAM_VALUE.param_value``."""
        d = self.defs[index]
        value = self.value(index)
        if d.kind == INT32 and self.flavour is Flavour.PX4:
            return float(struct.unpack("<f", struct.pack("<i", int(value)))[0])
        return value

    def decode(self, index: int, wire: float) -> float | None:
        """The value a ``PARAM_SET`` carries, or ``None`` when it is not a number."""
        d = self.defs[index]
        if d.kind == INT32 and self.flavour is Flavour.PX4:
            return float(struct.unpack("<i", struct.pack("<f", wire))[0])
        return wire if math.isfinite(wire) else None
