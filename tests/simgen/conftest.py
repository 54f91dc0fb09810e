"""Shared, session-scoped simulations for the simgen tests (computed once per worker)."""

from __future__ import annotations

import pandas as pd
import pytest

from simgen.run import SimRun, simulate
from simgen.scenarios import builtin
from simgen.testgrid import cached_testgrid


@pytest.fixture(scope="session")
def long_run() -> SimRun:
    """A long, crowded run: 4B8R, 300 actions."""
    return simulate(builtin("4B8R"), actions=300, seed=11, testgrid=False)


@pytest.fixture(scope="session")
def small_run() -> SimRun:
    """A short 4B4R run with the test grid attached."""
    return simulate(builtin("4B4R"), actions=20, seed=5)


@pytest.fixture(scope="session")
def grid() -> pd.DataFrame:
    scenario = builtin("1B")
    return cached_testgrid(scenario.robot, scenario.arena)
