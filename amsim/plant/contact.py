"""What the surface models share: the heave after a splash-down and the shoreline rule
(docs/environments.md); resting on the surface is compiled (:func:`amsim.closed_loop.settle`)."""

from __future__ import annotations

import math

import numpy as np

from amsim.actuators import Environment
from amsim.physics import state as ix
from amsim.plant.core import Shoreline, environment_on
from amsim.world import SurfaceKind


def heave(plant, duration_s: float, dt: float) -> None:
    """Float after a splash-down: buoyancy rho g A_wp z and a damper bring the hull back
    to its floating rest (z = 0, a linear mass-spring-damper in heave, semi-implicit
    Euler at the physics rate). The vessel model itself is planar (eq. 36)."""
    if plant.heave_m == 0.0 and plant.heave_rate_m_s == 0.0:
        return
    p = plant.params
    w, m = p.water, p.air.mass_kg
    k_N_m = w.rho_water_kg_m3 * p.air.g_m_s2 * w.waterplane_area_m2
    c = 2.0 * w.heave_damping_ratio * math.sqrt(k_N_m * m)
    z, zd = plant.heave_m, plant.heave_rate_m_s
    for _ in range(max(1, round(duration_s / dt))):
        zd += (-(k_N_m * z) - c * zd) / m * dt
        z += zd * dt
    if abs(z) < 1e-5 and abs(zd) < 1e-4:
        z, zd = 0.0, 0.0
    plant.heave_m, plant.heave_rate_m_s = z, zd
    plant.x[ix.D] += z
    plant.x[ix.W] = zd


def shoreline(plant, kind: SurfaceKind, env: Environment, cross: bool) -> Shoreline | None:
    """The surface under a driving or sailing robot's new position is of ``kind``: None
    when that is still its own; else cross (``cross``, NAV_SHORE = 1: the locomotion
    switches) or stop there, still (the caller undoes the step)."""
    new_env = environment_on(kind)
    if new_env is env:
        plant.at_shore = False
        return None
    if cross:
        plant.env = new_env
        plant.ctrl_drive[:] = 0.0
        plant.ctrl_sail[:] = 0.0
        plant.heave_m = plant.heave_rate_m_s = 0.0
        return Shoreline(True, new_env)
    plant.x[ix.STILL] = 0.0
    plant.actuators = np.zeros(8)
    first = not plant.at_shore
    plant.at_shore = True
    return Shoreline(False, new_env, first)
