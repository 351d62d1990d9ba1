"""Fixtures of the sweep tests: the marker of the tests that start a real Dask cluster."""

from __future__ import annotations

import pytest


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers", "dask_cluster: starts `dask scheduler` and `dask worker` processes on 127.0.0.1 (a few seconds)"
    )
