"""Suite-wide hooks: the no-silent-skip policy (tests/skip_policy.py), and a hypothesis profile for mutation runs.

``make mutate`` runs the fast tests once per mutant: its ``--hypothesis-profile=mutation`` tries fewer examples
(a mutant that only a rare example catches may survive there, never in the suite itself).
"""

from hypothesis import settings

from tests.skip_policy import pytest_configure

settings.register_profile("mutation", max_examples=10, deadline=None)

__all__ = ["pytest_configure"]
