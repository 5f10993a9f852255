"""The hysteresis margin belongs to the ``"mars"`` variant only: ``"mars-paper"`` is eqs. 1-5 as written and
switches to any better route, however small the gain."""

from __future__ import annotations

import numpy as np
import pytest

from planner import PlannerConfig, plan_arrays


@pytest.mark.parametrize(("variant", "switches"), [("mars", False), ("mars-paper", True)])
def test_a_small_gain_switches_the_paper_variant_only(variant: str, switches: bool) -> None:
    cfg = PlannerConfig(variant=variant, hysteresis_margin=0.5, human_stages=1)
    kw = {"person": (0, 0), "drones": {}, "goals_left": 2.0, "fp_rate": 0.1, "fn_rate": 0.01, "config": cfg}
    resolved = np.zeros((5, 9), dtype=bool)
    pmf = np.full((5, 9), 0.001)
    pmf[0, 4], pmf[4, 0] = 0.9, 0.85  # both four steps away; (0, 4) is better
    first = plan_arrays(pmf, resolved, memory=None, **kw)  # type: ignore[arg-type]
    assert first.guidance.act_cell == (0, 4)
    pmf[4, 0] = 0.91  # now (4, 0) is better, by less than the margin (for either variant's value scale)
    second = plan_arrays(pmf, resolved, memory=first.memory, **kw)  # type: ignore[arg-type]
    assert second.guidance.act_cell == ((4, 0) if switches else (0, 4))
    assert second.guidance.changed is switches
