"""A bad sensor model is refused with the field and what was wrong with it (the API's 422 shows this text)."""

from __future__ import annotations

import pytest

from mission.errors import SpecError
from mission.sensor import SensorModel


@pytest.mark.parametrize(("kwargs", "field", "message"), [
    ({"fp_rate": "often"}, "fp_rate", "fp_rate: must be a number, got 'often'"),
    ({"fn_rate": None}, "fn_rate", "fn_rate: must be a number, got None"),
    ({"fn_rate": 0.6}, "fn_rate", "fn_rate: must be in [0, 0.5) (a sensor worse than chance is an error), got 0.6"),
    ({"fp_rate": float("nan")}, "fp_rate", "fp_rate: must be in [0, 0.5) (a sensor worse than chance is an error), got nan"),
])
def test_a_bad_rate_names_its_field_and_the_value(kwargs: dict[str, object], field: str, message: str) -> None:
    with pytest.raises(SpecError) as info:
        SensorModel(**kwargs)  # type: ignore[arg-type]
    assert info.value.field == field and str(info.value) == message
