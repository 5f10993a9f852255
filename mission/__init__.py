"""The mission core: grid and geo-referencing, sensor model, belief (PMF), events, state, store, metrics.

Pure and synchronous: no sockets, no asyncio, no web framework, no MAVLink.
"""

from mission.area import AreaSpec, NoGoZone, SearchArea, lay_grid
from mission.belief import Belief, binary_entropy_bits, posterior
from mission.config import CONDITIONS, PACINGS, PLANNERS, MissionConfig
from mission.errors import (
    ActionError,
    EventError,
    MissionError,
    NotOwnerError,
    OutsideGridError,
    SpecError,
    StoreBusyError,
    StoreError,
    StoreUnavailableError,
)
from mission.events import (
    DIRECTIONS,
    BatteryStatus,
    Detonation,
    DroneMoved,
    Event,
    GuidancePlanned,
    ItemReached,
    LegAssigned,
    LinkStateChanged,
    MissionCreated,
    MissionEnded,
    OperatorCommand,
    PersonActed,
    PersonMoved,
    Reading,
    event_from_dict,
    event_to_dict,
)
from mission.environment import Environment
from mission.grid import Grid, GridSpec, geodesic_distance_m
from mission.metrics import Metrics, compute_metrics
from mission.scenario import STUDY_GRID, Cell, Scenario
from mission.sensor import SensorModel
from mission.state import MissionState, VehicleStatus, accepted_after_end, apply, fold_flagging, initial_state, replay
from mission.storage import Snapshot, Store, open_store
from mission.store import EventStore

__all__ = [
    "AreaSpec", "NoGoZone", "SearchArea", "lay_grid",
    "CONDITIONS", "DIRECTIONS", "PACINGS", "PLANNERS", "STUDY_GRID",
    "ActionError", "BatteryStatus", "Belief", "Cell", "Detonation", "DroneMoved", "Environment", "Event",
    "EventError", "EventStore", "Grid", "GridSpec", "GuidancePlanned", "ItemReached", "LegAssigned",
    "LinkStateChanged", "Metrics", "MissionConfig", "MissionCreated",
    "MissionEnded", "MissionError", "MissionState", "NotOwnerError", "OperatorCommand", "OutsideGridError",
    "PersonActed",
    "PersonMoved", "Reading", "Scenario", "SensorModel", "Snapshot", "SpecError", "Store", "StoreBusyError", "StoreError",
    "StoreUnavailableError", "VehicleStatus", "accepted_after_end", "apply",
    "binary_entropy_bits", "compute_metrics", "event_from_dict", "event_to_dict", "geodesic_distance_m",
    "fold_flagging", "initial_state", "open_store", "posterior", "replay",
]
