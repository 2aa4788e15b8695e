"""The compiled navigation period (amsim.nav_period) gives the Python path's readings and
estimate bit for bit: a vehicle's own navigation (the compiled call, the truth's kinematics in
it) beside a twin fed the same truths through the Python path, period by period."""

from __future__ import annotations

import numpy as np

from amsim import nav_period as npd
from amsim.actuators import Environment
from amsim.api import Simulation
from amsim.navigation import Navigation
from amsim.plant import CONTROL_TICKS, PHYSICS_RATE_HZ
from amsim.sensors import Truth


def _same(a: Navigation, b: Navigation) -> None:
    assert np.array_equal(a.estimate, b.estimate)
    state = np.r_[0:npd.O_MEAN, npd.O_RATES:npd.N_B]  # (the compiled path's scratch left out)
    assert np.array_equal(a._B[state], b._B[state]) and np.array_equal(a._n, b._n)
    ia, ib = a.imu, b.imu
    assert ia.time_s == ib.time_s
    for name in ("accel_b_m_s2", "gyro_b_rad_s", "mag_b_gauss"):
        assert np.array_equal(getattr(ia, name), getattr(ib, name)), name
    assert a.baro == b.baro
    ga, gb = a.gps, b.gps
    assert (ga.time_s, ga.lat_deg, ga.lon_deg, ga.alt_m) == (gb.time_s, gb.lat_deg, gb.lon_deg,
                                                             gb.alt_m)
    assert np.array_equal(ga.v_ned_m_s, gb.v_ned_m_s)
    assert a.water_detected == b.water_detected and a.samples == b.samples
    assert a.healthy == b.healthy


def test_the_compiled_period_is_the_python_path_bit_for_bit() -> None:
    sim = Simulation(world="missions/worlds/breezy_lake.toml", seed=5,
                     plan="missions/fly_sail_drive.plan")
    v = sim.vehicle
    twin = Navigation(v.nav.config, v.params)
    twin.set_params(v.params)
    twin.update(Truth.of_plant(v.plant, None, 0.0))  # as Vehicle() does
    _same(v.nav, twin)
    sim.arm()
    sim.start_mission()
    compiled_periods, envs, n = 0, set(), 6000
    for _ in range(n):  # a takeoff, flying over the lake, a landing on it: air and water
        sim.step()
        envs.add(v.env)
        plant = v.plant
        contact = (plant.world.surface_at(float(twin.estimate[0]), float(twin.estimate[1]))[1]
                   if plant.in_contact else None)
        dt_s = CONTROL_TICKS * (1.0 / PHYSICS_RATE_HZ)  # as Vehicle.advance gives it
        twin._update_python(Truth.of_plant(plant, twin.truth, dt_s, twin._call), contact)
        _same(v.nav, twin)
        compiled_periods += v.nav._fns.period is not None
    assert compiled_periods == n  # the vehicle's navigation took the compiled path
    assert {Environment.AIR, Environment.WATER} <= envs
