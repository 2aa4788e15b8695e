"""Driving: the differential drive (eq. 15-18) on the surface, the wheels actuators E-F;
its state packing is (n, e, psi) of the 16-vector."""

from __future__ import annotations

import numpy as np

from amsim import closed_loop
from amsim.actuators import Environment, normalised
from amsim.battery import ground_effort
from amsim.control import drive as drive_ctl
from amsim.physics import ground as model
from amsim.physics import state as ix
from amsim.plant import contact
from amsim.plant.core import PlantStep, Setpoint


def advance(plant, sp: Setpoint, err: np.ndarray, armed: bool, ticks: int,
            dt: float) -> PlantStep:
    """``ticks`` steps of driving toward ``sp``; a shoreline reached, if one is."""
    k, lp, params = plant.kernels, plant.loop_params, plant.params
    x3, last = ix.ground_of(plant.x), plant.loop_row[Environment.GROUND]
    plant.run(closed_loop.drive_loop, x3, drive_ctl.make_target(sp.n_m, sp.e_m, sp.speed_m_s),
              plant.ctrl_drive, lp["drive"], lp["ground"], float(dt), int(ticks),
              ix.ground_of(err), plant.failures.pair_fault(0), last, False,
              plant.loop_work[Environment.GROUND])
    wheels = last[0, 3:5].copy()
    plant.commands[4:6] = wheels  # what a stuck wheel keeps
    u, r = plant.run(model.body_velocity, float(wheels[0]), float(wheels[1]), k["ground"])
    kind, surf_d = plant.surface_under(float(x3[0]), float(x3[1]))
    shore = contact.shoreline(plant, kind, Environment.GROUND, sp.cross_shore)
    if shore is not None and not shore.crossed:
        return PlantStep(shoreline=shore, stopped=True)
    contact.settle(plant, x3[0], x3[1], x3[2], surf_d)
    plant.x[ix.U], plant.x[ix.R] = u, r
    # at a crossing the wheels stop and the pumps take over from the next update
    plant.actuators = (normalised(Environment.GROUND, wheels, params)
                       if plant.env is Environment.GROUND else np.zeros(8))
    plant.battery.drain(Environment.GROUND, ground_effort(u, params), ticks * dt)
    return PlantStep(shoreline=shore)
