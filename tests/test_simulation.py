"""amsim.simulation: one control period per step, the same trajectory as the vehicle it
composes, bit for bit; the plant's events reach the autopilot (issue 12)."""

from __future__ import annotations

import numpy as np

from amsim.geo import Home
from amsim.mavlink.modes import Mode
from amsim.params import Params
from amsim.plant import Contact, PlantStep
from amsim.sensors import SensorConfig
from amsim.simulation import CONTROL_PERIOD_S, Simulation
from amsim.vehicle import Vehicle
from amsim.world import default_world

HOME = Home()


def _sim(seed: int = 3) -> Simulation:
    return Simulation(Params(), HOME, default_world(HOME, seed), SensorConfig(seed=seed))


def test_a_step_is_one_control_period_and_matches_the_vehicle_bit_for_bit():
    sim = _sim()
    v = Vehicle(Params(), HOME, default_world(HOME, 3), sensors=SensorConfig(seed=3))
    for s in (sim.vehicle, v):
        assert s.arm().ok and s.takeoff(2.0).ok
    assert sim.run(5.0, lambda veh: veh.mode is Mode.FLY)
    n = round(sim.time_s / CONTROL_PERIOD_S)
    for _ in range(n):
        v.advance()
    assert sim.time_s == v.time_s
    assert np.array_equal(sim.plant.x, v.x) and np.array_equal(sim.navigation.estimate, v.xe)
    assert sim.autopilot.mode is v.mode is Mode.FLY


def test_the_autopilot_reads_the_estimate_and_the_plants_contact_signal():
    sim = _sim()
    ap = sim.autopilot
    assert ap.xe is sim.navigation.estimate
    assert not np.array_equal(sim.navigation.estimate, sim.plant.x)  # noisy sensors
    ap.arm()
    ap.takeoff(2.0)
    sim.run(5.0, lambda veh: veh.mode is Mode.FLY)
    ap.land()
    # a contact signal on the surface, armed and landing: a touchdown at once
    kind, _ = sim.plant.surface
    ap.on_plant_step(PlantStep(contact=Contact(True, kind, 0.0, 0.0)))
    assert ap.mode is Mode.DRIVE and not sim.plant.airborne
