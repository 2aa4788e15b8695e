"""Driving: the differential drive (eq. 15-18) on the surface, the wheels actuators E-F;
its state packing is (n, e, psi) of the 16-vector."""

from __future__ import annotations

import numpy as np

from amsim import closed_loop
from amsim.actuators import Environment, normalised
from amsim.battery import ground_effort
from amsim.plant import contact
from amsim.plant.core import PlantStep, Setpoint

_NOTHING = PlantStep()  # a period without a shoreline (immutable: one for all)


def advance(plant, sp: Setpoint, estimate: np.ndarray, armed: bool, ticks: int,
            dt: float) -> PlantStep:
    """``ticks`` steps of driving toward ``sp`` (the controller on ``estimate``); a
    shoreline reached, if one is."""
    lp, params = plant.loop_params, plant.params
    work, last = plant.loop_work[Environment.GROUND], plant.loop_row[Environment.GROUND]
    u, r = plant.run(closed_loop.drive_period, plant.x, estimate, float(sp.n_m), float(sp.e_m),
                     float(sp.speed_m_s), plant.ctrl_drive, lp["drive"], lp["ground"], float(dt),
                     int(ticks), plant.failures.pair_fault(0), last, work)
    x3 = work[6]  # the rover's new (n, e, psi)
    wheels = last[0, 3:5].tolist()
    plant.commands[4], plant.commands[5] = wheels  # what a stuck wheel keeps
    n, e, _ = x3.tolist()
    kind, surf_d = plant.surface_under(n, e)
    shore = contact.shoreline(plant, kind, Environment.GROUND, sp.cross_shore)
    if shore is not None and not shore.crossed:
        return PlantStep(shoreline=shore, stopped=True)
    plant.run(closed_loop.settle, plant.x, x3, float(surf_d), u, 0.0, r)
    # at a crossing the wheels stop and the pumps take over from the next update
    plant.actuators = (normalised(Environment.GROUND, wheels, params)
                       if plant.env is Environment.GROUND else np.zeros(8))
    plant.battery.drain(Environment.GROUND, ground_effort(u, params), ticks * dt)
    return _NOTHING if shore is None else PlantStep(shoreline=shore)
