"""Golden traces: headless deterministic runs whose every control period is hashed.

The refactor of issue 12 (plant / navigation / autopilot apart) must not change a single
bit of what the robot does. Each scenario below runs the in-process vehicle with noisy
sensors and a fixed seed, samples the truth and the estimate (float64 bytes) after every
control period into a sha256 (and one per 5 s block, to say *where* two runs part), and
records the STATUSTEXT sequence and every mode / environment change. The test compares
with ``tests/data/golden/<scenario>.json``.

Re-record (only when a change of behaviour is intended, and say so in the commit):
``AMSIM_RECORD_GOLDEN=1 .venv/bin/pytest -q tests/test_golden_trace.py``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from amsim import mission_files
from amsim.geo import Home
from amsim.mavlink.mission_items import MissionItem
from amsim.mavlink.modes import Mode
from amsim.params import Params
from amsim.sensors import SensorConfig
from amsim.vehicle import Vehicle
from amsim.world import default_world, load_world
from tests.helpers.sitl import ROOT

GOLDEN = Path(__file__).parent / "data" / "golden"
RECORD = os.environ.get("AMSIM_RECORD_GOLDEN") == "1"
SEED = 7
BLOCK = 250  # control periods per block digest (5 s)
HOME = Home()
FENCE_TYPE = 1


def _vehicle(params: Params | None = None, world: str | None = None) -> Vehicle:
    w = default_world(HOME, SEED) if world is None else load_world(ROOT / world, HOME, SEED)
    return Vehicle(params or Params(), HOME, w, sensors=SensorConfig(seed=SEED, perfect=False))


class _Trace:
    """What a run did, period by period."""

    def __init__(self, v: Vehicle) -> None:
        self.v = v
        self.all_x, self.all_xe = hashlib.sha256(), hashlib.sha256()
        self.block = hashlib.sha256()
        self.blocks: list[str] = []
        self.periods = 0
        self.changes: list[str] = []
        self._last = (v.mode, v.env)
        self.changes.append(f"0.00 {v.mode.name} {v.env.name}")

    def sample(self) -> None:
        v = self.v
        x = np.ascontiguousarray(v.x, dtype=np.float64).tobytes()
        xe = np.ascontiguousarray(v.xe, dtype=np.float64).tobytes()
        self.all_x.update(x)
        self.all_xe.update(xe)
        self.block.update(x)
        self.block.update(xe)
        self.periods += 1
        if self.periods % BLOCK == 0:
            self.blocks.append(self.block.hexdigest()[:16])
            self.block = hashlib.sha256()
        now = (v.mode, v.env)
        if now != self._last:
            self._last = now
            self.changes.append(f"{v.time_s:.2f} {v.mode.name} {v.env.name}")

    def run(self, seconds: float, until: Callable[[Vehicle], bool] = lambda v: False) -> bool:
        for _ in range(round(seconds * 50)):
            self.v.advance()
            self.sample()
            if until(self.v):
                return True
        return False

    def result(self) -> dict:
        v = self.v
        if self.periods % BLOCK:
            self.blocks.append(self.block.hexdigest()[:16])
        return {
            "periods": self.periods,
            "time_s": round(v.time_s, 6),
            "truth_sha256": self.all_x.hexdigest(),
            "estimate_sha256": self.all_xe.hexdigest(),
            "block_sha256": self.blocks,
            "changes": self.changes,
            "statustext": [f"{e.time_s:.2f} {e.severity.name} {e.text}" for e in v.events],
            "reached": [[round(r.time_s, 2), r.seq] for r in v.reached],
            "battery_pct": round(v.battery.remaining_pct, 9),
        }


def _mission_run(name: str, world: str | None = None) -> dict:
    v = _vehicle(world=world)
    v.set_mission(mission_files.load(ROOT / "missions" / name).items)
    t = _Trace(v)
    assert v.arm().ok and v.start_mission().ok
    assert t.run(1200, lambda v: v.mission_done)
    return t.result()


def _near(v: Vehicle, n_m: float, e_m: float, r_m: float = 1.0) -> bool:
    return bool(np.hypot(v.xe[0] - n_m, v.xe[1] - e_m) < r_m)


def _takeoff_land_rtl() -> dict:
    """Take off, fly out over the lake, land on it (splash-down, SAIL), sail, take off
    again, RTL by air home; then a land on the ground and a drive, and an RTL on the
    surface."""
    v = _vehicle()
    t = _Trace(v)
    assert v.arm().ok and v.takeoff(3.0).ok
    assert t.run(20, lambda v: v.mode is Mode.FLY)
    assert v.goto(10.0, 40.0, -4.0).ok
    assert t.run(60, lambda v: _near(v, 10.0, 40.0))
    assert v.land().ok
    assert t.run(30, lambda v: v.mode is Mode.SAIL)
    assert v.goto(20.0, 60.0).ok
    t.run(25)
    assert v.takeoff(4.0).ok
    assert t.run(20, lambda v: v.mode is Mode.FLY)
    assert v.return_to_launch().ok
    assert t.run(90, lambda v: v.mode is not Mode.RTL)
    t.run(3)
    assert v.goto(-8.0, 5.0).ok  # on the ground: drive
    t.run(20)
    assert v.return_to_launch().ok
    t.run(40, lambda v: v.mode is not Mode.RTL)
    assert v.disarm().ok
    t.run(1)
    return t.result()


def _circle_fence(radius_m: float) -> tuple[MissionItem, ...]:
    lat, lon, _ = HOME.lla_from_ned(0.0, 0.0, 0.0)
    return (MissionItem(seq=0, frame=3, command=5003, param1=radius_m, x=round(lat * 1e7),
                        y=round(lon * 1e7), z=0.0, mission_type=FENCE_TYPE),)


def _failsafes() -> dict:
    """A fence breach (RTL), then a low battery (RTL) and a critical one (LAND) in the air."""
    p = Params()
    v = _vehicle(p)
    v.set_fence(_circle_fence(12.0))
    t = _Trace(v)
    assert v.arm().ok and v.takeoff(2.5).ok
    assert t.run(20, lambda v: v.mode is Mode.FLY)
    assert v.goto(18.0, 0.0).ok
    t.run(40)
    v.set_params(dataclasses.replace(p, failsafe=dataclasses.replace(p.failsafe, fence_enable=0.0)))
    assert v.takeoff(3.0).ok
    t.run(15, lambda v: v.mode is Mode.FLY)
    v.battery.used_ah = v.battery.capacity_ah * 0.74
    t.run(10)
    v.battery.used_ah = v.battery.capacity_ah * 0.905
    t.run(30)
    return t.result()


SCENARIOS: dict[str, Callable[[], dict]] = {
    "fly_sail_drive": lambda: _mission_run("fly_sail_drive.plan"),
    "amphibious_loop": lambda: _mission_run("amphibious_loop.plan"),
    # the headline mission in wind, gusts, current and waves (the compiled gusts' sums)
    "fly_sail_drive_breezy": lambda: _mission_run("fly_sail_drive.plan",
                                                  "missions/worlds/breezy_lake.toml"),
    "takeoff_land_rtl": _takeoff_land_rtl,
    "failsafes": _failsafes,
}


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_golden_trace(name):
    got = SCENARIOS[name]()
    path = GOLDEN / f"{name}.json"
    if RECORD:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(got, indent=1) + "\n")
        pytest.skip(f"recorded {path} (AMSIM_RECORD_GOLDEN=1)")
    assert path.exists(), f"no golden trace {path}: record it with AMSIM_RECORD_GOLDEN=1"
    want = json.loads(path.read_text())
    hint = (" (a behaviour change: if intended, re-record with AMSIM_RECORD_GOLDEN=1 "
            ".venv/bin/pytest tests/test_golden_trace.py and say so in the commit)")
    for key in ("changes", "statustext", "reached"):
        assert got[key] == want[key], f"{name}: {key} differ{hint}"
    first = next((i for i, (a, b) in enumerate(zip(got["block_sha256"], want["block_sha256"],
                                                   strict=False)) if a != b), None)
    where = "" if first is None else f", first differing at {first * BLOCK / 50:.0f} s"
    for key in ("periods", "time_s", "truth_sha256", "estimate_sha256", "block_sha256",
                "battery_pct"):
        assert got[key] == want[key], f"{name}: {key} differ{where}{hint}"
