"""Sailing: the 3-DOF vessel (eq. 19-36) with the world's current, wind and waves on the
hull and the heave after a splash-down, the pumps actuators G-H; its state packing is
(n, e, psi, u, v, r) of the 16-vector."""

from __future__ import annotations

import numpy as np

from amsim import closed_loop
from amsim.actuators import Environment, normalised
from amsim.battery import water_effort
from amsim.control import sail as sail_ctl
from amsim.physics import state as ix
from amsim.plant import contact
from amsim.plant.core import PlantStep, Setpoint


def advance(plant, sp: Setpoint, err: np.ndarray, armed: bool, ticks: int,
            dt: float) -> PlantStep:
    """``ticks`` steps of sailing toward ``sp``; a shoreline reached, if one is."""
    lp, params = plant.loop_params, plant.params
    tgt = sail_ctl.make_target(sp.n_m, sp.e_m, sp.speed_m_s)
    x6, last = ix.water_of(plant.x), plant.loop_row[Environment.WATER]
    plant.run(closed_loop.sail_loop, x6, tgt, plant.ctrl_sail, plant.hull_disturbance(), lp["sail"],
              lp["water"], float(dt), int(ticks), ix.water_of(err), plant.failures.pair_fault(1),
              last, False, plant.loop_work[Environment.WATER])
    pumps = last[0, 6:8].copy()
    plant.commands[6:8] = pumps  # what a stuck pump keeps
    kind, surf_d = plant.surface_under(float(x6[0]), float(x6[1]))
    shore = contact.shoreline(plant, kind, Environment.WATER, sp.cross_shore)
    if shore is not None and not shore.crossed:
        return PlantStep(shoreline=shore, stopped=True)
    contact.settle(plant, x6[0], x6[1], x6[2], surf_d)
    plant.x[ix.U], plant.x[ix.V], plant.x[ix.R] = x6[3], x6[4], x6[5]
    contact.heave(plant, ticks * dt, dt)
    plant.actuators = (normalised(Environment.WATER, pumps, params)
                       if plant.env is Environment.WATER else np.zeros(8))
    plant.battery.drain(Environment.WATER, water_effort(float(pumps[0]) + float(pumps[1])), ticks * dt)
    return PlantStep(shoreline=shore)
