"""The words of the guidance (paper T3, T4): what each cause, change and alert says, exactly, since a person reads
them; and the thresholds at their edges."""

from __future__ import annotations

import numpy as np

from mission import Detonation, PersonActed, Reading
from planner.guidance import Alert, CellChange, causes_by_cell, cell_changes, explain, find_alerts

EVENTS = [
    PersonActed(1.0, 0, 0, "target"),
    PersonActed(1.0, 0, 1, "empty"),
    Detonation(1.0, 0, 2),
    Reading(1.0, 1, 1, True, system_id=1),
    Reading(1.0, 1, 1, True, system_id=1),
    Reading(1.0, 1, 1, False, system_id=2),
    Reading(1.0, 2, 2, True, system_id=0),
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
    assert changes == (
        CellChange((0, 0), 0.5, 0.875, "belief update"),
        CellChange((0, 1), 0.5, 0.125, "belief update"),
        CellChange((1, 1), 0.5, 0.25, "drone 3 read absent"),
    )
    assert [c.cell for c in cell_changes(before, after, [], threshold=0.125, limit=9)] == [
        (0, 0),
        (0, 1),
        (1, 1),
        (1, 2),
        (0, 2),
    ]  # a move of exactly the threshold counts
    assert cell_changes(before, after, [], threshold=0.4, limit=3) == ()
    assert cell_changes(None, after, [], threshold=0.1, limit=3) == ()


def test_alerts_at_their_thresholds_and_past_the_cells_the_person_resolved() -> None:
    before = np.array([[0.8, 0.79, 0.9, 0.8, 0.5]])
    after = np.array([[0.95, 0.8, 0.05, 0.05, 0.05]])
    acted = [PersonActed(1.0, 0, 2, "empty")]  # (0, 2) fell because the person acted there: not an alert
    alerts = find_alerts(before, after, acted, likely_p=0.8, confident_p=0.8, drop_to_p=0.1)
    assert alerts == (
        Alert("likely_target", (0, 1), 0.8, "belief update: 0.79 -> 0.80"),  # 0.8 already: no alert
        Alert("confidence_dropped", (0, 3), 0.05, "belief update: 0.80 -> 0.05"),
    )
    assert all(isinstance(a.probability, float) for a in alerts)
    assert find_alerts(None, after, [], likely_p=0.8, confident_p=0.8, drop_to_p=0.1) == ()


# -- explain(): the lines a person reads under the map, one test per situation ------------------------------------
def _explain(**kw: object) -> tuple[str, ...]:
    args: dict[str, object] = {
        "route_actions": (),
        "path": (),
        "act_cell": None,
        "pmf": PMF,
        "changed": False,
        "kept": False,
        "old_act_cell": None,
        "changes": (),
    }
    args.update(kw)
    return explain(**args)  # type: ignore[arg-type]


PMF = np.array([[0.30, 0.05, 0.70, 0.10], [0.06, 0.00, 0.20, 0.90], [0.50, 0.40, 0.01, 0.25]])


def test_act_here_says_where_how_many_steps_and_the_probability_there() -> None:
    # the person at (0, 0) (p 0.30: where they stand is not "on the way"), (0, 1) at exactly 0.05 is not risky
    lines = _explain(route_actions=("E", "E", "act"), path=((0, 0), (0, 1), (0, 2)), act_cell=(0, 2))
    assert lines == (
        "Go to (0, 2) (2 steps) and act there: p = 0.70.",
        "Unscanned or uncertain on the way: (0, 2).",
    )
    assert _explain(route_actions=("act",), path=((1, 3),), act_cell=(1, 3)) == (
        "Act here, at (1, 3): p = 0.90.",
    )


def test_a_route_without_an_act_lists_its_first_six_moves() -> None:
    lines = _explain(route_actions=("S", "S", "E", "N", "E", "E", "S"), path=((0, 1), (1, 1)))
    assert lines == ("Move S S E N E E: no cell is worth acting on yet.",)  # (1, 1) is 0.00: nothing risky
    assert _explain(route_actions=("W",), path=((1, 2), (1, 1))) == (
        "Move W: no cell is worth acting on yet.",
    )


def test_nothing_left_to_do_when_the_route_is_empty() -> None:
    assert _explain(path=((2, 2),)) == ("Nothing left to do.",)
    assert _explain() == ("Nothing left to do.",)


def test_the_risky_cells_on_the_way_are_the_first_four_above_five_percent() -> None:
    path = ((1, 1), (1, 0), (2, 0), (2, 1), (2, 2), (1, 2), (0, 2), (0, 3))  # 0.06 0.5 0.4 0.01 0.2 0.7 0.1
    lines = _explain(route_actions=("W", "S", "E", "E", "N", "N", "E"), path=path)
    assert lines[-1] == "Unscanned or uncertain on the way: (1, 0), (2, 0), (2, 1), (1, 2)."
    assert (
        _explain(route_actions=("N",), path=((1, 0), (0, 0)))[-1]
        == "Unscanned or uncertain on the way: (0, 0)."
    )


def test_a_changed_route_names_the_old_goal_and_its_probability_now() -> None:
    lines = _explain(
        route_actions=("N", "act"), path=((1, 3), (0, 3)), act_cell=(0, 3), changed=True, old_act_cell=(2, 2)
    )
    assert lines == (
        "Go to (0, 3) (1 step) and act there: p = 0.10.",
        "Changed from (2, 2) (now p = 0.01).",
        "Unscanned or uncertain on the way: (0, 3).",
    )


def test_a_changed_route_to_the_same_goal_says_so() -> None:
    lines = _explain(
        route_actions=("act",), path=((1, 3),), act_cell=(1, 3), changed=True, old_act_cell=(1, 3)
    )
    assert lines == ("Act here, at (1, 3): p = 0.90.", "Same goal, a better way there.")


def test_no_change_line_without_a_change_or_without_an_old_goal() -> None:
    head = ("Act here, at (1, 3): p = 0.90.",)
    # not changed, although the old goal differs: nothing to say
    assert _explain(route_actions=("act",), path=((1, 3),), act_cell=(1, 3), old_act_cell=(2, 2)) == head
    assert _explain(route_actions=("act",), path=((1, 3),), act_cell=(1, 3), old_act_cell=(1, 3)) == head
    # changed, but the old route had no goal
    assert _explain(route_actions=("act",), path=((1, 3),), act_cell=(1, 3), changed=True) == head
    # changed from a goal to no goal at all
    assert _explain(route_actions=("S",), path=((0, 1), (1, 1)), changed=True, old_act_cell=(1, 3)) == (
        "Move S: no cell is worth acting on yet.",
        "Changed from (1, 3) (now p = 0.90).",
    )


def test_a_kept_route_says_why_in_its_own_words_or_the_planners() -> None:
    lines = _explain(route_actions=("act",), path=((1, 3),), act_cell=(1, 3), kept=True)
    assert lines == (
        "Act here, at (1, 3): p = 0.90.",
        "Route kept: the alternative was not better by the margin.",
    )
    lines = _explain(
        route_actions=("act",),
        path=((1, 3),),
        act_cell=(1, 3),
        kept=True,
        kept_line="Route kept: 3 of 4 sampled layouts agree.",
    )
    assert lines[1:] == ("Route kept: 3 of 4 sampled layouts agree.",)
    assert _explain(route_actions=("act",), path=((1, 3),), act_cell=(1, 3), kept_line="unused")[1:] == ()


def test_a_headline_replaces_the_first_line_only() -> None:
    lines = _explain(
        route_actions=("E", "act"),
        path=((0, 1), (0, 2)),
        act_cell=(0, 2),
        changed=True,
        old_act_cell=(1, 3),
        headline="Act at (0, 2): 9 of 10 sampled layouts have a target there.",
    )
    assert lines == (
        "Act at (0, 2): 9 of 10 sampled layouts have a target there.",
        "Changed from (1, 3) (now p = 0.90).",
        "Unscanned or uncertain on the way: (0, 2).",
    )
    assert _explain(headline="Wait for the drones.") == ("Wait for the drones.",)


def test_each_change_is_a_line_with_its_cell_probabilities_and_cause_in_order() -> None:
    changes = (
        CellChange((1, 3), 0.5, 0.9, "drone 1 read present x2"),
        CellChange((2, 2), 0.25, 0.01, "you acted: empty"),
    )
    lines = _explain(
        route_actions=("act",),
        path=((1, 3),),
        act_cell=(1, 3),
        changed=True,
        old_act_cell=(2, 2),
        changes=changes,
    )
    assert lines == (
        "Act here, at (1, 3): p = 0.90.",
        "Changed from (2, 2) (now p = 0.01).",
        "(1, 3) 0.50 -> 0.90: drone 1 read present x2.",
        "(2, 2) 0.25 -> 0.01: you acted: empty.",
    )
    # a kept route still lists the changes it was given (plan_step passes them on an alert)
    lines = _explain(route_actions=("act",), path=((1, 3),), act_cell=(1, 3), kept=True, changes=changes[:1])
    assert lines[1:] == (
        "Route kept: the alternative was not better by the margin.",
        "(1, 3) 0.50 -> 0.90: drone 1 read present x2.",
    )


def test_among_equal_moves_the_changes_keep_the_grids_reading_order_on_a_large_grid() -> None:
    # 61 cells move by 1/4 and one by 1/2: numpy's default (unstable) sort puts equal ones out of order here
    before = np.full((1, 61), 0.5)
    after = np.full((1, 61), 0.75)
    after[0, 30] = 1.0
    changes = cell_changes(before, after, [], threshold=0.25, limit=5)
    assert [c.cell for c in changes] == [(0, 30), (0, 0), (0, 1), (0, 2), (0, 3)]
    everything = cell_changes(before, after, [], threshold=0.25, limit=100)
    assert [c.cell[1] for c in everything] == [30, *range(30), *range(31, 61)]


def test_a_confident_cell_that_fell_exactly_to_the_drop_threshold_is_not_an_alert() -> None:
    before = np.array([[0.9, 0.9]])
    after = np.array([[0.25, 0.2]])
    alerts = find_alerts(before, after, [], likely_p=0.95, confident_p=0.9, drop_to_p=0.25)
    assert alerts == (Alert("confidence_dropped", (0, 1), 0.2, "belief update: 0.90 -> 0.20"),)
