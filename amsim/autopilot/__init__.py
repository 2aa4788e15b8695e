"""The autopilot: modes and transitions, arming (``autopilot``), the mission executor as a
MAV_CMD -> handler table (``mission``), the battery and fence failsafes (``failsafes``),
the targets of takeoff, land, RTL and go-to (``guidance``), the land detector
(``land_detector``) and the types it answers in (``types``). It sees the estimate
(:mod:`amsim.navigation`), never the truth; the plant's events come in as
:class:`amsim.plant.PlantStep`."""

from amsim.autopilot.autopilot import Autopilot

__all__ = ["Autopilot"]
