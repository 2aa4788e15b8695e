"""Sailing: the 3-DOF vessel (eq. 19-36) with the world's current, wind and waves on the
hull and the heave after a splash-down, the pumps actuators G-H; its state packing is
(n, e, psi, u, v, r) of the 16-vector."""

from __future__ import annotations

import numpy as np

from amsim import closed_loop
from amsim.actuators import Environment, normalised
from amsim.battery import water_effort
from amsim.plant import contact
from amsim.plant.core import PlantStep, Setpoint

_WATER = Environment.WATER
_NOTHING = PlantStep()  # a period without a shoreline (immutable: one for all)


def advance(plant, sp: Setpoint, estimate: np.ndarray, armed: bool, ticks: int,
            dt: float) -> PlantStep:
    """``ticks`` steps of sailing toward ``sp`` (the controller on ``estimate``); a
    shoreline reached, if one is."""
    lp, params = plant.loop_params, plant.params
    work, last = plant.loop_work[_WATER], plant.loop_row[_WATER]
    plant.run(closed_loop.sail_period, plant.x, estimate, float(sp.n_m), float(sp.e_m),
              float(sp.speed_m_s), plant.ctrl_sail, plant.hull_disturbance(), lp["sail"],
              lp["water"], float(dt), int(ticks), plant.failures.pair_fault(1), last, work)
    # the vessel's new (n, e, psi, u, v, r) and the pumps' thrusts, as floats
    n, e, _, u, v, r = work[6].tolist()
    fp, fs = last[0, 6:8].tolist()
    plant.commands[6], plant.commands[7] = fp, fs  # what a stuck pump keeps
    kind, surf_d = plant.surface_under(n, e)
    shore = contact.shoreline(plant, kind, _WATER, sp.cross_shore)
    if shore is not None and not shore.crossed:
        return PlantStep(shoreline=shore, stopped=True)
    plant.run(closed_loop.settle, plant.x, work[6], float(surf_d), u, v, r)
    contact.heave(plant, ticks * dt, dt)
    plant.actuators = (normalised(_WATER, (fp, fs), params)
                       if plant.env is _WATER else np.zeros(8))
    plant.battery.drain(_WATER, water_effort(fp + fs), ticks * dt)
    return _NOTHING if shore is None else PlantStep(shoreline=shore)
