"""A simulation: one robot (plant + navigation + autopilot) in its world, on the sim clock.

:meth:`Simulation.step` is one control period (:data:`CONTROL_TICKS` physics ticks at
:data:`PHYSICS_RATE_HZ`, 20 ms): what the SITL does for each vehicle before its MAVLink
side (``amsim.sitl``). Deterministic: the same parameters, home, world and sensor seed
give the same trajectory, bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable

from amsim.autopilot import Autopilot
from amsim.geo import Home
from amsim.navigation import Navigation
from amsim.params import Params
from amsim.plant import CONTROL_TICKS, PHYSICS_RATE_HZ, Plant
from amsim.sensors import SensorConfig
from amsim.vehicle import Vehicle
from amsim.world import World

CONTROL_PERIOD_S = CONTROL_TICKS / PHYSICS_RATE_HZ


class Simulation:
    """Plant, navigation and autopilot of one robot (as :class:`amsim.vehicle.Vehicle`
    composes them), its world and its clock.

    Parameters
    ----------
    params : Params
        Every parameter.
    home : Home
        The start (and the local frame's origin).
    world : World
        The world; default flat dry ground.
    sensors : SensorConfig
        The sensors' seed, or perfect (the default).
    """

    def __init__(self, params: Params, home: Home, world: World | None = None,
                 sensors: SensorConfig | None = None) -> None:
        self.vehicle = Vehicle(params, home, world, sensors)

    @property
    def plant(self) -> Plant:
        return self.vehicle.plant

    @property
    def navigation(self) -> Navigation:
        return self.vehicle.nav

    @property
    def autopilot(self) -> Autopilot:
        return self.vehicle.autopilot

    @property
    def world(self) -> World:
        return self.vehicle.plant.world

    @property
    def time_s(self) -> float:
        """The sim clock (s since the start)."""
        return self.vehicle.plant.time_s

    def step(self) -> None:
        """One control period: setpoint, plant ticks, the plant's events, navigation,
        failsafes and mission (:meth:`amsim.vehicle.Vehicle.advance`)."""
        self.vehicle.advance(CONTROL_TICKS)

    def run(self, seconds: float, until: Callable[[Vehicle], bool] | None = None) -> bool:
        """Step for ``seconds`` of sim time, or until ``until(vehicle)`` holds after a
        step (then True)."""
        for _ in range(round(seconds / CONTROL_PERIOD_S)):
            self.step()
            if until is not None and until(self.vehicle):
                return True
        return False
