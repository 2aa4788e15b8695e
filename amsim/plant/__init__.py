"""The plant: the robot's truth and its physics, one module per environment.

:class:`Plant` holds the true state (the 16-vector of :mod:`amsim.physics.state`), the
environment it moves in, the actuators, the battery and the contact with the surface. Its
one interface is :meth:`Plant.advance`: N physics ticks toward a :class:`Setpoint` (the
compiled closed loop of :mod:`amsim.closed_loop`), returning a :class:`PlantStep` of the
events the autopilot may see (contact, shoreline). ``air``, ``ground`` and ``water`` each
own their state packing, contact and actuator mapping; ``contact`` the helpers they share
(settling on the surface, the heave after a splash-down, the shoreline rule).
"""

from amsim.plant.core import Contact, PlantStep, Setpoint, Shoreline, environment_on
from amsim.plant.plant import CONTROL_TICKS, PHYSICS_RATE_HZ, Plant

__all__ = ["CONTROL_TICKS", "PHYSICS_RATE_HZ", "Contact", "Plant", "PlantStep", "Setpoint",
           "Shoreline", "environment_on"]
