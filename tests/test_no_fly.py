"""The world's no-fly areas (``[[no_fly]]``, docs/world.md): the vehicle enforces them in the
air with the fence action; driving and sailing through them is allowed."""

from __future__ import annotations

from pathlib import Path

from amsim.api import Simulation

RIVER = Path(__file__).resolve().parents[1] / "missions/worlds/no_fly_river.toml"  # banks 30..90 m east


def _breaches(sim: Simulation) -> list[str]:
    return [e.text for e in sim.events if "geofence breach" in e.text]


def test_flying_into_a_no_fly_area_triggers_the_fence_action():
    sim = Simulation(world=str(RIVER), perfect_sensors=True)
    sim.arm()
    sim.takeoff(3.0)
    sim.run_until(lambda s: s.mode.name == "FLY", timeout_s=30)
    sim.goto(0.0, 60.0, down_m=-3.0)
    run = sim.run_until(lambda s: bool(_breaches(s)), timeout_s=60)
    assert run.ok
    assert "in the no-fly area river banks" in _breaches(sim)[0]
    assert sim.mode.name == "RTL"  # FENCE_ACTION 2
    assert 28.0 < sim.truth.position.east_m < 34.0


def test_driving_and_sailing_through_a_no_fly_area_is_allowed():
    sim = Simulation(world=str(RIVER), perfect_sensors=True)
    sim.arm()
    sim.set_mode("DRIVE")
    sim.goto(0.0, 100.0)
    run = sim.run_until(lambda s: s.truth.position.east_m > 95.0, timeout_s=400)
    assert run.ok, (sim.truth.position, sim.events[-3:])
    assert not _breaches(sim)
    assert sim.environment.name == "GROUND"
