"""One planner cost cache for the whole pytest run, shared by the xdist workers.

The planner's cost runs (``amgcs.planner.costs.measure``: ~7 s of CPU in calm weather, ~17 s in
wind) depend only on the parameters, the weather and the cruise altitude. Every test that plans
reads the same ``$XDG_CACHE_HOME/amsim/`` (:func:`shared_cache_root`, under the run's base
temporary folder, so never the user's ``~/.cache``), and a measurement holds an exclusive lock
on its key's lock file (:func:`locked_measure`): a second worker that needs the same key waits
for the first one's file instead of measuring again. Each parameter set and weather is then
measured once per run, whichever test and worker needs it first."""

from __future__ import annotations

import fcntl
import json
import os
from collections.abc import Callable
from pathlib import Path

import pytest

from amgcs.planner import costs


def shared_cache_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``$XDG_CACHE_HOME`` for every worker of this run: beside the workers' own base
    temporary folders under xdist (``.../pytest-N/popen-gwK`` -> ``.../pytest-N``), in the
    base temporary folder without it."""
    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent
    root = base / "planner-cache"
    root.mkdir(parents=True, exist_ok=True)
    return root


def locked_measure(measure: Callable[..., costs.CostModel]) -> Callable[..., costs.CostModel]:
    """``measure`` under an exclusive lock per cache key; the model a process that held the
    lock before wrote is read instead of measured again, and what is measured is written
    before the lock is released (as :func:`amgcs.planner.costs.cost_model` would write it)."""
    def wrapped(params, weather, cruise_alt_m=costs.CRUISE_ALT_M):
        key = costs.cache_key(params, weather, cruise_alt_m)
        path = costs.cache_dir() / f"planner-costs-{key}.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path.with_suffix(".lock"), "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            try:
                return costs.CostModel.from_json(json.loads(path.read_text(encoding="utf-8")))
            except (OSError, ValueError, KeyError, TypeError):
                pass
            model = measure(params, weather, cruise_alt_m)
            tmp = path.with_suffix(f".{os.getpid()}.tmp")
            tmp.write_text(json.dumps(model.to_json(), indent=1), encoding="utf-8")
            os.replace(tmp, path)
            return model  # flock released when the file closes
    return wrapped
