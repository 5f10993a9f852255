"""The study measures of one hand-written event log, every field against the value counted by hand."""

from __future__ import annotations

from dataclasses import fields

import pytest

from mission import STUDY_GRID, MissionConfig, MissionCreated, Scenario
from mission.events import Detonation, MissionEnded, PersonActed, PersonMoved, Reading
from mission.metrics import Metrics, compute_metrics

CREATED = MissionCreated(t_s=100.0, config=MissionConfig.for_scenario("m", Scenario(grid=STUDY_GRID, targets=((1, 1),))))


def test_every_measure_of_a_short_round() -> None:
    log = [
        CREATED,
        Reading(t_s=101.0, row=0, col=1, present=True, source="sim", system_id=1),
        Reading(t_s=102.0, row=0, col=2, present=False, source="sim", system_id=1),
        PersonMoved(t_s=104.0, direction="E", row=0, col=1, recommended="E"),   # followed
        PersonMoved(t_s=106.0, direction="S", row=1, col=1, recommended="E"),   # not followed
        PersonActed(t_s=110.0, row=1, col=1, outcome="target", recommended="act"),  # followed
        PersonActed(t_s=112.0, row=1, col=1, outcome="empty", recommended="W"),  # an unrecommended act
        PersonMoved(t_s=113.0, direction="E", row=1, col=2),                    # no recommendation shown
        Detonation(t_s=114.0, row=2, col=2),
        MissionEnded(t_s=120.0, reason="all targets"),
        Reading(t_s=150.0, row=3, col=3, present=False, source="sim", system_id=1),  # after the end
    ]
    m = compute_metrics(log)
    assert (m.total_moves, m.steps, m.acts) == (5, 3, 2)
    assert (m.targets_found, m.false_acts, m.detonations, m.readings) == (1, 1, 1, 3)
    assert m.total_time_s == 20.0  # creation to the end: the late reading does not count
    assert m.time_per_move_s == pytest.approx(4.0)
    assert m.compliance_rate == pytest.approx(2 / 4)  # 4 actions had a recommendation, 2 followed it
    assert m.defuse_independent_compliance_rate == pytest.approx(2 / 3)  # the unrecommended act left out
    assert m.to_dict()["readings"] == 3 and set(m.to_dict()) == {f.name for f in fields(Metrics)}


def test_a_log_without_moves_or_creation_has_no_rates() -> None:
    m = compute_metrics([Reading(t_s=5.0, row=0, col=0, present=True), Detonation(t_s=9.0, row=0, col=0)])
    assert (m.total_moves, m.time_per_move_s, m.compliance_rate, m.defuse_independent_compliance_rate) == (
        0, None, None, None)
    assert m.total_time_s == 4.0  # from the first event when the log has no MissionCreated
    assert compute_metrics([]).total_time_s == 0.0


def test_counts_add_up_past_one_and_short_times_are_kept() -> None:
    log = [
        MissionCreated(t_s=0.0, config=CREATED.config),
        PersonActed(t_s=0.1, row=1, col=1, outcome="target"),
        PersonActed(t_s=0.2, row=1, col=2, outcome="target"),
        PersonActed(t_s=0.3, row=1, col=3, outcome="empty"),
        PersonActed(t_s=0.4, row=1, col=4, outcome="empty"),
        PersonActed(t_s=0.45, row=1, col=5, outcome="empty"),
        Detonation(t_s=0.48, row=2, col=2),
        Detonation(t_s=0.5, row=2, col=3),
    ]
    m = compute_metrics(log)
    assert (m.targets_found, m.false_acts, m.detonations, m.acts) == (2, 3, 2, 5)
    assert m.total_time_s == pytest.approx(0.5)  # under a second stays under a second
    assert compute_metrics(log[:1]).total_time_s == 0.0  # created, nothing played yet
