"""Shared fixtures: a real ``amsim run`` process on free loopback ports (the helpers
themselves are in tests/helpers/)."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.helpers.amgcs_cli import SPEEDUP
from tests.helpers.file_order import file_rank
from tests.helpers.planner_cache import locked_measure, shared_cache_root
from tests.helpers.sitl import SitlProcess, start_sitl, stop_sitl


def pytest_configure(config: pytest.Config) -> None:
    """A safety net for test isolation: an ``amsim run`` started without ``--state`` uses a
    store of this session (``$XDG_STATE_HOME``), never the user's ``~/.local/state/amsim``.
    :func:`start_sitl` gives every vehicle its own store; other spawns pass ``--state off``."""
    root = tempfile.mkdtemp(prefix="amsim-test-xdg-state-")
    config.stash[_XDG_KEY] = root
    os.environ["XDG_STATE_HOME"] = root


def pytest_unconfigure(config: pytest.Config) -> None:
    root = config.stash.get(_XDG_KEY, None)
    if root is not None:
        shutil.rmtree(root, ignore_errors=True)


_XDG_KEY = pytest.StashKey[str]()


def pytest_collection_modifyitems(session: pytest.Session, config: pytest.Config,
                                  items: list[pytest.Item]) -> None:
    """The slowest files first (tests/helpers/file_order.py): ``make test`` hands out whole
    files in collection order; the tests of a file keep their order (a stable sort)."""
    items.sort(key=lambda item: file_rank(item.path.name))


def pytest_sessionstart(session: pytest.Session) -> None:
    """Compile and cache the numba code once, before any test starts an ``amsim`` process
    (on a fresh checkout the first vehicle update would otherwise compile for tens of
    seconds inside the first SITL a test starts)."""
    import numpy as np

    from amsim import closed_loop
    from amsim.control import sail as sail_ctl
    from amsim.geo import Home
    from amsim.params import Params, kernel
    from amsim.sensors import SensorConfig
    from amsim.vehicle import Vehicle
    from amsim.world import default_world

    params = Params()
    v = Vehicle(params, Home(), default_world(Home()), sensors=SensorConfig(seed=0))
    v.advance()  # ground, sensors, estimator
    v.arm()
    v.takeoff(1.0)
    v.advance()  # air
    closed_loop.run_sail_estimated(np.zeros(6), sail_ctl.make_target(1.0, 1.0, 1.0),
                                   np.zeros(sail_ctl.N_CTRL), np.zeros(5), kernel(params.sail),
                                   kernel(params.limits), kernel(params.water),
                                   params.air.mass_kg, params.air.Izz_kg_m2, 0.0025, 8, False,
                                   np.zeros(6), closed_loop.NO_PAIR_FAULT)


@pytest.fixture
def sitl() -> Iterator[SitlProcess]:
    s = start_sitl()
    yield s
    stop_sitl(s)


@pytest.fixture(scope="module")
def ground() -> Iterator[SitlProcess]:
    """A vehicle that stays disarmed on the ground (shared by a module's tests that do not
    move it)."""
    s = start_sitl(speedup=SPEEDUP)
    yield s
    stop_sitl(s)


@pytest.fixture
def fresh() -> Iterator[SitlProcess]:
    """A vehicle of one test's own, at the amgcs tests' speed-up."""
    s = start_sitl(speedup=SPEEDUP)
    yield s
    stop_sitl(s)


@pytest.fixture(scope="session")
def planner_cache_root(tmp_path_factory) -> Path:
    """The run's one planner cost cache (tests/helpers/planner_cache.py)."""
    return shared_cache_root(tmp_path_factory)


@pytest.fixture(scope="module")
def cache(planner_cache_root) -> Iterator[None]:
    """The planner's cost runs from the run's shared cache: each parameter set and weather is
    measured once per pytest run, by the first test of any worker that needs it."""
    from amgcs.planner import costs

    mp = pytest.MonkeyPatch()
    mp.setenv("XDG_CACHE_HOME", str(planner_cache_root))
    mp.setattr(costs, "measure", locked_measure(costs.measure))
    yield
    mp.undo()
