"""Flying: the quadrotor (eq. 5, 11-14) under the paper's nested loops, with contact at the
surface below (the compiled loop clamps at it); the rotors are actuators A-D."""

from __future__ import annotations

import numpy as np

from amsim import closed_loop
from amsim.actuators import Environment, normalised
from amsim.battery import air_effort
from amsim.control import fly as fly_ctl
from amsim.physics import state as ix
from amsim.plant.core import Contact, PlantStep, Setpoint


def advance(plant, sp: Setpoint, estimate: np.ndarray, armed: bool, ticks: int,
            dt: float) -> PlantStep:
    """``ticks`` steps of flight toward ``sp`` (the controller on ``estimate``); the contact
    at the end."""
    lp, params = plant.loop_params, plant.params
    kind, surf_d = plant.surface
    target = fly_ctl.make_target(sp.n_m, sp.e_m, sp.d_m, sp.psi_rad, sp.speed_m_s, sp.climb_m_s)
    x_new, last = np.empty(ix.N_STATE), plant.loop_row[Environment.AIR]
    impact = plant.run(
        closed_loop.fly_loop, plant.x, x_new, target, plant.ctrl_fly,
        plant.world.wind_ned(plant.time_s), lp["air"], lp["fly"], float(dt), int(ticks),
        float(surf_d), bool(armed), plant.estimate_error(estimate), plant.failures.rotor_fault(),
        last, False, plant.loop_work[Environment.AIR])
    plant.x = x_new
    cmd = last[0, ix.N_STATE:ix.N_STATE + 4].copy()  # rotor commands of the last step (0 disarmed)
    plant.commands[0:4] = cmd
    plant.actuators = normalised(Environment.AIR, cmd.tolist(), params)
    plant.last_touchdown_speed_m_s = max(plant.last_touchdown_speed_m_s, impact)
    plant.battery.drain(Environment.AIR, air_effort(cmd, params), ticks * dt)
    x = plant.x
    on_surface = plant.touching = bool(x[ix.D] >= surf_d - 1e-6)
    if not on_surface:
        plant.last_touchdown_speed_m_s = 0.0  # a brush with the surface is no touchdown
    climb_m_s = -float(plant.velocity_ned_m_s[2]) if on_surface else 0.0
    return PlantStep(contact=Contact(on_surface, kind, surf_d - x[ix.D], climb_m_s))
