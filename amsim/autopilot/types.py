"""What the autopilot answers in: landed state, command results, STATUSTEXT severities and
the events it queues (``amsim.vehicle`` re-exports them; the MAVLink layer maps them to
MAV_LANDED_STATE, MAV_RESULT, MAV_SEVERITY, STATUSTEXT and MISSION_ITEM_REACHED)."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum, IntEnum


class LandedState(IntEnum):
    """MAV_LANDED_STATE values, as EXTENDED_SYS_STATE reports them."""

    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


class Result(Enum):
    """What a command did, mapped to MAV_RESULT by the MAVLink layer."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4


class Severity(IntEnum):
    """MAV_SEVERITY values used in STATUSTEXT."""

    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6


@dataclass(frozen=True)
class Outcome:
    """The answer to a command: a result and, when refused, why."""

    result: Result
    reason: str = ""

    @property
    def ok(self) -> bool:
        return self.result is Result.ACCEPTED


ACCEPTED = Outcome(Result.ACCEPTED)


@dataclass(frozen=True)
class StatusText:
    """An event a pilot must know (STATUSTEXT)."""

    time_s: float
    severity: Severity
    text: str


@dataclass(frozen=True)
class MissionEvent:
    """A mission item reached (MISSION_ITEM_REACHED) at sim time ``time_s``."""

    time_s: float
    seq: int


class ItemPhase(Enum):
    """Where the executor is within the current mission item."""

    START = 0
    RUNNING = 1
    HOLDING = 2
