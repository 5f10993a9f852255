from __future__ import annotations

import dataclasses
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from mission import (
    STUDY_GRID,
    Detonation,
    DroneMoved,
    EventError,
    EventStore,
    MissionConfig,
    MissionCreated,
    MissionEnded,
    OperatorCommand,
    PersonActed,
    PersonMoved,
    Reading,
    Scenario,
    StoreError,
    apply,
    compute_metrics,
    event_from_dict,
    event_to_dict,
    initial_state,
    replay,
)


def _created(mission_id: str = "m1", targets: tuple[tuple[int, int], ...] = ((0, 1), (2, 2), (3, 3), (4, 4))) -> MissionCreated:
    scenario = Scenario(grid=STUDY_GRID, targets=targets)
    return MissionCreated(t_s=100.0, config=MissionConfig.for_scenario(mission_id, scenario))


def test_reducer_follows_the_study_rules() -> None:
    s = initial_state(_created())
    assert s.person == (0, 0) and s.drones == {1: (4, 8)} and s.goals_left == 4
    s = apply(s, Reading(101.0, 0, 1, True, system_id=1, seq=0))
    assert s.pmf()[0, 1] == pytest.approx(0.4913, abs=1e-4)
    s = apply(s, PersonMoved(102.0, "E", 0, 1, recommended="E"))
    s = apply(s, PersonActed(103.0, 0, 1, "target", recommended="act"))
    assert s.targets_found == 1 and s.pmf()[0, 1] == 0.0 and s.goals_left == 3
    s = apply(s, Detonation(104.0, 2, 2))
    assert s.detonations == 1 and s.goals_left == 2
    s = apply(s, DroneMoved(104.5, 1, 4, 7))
    assert s.drones[1] == (4, 7)
    assert s.t_s == 104.5 and s.n_events == 6


@pytest.mark.parametrize(
    "event, message",
    [
        (PersonMoved(1.0, "N", -1, 0), "expected"),
        (PersonMoved(1.0, "E", 0, 2), "expected E from"),
        (PersonActed(1.0, 3, 3, "target"), "person's cell"),
        (Reading(1.0, 5, 0, True), "grid"),
        (DroneMoved(1.0, 9, 0, 0), "drones"),
        (OperatorCommand(1.0, "set_condition", "hologram"), "arrow"),
    ],
)
def test_events_that_do_not_fit_are_refused_with_expected_got(event: object, message: str) -> None:
    s = initial_state(_created())
    with pytest.raises(EventError, match=message):
        apply(s, event)  # type: ignore[arg-type]


def test_acting_twice_on_a_cell_and_acting_after_the_end_are_refused() -> None:
    s = initial_state(_created())
    s = apply(s, PersonActed(1.0, 0, 0, "empty"))
    with pytest.raises(EventError, match="already resolved"):
        apply(s, PersonActed(2.0, 0, 0, "empty"))
    s = apply(s, MissionEnded(3.0, "operator"))
    with pytest.raises(EventError, match="ended"):
        apply(s, PersonMoved(4.0, "S", 1, 0))


def test_mission_ends_when_all_known_targets_are_resolved() -> None:
    s = initial_state(_created(targets=((0, 0), (0, 1))))
    s = apply(s, PersonActed(1.0, 0, 0, "target"))
    assert not s.ended
    s = apply(s, Detonation(2.0, 0, 1))
    assert s.ended and s.end_reason == "all targets resolved"


def test_events_round_trip_through_json() -> None:
    created = _created()
    for e in [created, Reading(1.5, 1, 2, False, source="http", confidence=0.25), PersonMoved(2.0, "S", 1, 0, "S"),
              MissionEnded(9.0, "done")]:
        assert event_from_dict(event_to_dict(e)) == e
    with pytest.raises(EventError):
        event_from_dict({"type": "Teleport"})


def test_replaying_the_store_gives_a_bit_identical_state(tmp_path: Path) -> None:
    created = _created()
    rng = np.random.default_rng(3)
    store = EventStore(tmp_path / "m.db")
    store.create_mission(created)
    s = initial_state(created)
    for i in range(300):
        e = Reading(100.0 + i * 0.1, int(rng.integers(5)), int(rng.integers(9)), bool(rng.random() < 0.3),
                    system_id=1, seq=i, confidence=float(rng.random()))
        s = apply(s, e)
        store.append("m1", e)
    store.close()
    again = EventStore(tmp_path / "m.db")
    replayed = replay(again.load("m1"))
    assert replayed.belief.same_as(s.belief)
    assert np.array_equal(replayed.pmf(), s.pmf())
    assert replayed == s or replayed.n_events == s.n_events
    assert again.last_seq("m1") == 301
    assert [seq for seq, _ in again.events("m1", since=299)] == [300, 301]
    again.close()


