"""The field types the API's models share: integers that are not booleans, cell pairs, the guidance
condition, and the example grid of the OpenAPI."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BeforeValidator


def _not_bool(value: Any) -> Any:
    if isinstance(value, bool):
        raise ValueError("must be an integer, not a boolean")  # noqa: TRY004 - pydantic reports ValueErrors only
    return value


def _whole_number(value: Any) -> Any:
    """For strict models: a JSON integer, or a float that is one (5.0); never a string or a boolean."""
    if isinstance(value, float) and value.is_integer():
        return int(value)
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"must be an integer, got {type(value).__name__}")  # noqa: TRY004 - see _not_bool
    return value


#: An integer (5 and 5.0 are fine, true is not).
Index = Annotated[int, BeforeValidator(_not_bool)]
#: The same in a strict model: "5" is refused too.
StrictIndex = Annotated[int, BeforeValidator(_whole_number)]
CellPair = tuple[Index, Index]
Condition = Literal["arrow", "heatmap", "combined"]

GRID_EXAMPLE: dict[str, Any] = {"rows": 5, "cols": 9, "cell_size_m": 4.0, "origin_lat_deg": 47.397742, "origin_lon_deg": 8.545594,
                 "origin_alt_m": 488.0, "heading_deg": 0.0}
