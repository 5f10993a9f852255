"""The words of the guidance (paper T3, T4): what each cause, change and alert says, exactly, since a person reads
them; and the thresholds at their edges."""

from __future__ import annotations

import numpy as np

from mission import Detonation, PersonActed, Reading
from planner.guidance import Alert, CellChange, causes_by_cell, cell_changes, find_alerts

EVENTS = [
    PersonActed(1.0, 0, 0, "target"), PersonActed(1.0, 0, 1, "empty"), Detonation(1.0, 0, 2),
    Reading(1.0, 1, 1, True, system_id=1), Reading(1.0, 1, 1, True, system_id=1),
    Reading(1.0, 1, 1, False, system_id=2), Reading(1.0, 2, 2, True, system_id=0),
    PersonActed(2.0, 2, 2, "empty"),
]


def test_each_cause_names_who_did_what_to_the_cell() -> None:
    assert causes_by_cell(EVENTS) == {
        (0, 0): "you acted: target found",
        (0, 1): "you acted: empty",
        (0, 2): "a target detonated",
        (1, 1): "drone 1 read present x2, drone 2 read absent",
        (2, 2): "you acted: empty, a detector read present",
    }
    assert causes_by_cell([]) == {}


def test_changes_are_the_largest_first_stable_among_equals_and_cut_at_the_limit() -> None:
    before = np.full((2, 3), 0.5)
    after = np.array([[0.875, 0.125, 0.625], [0.5, 0.25, 0.75]])  # moves 3/8, 3/8, 1/8, 0, 1/4, 1/4 (exact)
    changes = cell_changes(before, after, [Reading(1.0, 1, 1, False, system_id=3)], threshold=0.25, limit=3)
    assert changes == (CellChange((0, 0), 0.5, 0.875, "belief update"),
                       CellChange((0, 1), 0.5, 0.125, "belief update"),
                       CellChange((1, 1), 0.5, 0.25, "drone 3 read absent"))
    assert [c.cell for c in cell_changes(before, after, [], threshold=0.125, limit=9)] == [
        (0, 0), (0, 1), (1, 1), (1, 2), (0, 2)]  # a move of exactly the threshold counts
    assert cell_changes(before, after, [], threshold=0.4, limit=3) == ()
    assert cell_changes(None, after, [], threshold=0.1, limit=3) == ()


def test_alerts_at_their_thresholds_and_past_the_cells_the_person_resolved() -> None:
    before = np.array([[0.8, 0.79, 0.9, 0.8, 0.5]])
    after = np.array([[0.95, 0.8, 0.05, 0.05, 0.05]])
    acted = [PersonActed(1.0, 0, 2, "empty")]  # (0, 2) fell because the person acted there: not an alert
    alerts = find_alerts(before, after, acted, likely_p=0.8, confident_p=0.8, drop_to_p=0.1)
    assert alerts == (Alert("likely_target", (0, 1), 0.8, "belief update: 0.79 -> 0.80"),  # 0.8 already: no alert
                      Alert("confidence_dropped", (0, 3), 0.05, "belief update: 0.80 -> 0.05"))
    assert all(isinstance(a.probability, float) for a in alerts)
    assert find_alerts(None, after, [], likely_p=0.8, confident_p=0.8, drop_to_p=0.1) == ()
