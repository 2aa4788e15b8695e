"""The scalar compiled loops (amsim.closed_loop, amsim.physics, amsim.control) are bit for
bit the array code they replaced (tests/helpers/physics_before.py), on random states,
targets, winds, currents, estimator errors, failures and parameters — coupled added masses,
every C_A model, contact with the surface, disarmed — that the golden traces do not reach."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from amsim import closed_loop
from amsim.params import Params, kernel
from amsim.physics import air
from tests.helpers import physics_before as before

DT = 1.0 / 400.0
STEPS = 120
CASES = 40


def _same(new, old) -> None:
    for a, b in zip(new, old, strict=True):
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        assert a.shape == b.shape
        assert a.tobytes() == b.tobytes(), f"differ: {a} vs {b}"


def _params(variant: str) -> Params:
    p = Params()
    if variant == "coupled":
        p = dataclasses.replace(p, water=dataclasses.replace(
            p.water, Y_rdot_kg_m=-0.4, N_vdot_kg_m=-0.25, x_g_m=0.05, X_uu_kg_m=-1.5,
            Y_vv_kg_m=-2.0, N_rr_kg_m2=-0.1, Y_r_kg_m_s=-0.5, N_v_kg_m_s=-0.3),
            air=dataclasses.replace(p.air, mass_kg=4.4, rotor_speed_min_rad_s=10.0))
    return p


@pytest.mark.parametrize("variant", ["default", "coupled"])
def test_flying_loop_is_the_array_code_bit_for_bit(variant):
    p, rng = _params(variant), np.random.default_rng(11)
    fk, lk, ap = kernel(p.fly), kernel(p.limits), kernel(p.air)
    for case in range(CASES):
        x = np.zeros(16)
        x[0:3] = rng.normal(0, 3, 3)
        x[3:6] = rng.normal(0, 0.3, 3)
        x[6:12] = rng.normal(0, 1, 6)
        x[12:16] = air.hover_rotor_speed(ap) + rng.normal(0, 5, 4)
        target = np.array([*rng.normal(0, 8, 3), rng.uniform(-3, 3), rng.uniform(0.5, 6),
                           math.inf if case % 3 else 1.0])
        ctrl, wind = rng.normal(0, 0.1, 9), rng.normal(0, 4, 3)
        err = rng.normal(0, 0.05, 16) if case % 2 else np.zeros(16)
        fault = closed_loop.NO_ROTOR_FAULT.copy()
        if case % 5 == 1:
            fault[rng.integers(4)] = 0.0
        if case % 5 == 2:
            fault[4 + rng.integers(4)] = 300.0
        floor = x[2] + rng.uniform(0.0, 0.5) if case % 4 == 0 else math.inf
        armed = case % 7 != 3
        args = (x, target, ctrl, wind, fk, lk, ap, DT, STEPS, True, floor, armed, err, fault)
        _same(closed_loop.run_fly_estimated(*args), before.run_fly_estimated(*args))


@pytest.mark.parametrize("variant", ["default", "coupled"])
@pytest.mark.parametrize("ca_model", [0.0, 1.0, 2.0])
def test_sailing_loop_is_the_array_code_bit_for_bit(variant, ca_model):
    p, rng = _params(variant), np.random.default_rng(12)
    p = dataclasses.replace(p, water=dataclasses.replace(p.water, ca_model=ca_model))
    sk, lk, wp = kernel(p.sail), kernel(p.limits), kernel(p.water)
    m, Iz = float(p.air.mass_kg), float(p.air.Izz_kg_m2)
    for case in range(CASES):
        x = np.concatenate([rng.normal(0, 3, 2), rng.uniform(-3, 3, 1), rng.normal(0, 0.5, 3)])
        target = np.array([*rng.normal(0, 8, 2), rng.uniform(0.2, 3)])
        dist = np.concatenate([rng.normal(0, 0.3, 2), rng.normal(0, 0.5, 3)])
        err = rng.normal(0, 0.05, 6) if case % 2 else np.zeros(6)
        fault = closed_loop.NO_PAIR_FAULT.copy()
        if case % 5 == 1:
            fault[rng.integers(2)] = 0.0
        if case % 5 == 2:
            fault[2 + rng.integers(2)] = 1.5
        args = (x, target, rng.normal(0, 0.1, 1), dist, sk, lk, wp, m, Iz, DT, STEPS, True, err, fault)
        _same(closed_loop.run_sail_estimated(*args), before.run_sail_estimated(*args))


def test_driving_loop_is_the_array_code_bit_for_bit():
    p, rng = Params(), np.random.default_rng(13)
    dk, lk, gp = kernel(p.drive), kernel(p.limits), kernel(p.ground)
    for case in range(CASES):
        x = np.concatenate([rng.normal(0, 3, 2), rng.uniform(-3.5, 3.5, 1)])
        target = np.array([*rng.normal(0, 8, 2), rng.uniform(0.2, 3)])
        err = rng.normal(0, 0.05, 3) if case % 2 else np.zeros(3)
        fault = closed_loop.NO_PAIR_FAULT.copy()
        if case % 5 == 1:
            fault[rng.integers(2)] = 0.0
        if case % 5 == 2:
            fault[2 + rng.integers(2)] = 5.0
        args = (x, target, rng.normal(0, 0.1, 1), dk, lk, gp, DT, STEPS, True, err, fault)
        _same(closed_loop.run_drive_estimated(*args), before.run_drive_estimated(*args))


def test_surface_period_error_is_the_plants_estimate_error():
    """sail_period/drive_period take the estimate's error in the compiled call: the same
    bits as Plant.estimate_error (the heading wrapped), for headings far apart too."""
    from amsim.geo import Home
    from amsim.physics import state as ix
    from amsim.plant import Plant
    from amsim.world import default_world

    plant, rng = Plant(Params(), Home(), default_world(Home(), 1)), np.random.default_rng(14)
    for places in (ix.WATER_STATE, ix.GROUND_STATE):
        x_out, err_out = np.empty(len(places)), np.empty(len(places))
        for _ in range(2000):
            plant.x = rng.normal(0, 3, 16)
            estimate = plant.x + rng.normal(0, 1, 16) * np.exp(rng.normal(0, 2, 16))
            closed_loop._model_state(plant.x, estimate, places, x_out, err_out)
            want = plant.estimate_error(estimate)[list(places)]
            assert err_out.tobytes() == want.tobytes()
            assert x_out.tobytes() == plant.x[list(places)].tobytes()
