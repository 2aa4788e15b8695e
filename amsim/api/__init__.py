"""The Python API: the robot scripted without sockets (``docs/api.md``).

>>> from amsim.api import Simulation
>>> sim = Simulation(seed=1, plan="missions/fly_sail_drive.plan")  # doctest: +SKIP
>>> sim.arm(); sim.start_mission()                                  # doctest: +SKIP
>>> outcome = sim.run_mission(timeout_s=900)                        # doctest: +SKIP

:class:`Simulation` (``simulation.py``) creates, commands, runs, reads and resets one robot;
the states and results it answers in are in ``types.py``; what it is built from (parameters,
home, world, plan) is checked in ``setup.py``. Names follow MAVSDK where it has them.
"""

from amsim.actuators import Environment
from amsim.api.simulation import CONTROL_PERIOD_S, Simulation
from amsim.api.types import (
    BatteryState,
    EulerAngle,
    MissionOutcome,
    MissionProgress,
    MissionResult,
    Position,
    RunResult,
    SimulationError,
    State,
    Stop,
    VelocityNed,
)
from amsim.autopilot.types import LandedState, Result, Severity, StatusText
from amsim.disturbance import Gust, Push
from amsim.geo import Home
from amsim.legs import Leg, format_legs
from amsim.mavlink.modes import Mode
from amsim.mission_files import MissionPlan
from amsim.params import Params
from amsim.world import SurfaceKind, World

__all__ = [
    "CONTROL_PERIOD_S",
    "BatteryState",
    "Environment",
    "EulerAngle",
    "Gust",
    "Home",
    "LandedState",
    "Leg",
    "MissionOutcome",
    "MissionPlan",
    "MissionProgress",
    "MissionResult",
    "Mode",
    "Params",
    "Position",
    "Push",
    "Result",
    "RunResult",
    "Severity",
    "Simulation",
    "SimulationError",
    "State",
    "StatusText",
    "Stop",
    "SurfaceKind",
    "VelocityNed",
    "World",
    "format_legs",
]
