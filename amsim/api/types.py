"""What the Python API answers in: states as frozen dataclasses with units in their names, the
results of runs and missions as enums, and its one error type.

Names follow MAVSDK's telemetry where it has one (``relative_altitude_m``,
``remaining_percent``, ``roll_deg``); positions are also given in the local NED frame whose
origin is home at the start (north, east, down, metres).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from amsim.actuators import Environment
from amsim.autopilot.types import LandedState, Result, StatusText
from amsim.legs import Leg
from amsim.mavlink.modes import Mode
from amsim.world import SurfaceKind

__all__ = [
    "BatteryState",
    "EulerAngle",
    "MissionOutcome",
    "MissionProgress",
    "MissionResult",
    "Position",
    "RunResult",
    "SimulationError",
    "State",
    "Stop",
    "VelocityNed",
]


class SimulationError(Exception):
    """Anything the API refuses: a command the vehicle denies, a bad parameter, file or value.

    Attributes
    ----------
    result : Result or None
        What the vehicle answered to a command (``Result.DENIED``, ...); None when the
        error is not a command's (a file, a parameter, a value).
    reason : str
        Why, in words (the message without the command's name).
    """

    def __init__(self, message: str, result: Result | None = None, reason: str = "") -> None:
        super().__init__(message)
        self.result = result
        self.reason = reason or message


@dataclass(frozen=True)
class Position:
    """Where the robot is: local NED (m, origin home at the start) and WGS-84."""

    north_m: float
    east_m: float
    down_m: float
    latitude_deg: float
    longitude_deg: float
    absolute_altitude_m: float  #: above mean sea level
    relative_altitude_m: float  #: above home (MAVSDK's meaning)


@dataclass(frozen=True)
class VelocityNed:
    """Velocity over the ground in NED (m/s)."""

    north_m_s: float
    east_m_s: float
    down_m_s: float

    @property
    def ground_speed_m_s(self) -> float:
        """Horizontal speed (m/s)."""
        return math.hypot(self.north_m_s, self.east_m_s)


@dataclass(frozen=True)
class EulerAngle:
    """Attitude: roll, pitch, yaw (deg; yaw clockwise from north, -180..180)."""

    roll_deg: float
    pitch_deg: float
    yaw_deg: float


@dataclass(frozen=True)
class BatteryState:
    """The battery (the same for truth and estimate: the vehicle measures it)."""

    remaining_percent: float
    voltage_v: float
    current_a: float
    used_ah: float


@dataclass(frozen=True)
class State:
    """The robot at one sim time, as the physics has it (truth) or as the vehicle believes it
    (estimate); environment, mode, arming, landed state and battery are the vehicle's own
    and the same in both.

    Attributes
    ----------
    time_s : float
        Sim time (s).
    position : Position
    velocity : VelocityNed
    attitude : EulerAngle
    angular_velocity_rad_s : tuple of float
        Body rates p, q, r (rad/s).
    environment : Environment
        AIR, GROUND or WATER: which model and actuators run.
    mode : Mode
    armed : bool
    landed_state : LandedState
    surface : SurfaceKind
        What is below (ground or water), at the truth's position.
    height_above_surface_m : float
        Above what is below (m; 0 resting on it).
    battery : BatteryState
    """

    time_s: float
    position: Position
    velocity: VelocityNed
    attitude: EulerAngle
    angular_velocity_rad_s: tuple[float, float, float]
    environment: Environment
    mode: Mode
    armed: bool
    landed_state: LandedState
    surface: SurfaceKind
    height_above_surface_m: float
    battery: BatteryState


@dataclass(frozen=True)
class MissionProgress:
    """The mission: items done of all, the one running, and which were reached."""

    current: int  #: the item running (seq), ``total`` when done
    total: int
    finished: bool
    reached: tuple[int, ...]  #: seqs reached so far, in order (MISSION_ITEM_REACHED)


class Stop(enum.Enum):
    """Why :meth:`~amsim.api.Simulation.run_until` returned."""

    CONDITION = "condition"  #: the predicate became true
    TIMEOUT = "timeout"  #: ``timeout_s`` of sim time passed first


@dataclass(frozen=True)
class RunResult:
    """What :meth:`~amsim.api.Simulation.run_until` did: why it stopped, when, after how long."""

    stop: Stop
    time_s: float
    elapsed_s: float

    @property
    def ok(self) -> bool:
        """The condition was met."""
        return self.stop is Stop.CONDITION


class MissionResult(enum.Enum):
    """How a mission run ended (:meth:`~amsim.api.Simulation.run_mission`)."""

    COMPLETE = "complete"  #: the last item done
    FAILSAFE = "failsafe"  #: a battery or fence failsafe fired
    DISARMED = "disarmed"  #: the vehicle disarmed before the end
    INTERRUPTED = "interrupted"  #: the vehicle left AUTO (a DO_SET_MODE, a command)
    TIMEOUT = "timeout"  #: not done within the sim time given


@dataclass(frozen=True)
class MissionOutcome:
    """The end of a mission run.

    Attributes
    ----------
    result : MissionResult
    reason : str
        In words (the failsafe's STATUSTEXT, the mode left for, the timeout).
    time_s : float
        Sim time at the end.
    elapsed_s : float
        Sim time the run took.
    legs : tuple of Leg
        Every leg of the simulation so far (:attr:`~amsim.api.Simulation.legs`).
    events : tuple of StatusText
        The vehicle's texts during the run.
    """

    result: MissionResult
    reason: str
    time_s: float
    elapsed_s: float
    legs: tuple[Leg, ...]
    events: tuple[StatusText, ...]

    @property
    def ok(self) -> bool:
        """The mission completed."""
        return self.result is MissionResult.COMPLETE
