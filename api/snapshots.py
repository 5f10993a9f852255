"""Snapshots of a running mission, so a restart replays only the tail of its log (docs/hardening.md, "Restarts").

A snapshot is everything :meth:`api.service.MissionService.rebuild` would have after folding the log up to
event ``seq``: the state (PMF counts, counters), the plan and the planner's memory (warm starts, hysteresis), the
events since that plan, the drone turns flown and the recent alerts. Restoring one and replaying the
events after it gives the same runtime as replaying the whole log (tests/api/test_snapshots.py).

A snapshot is only used by the code that wrote it: its format names a fingerprint of the source of the packages
whose objects it holds (``mission``, ``planner``, ``api.plan_view``). After an upgrade the first restart replays
the whole log and writes new snapshots. The payload is a pickle: the store is trusted like the code (whoever can
write the database file can already rewrite the mission), and nothing else reads it.
"""

from __future__ import annotations

import hashlib
import logging
import pickle
from collections import deque
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import anyio

from api.plan_view import AlertView, PlanView
from mission import Event, MissionState, Snapshot, Store, StoreError

if TYPE_CHECKING:
    from api.service import MissionRuntime

log = logging.getLogger(__name__)
_FINGERPRINTED = ("mission", "planner", "api/plan_view.py", "api/snapshots.py")


@cache
def snapshot_format() -> str:
    """``"runtime-1/<sha256 prefix of the source the snapshot's objects come from>"``."""
    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for name in _FINGERPRINTED:
        base = root / name
        for path in sorted(base.rglob("*.py")) if base.is_dir() else [base]:
            digest.update(path.relative_to(root).as_posix().encode())
            digest.update(path.read_bytes())
    return f"runtime-1/{digest.hexdigest()[:16]}"


@dataclass(frozen=True, slots=True)
class RuntimeImage:
    """What a runtime holds after event ``seq``; ``in_marks``: that event was a ``LegAssigned`` of a legs plan."""

    mission_id: str
    seq: int
    in_marks: bool
    state: MissionState
    plan: PlanView | None
    memory: Any
    pending: tuple[Event, ...]
    turns_flown: int
    alerts: tuple[AlertView, ...]


def capture(runtime: MissionRuntime, *, in_marks: bool) -> Snapshot:
    """The runtime as it is now, as a :class:`mission.Snapshot` (call it with the runtime's lock held)."""
    image = RuntimeImage(runtime.mission_id, runtime.last_event_seq, in_marks, runtime.state, runtime.plan,
                         runtime.memory, tuple(runtime.pending), runtime.turns_flown, tuple(runtime.alerts))
    return Snapshot(runtime.mission_id, runtime.last_event_seq, snapshot_format(),
                    pickle.dumps(image, protocol=pickle.HIGHEST_PROTOCOL))


async def save_if_due(runtime: MissionRuntime, every: int, *, in_marks: bool) -> None:
    """Right after a plan, every ``every`` events (0: never): save the runtime's snapshot in its store (off the
    loop, with the runtime's lock held); a failure only costs restart time."""
    if not every or runtime.last_event_seq - runtime.snapshot_seq < every:
        return
    seq = runtime.last_event_seq
    try:
        await anyio.to_thread.run_sync(lambda: runtime.service.store.save_snapshot(capture(runtime, in_marks=in_marks)))
    except StoreError as exc:
        log.warning("mission %s: no snapshot at event %d: %s", runtime.mission_id, seq, exc)
    else:
        runtime.snapshot_seq = seq


def newest_image(store: Store, mission_id: str, *, last_seq: int) -> RuntimeImage | None:
    """The newest snapshot of ``mission_id`` this code can use, or ``None`` (then replay the whole log)."""
    for snap in store.snapshots(mission_id):
        if snap.format != snapshot_format() or snap.seq > last_seq:
            continue
        try:
            image = pickle.loads(snap.payload)
        except Exception as exc:  # noqa: BLE001 -- a damaged payload: fall back to an older one, or the log
            log.warning("mission %s: snapshot at event %d is unusable (%s)", mission_id, snap.seq, exc)
            continue
        if isinstance(image, RuntimeImage) and image.mission_id == mission_id and image.seq == snap.seq:
            return image
    return None


def restore(runtime: MissionRuntime, image: RuntimeImage) -> None:
    """Put ``image`` into a fresh ``runtime``."""
    runtime.state = image.state
    runtime.plan = image.plan
    runtime.memory = image.memory
    runtime.pending = list(image.pending)
    runtime.turns_flown = image.turns_flown
    runtime.alerts = deque(image.alerts, maxlen=runtime.alerts.maxlen)
    runtime.last_event_seq = image.seq
    runtime.snapshot_seq = image.seq
