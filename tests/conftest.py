"""Suite-wide hooks: the no-silent-skip policy (tests/skip_policy.py)."""

from tests.skip_policy import pytest_configure

__all__ = ["pytest_configure"]
