"""A session's throwaway PostgreSQL cluster (:class:`bench._pgcluster.PgCluster`), for the tests that run the
store's contract, the crash tests and ``mars serve --db postgresql://...`` against PostgreSQL as well as SQLite.
Import the fixture into a test module: ``from tests.pg import pg_cluster  # noqa: F401``."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from bench._pgcluster import PgCluster


@pytest.fixture(scope="session")
def pg_cluster() -> Iterator[PgCluster]:
    with PgCluster() as cluster:
        yield cluster