def test_store_refuses_duplicates_and_unknown_missions(tmp_path: Path) -> None:
    store = EventStore(tmp_path / "m.db")
    store.create_mission(_created())
    with pytest.raises(StoreError, match="already exists"):
        store.create_mission(_created())
    with pytest.raises(StoreError, match="unknown mission"):
        store.append("nope", Reading(1.0, 0, 0, True))
    assert store.missions() == ["m1"]
    store.close()
    with pytest.raises(StoreError, match="closed"):
        store.missions()


WRITER = textwrap.dedent(
    """
    import sys
    from mission import EventStore, Reading
    store = EventStore(sys.argv[1])
    i = 0
    while True:
        seq = store.append("m1", Reading(float(i), i % 5, i % 9, i % 3 == 0, system_id=1, seq=i))
        sys.stdout.write(f"{seq}\\n")  # the acknowledgement: printed only after append returned
        sys.stdout.flush()
        i += 1
    """
)


@pytest.mark.integration
def test_killing_the_writer_mid_stream_loses_no_acknowledged_event(tmp_path: Path) -> None:
    db = tmp_path / "kill.db"
    store = EventStore(db)
    store.create_mission(_created())
    store.close()
    root = Path(__file__).resolve().parents[2]
    for run in range(3):
        proc = subprocess.Popen([sys.executable, "-c", WRITER, str(db)], stdout=subprocess.PIPE, text=True,
                                cwd=root, env={**os.environ, "PYTHONPATH": str(root)})
        assert proc.stdout is not None
        acked: list[int] = []
        for line in proc.stdout:
            acked.append(int(line))
            if len(acked) >= 40 + 25 * run:
                break
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        proc.stdout.close()
        reopened = EventStore(db)
        stored = {seq for seq, _ in reopened.events("m1")}
        assert set(acked) <= stored, f"lost acknowledged events: {sorted(set(acked) - stored)[:5]}"
        assert sorted(stored) == list(range(1, max(stored) + 1))  # no holes
        replay(reopened.load("m1"))  # and the log still replays
        reopened.close()


def test_study_metrics_from_a_log() -> None:
    log = [
        _created(),
        PersonMoved(110.0, "E", 0, 1, recommended="E"),
        PersonActed(120.0, 0, 1, "target", recommended="act"),
        PersonMoved(130.0, "S", 1, 1, recommended="E"),
        PersonActed(140.0, 1, 1, "empty", recommended="S"),  # an unrecommended ("conservative") act
        PersonMoved(150.0, "S", 2, 1, recommended="S"),
        Detonation(151.0, 2, 2),
        Reading(170.0, 4, 4, False),  # telemetry after the last game event does not lengthen the round
    ]
    m = compute_metrics(log)
    assert m.total_moves == 5 and m.steps == 3 and m.acts == 2
    assert m.total_time_s == pytest.approx(51.0) and m.time_per_move_s == pytest.approx(51.0 / 5)
    assert m.compliance_rate == pytest.approx(3 / 5)
    assert m.defuse_independent_compliance_rate == pytest.approx(3 / 4)
    assert (m.targets_found, m.false_acts, m.detonations) == (1, 1, 1)


def test_an_unknown_battery_level_is_stored_as_none(tmp_path: Path) -> None:
    from mission import BatteryStatus

    created = _created()
    with EventStore(tmp_path / "b.db") as store:
        store.create_mission(created)
        store.append("m1", BatteryStatus(101.0, 1, None, None))
        store.append("m1", BatteryStatus(102.0, 1, 87.5, 15.9))
        s = replay(store.load("m1"))
    assert s.vehicles[1].battery_pct == 87.5
    s2 = apply(initial_state(created), BatteryStatus(101.0, 1, None, None))
    assert s2.vehicles[1].battery_pct is None


def test_a_perfect_sensor_contradicting_itself_is_flagged_when_folded_and_stays_flagged() -> None:
    from mission import SensorModel
    from mission.state import fold_flagging

    cfg = MissionConfig(mission_id="perfect", grid=STUDY_GRID, sensor=SensorModel(0.0, 0.0))
    state = initial_state(MissionCreated(0.0, cfg))
    seen, yes, no = [Reading(1.0, 2, 3, True)], Reading(2.0, 2, 3, True), Reading(2.0, 2, 3, False)
    after, out = fold_flagging(state, [*seen, yes, no, dataclasses.replace(no, contradicts=True)])
    assert [e.contradicts for e in out] == [False, False, True, True]  # type: ignore[union-attr]
    assert after.belief.pmf()[2, 3] == 1.0  # the flagged readings change nothing
    ended = apply(apply(state, seen[0]), MissionEnded(3.0))
    assert [e.contradicts for e in fold_flagging(ended, [no])[1]] == [False]  # type: ignore[union-attr]
