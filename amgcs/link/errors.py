"""What can go wrong on the link that a user can cause: each a :class:`GcsError` whose
``str()`` is one line for them (the CLI prints it as ``Error: ...`` and exits 1)."""

from __future__ import annotations

from amgcs.link import mission_transfer as mt
from amsim.mavlink.dialect import enum_name

__all__ = [
    "CommandRefused",
    "CommandTimeout",
    "ConnectionFailed",
    "GcsError",
    "LinkLost",
    "MissionRejected",
    "MissionTimeout",
    "NoHeartbeat",
    "ParamError",
    "TlogError",
    "UnknownMode",
    "result_name",
]


def result_name(result: int) -> str:
    """MAV_RESULT name of a number (``result N`` when unknown)."""
    return enum_name("MAV_RESULT", result) or f"result {int(result)}"


class GcsError(Exception):
    """Something a user can cause went wrong; ``str(err)`` is one line for them."""


class ConnectionFailed(GcsError):  # noqa: N818 (named after what happened)
    """The link cannot be opened (bad URL, port in use, nobody listening)."""


class NoHeartbeat(GcsError):  # noqa: N818 (named after what happened)
    """No heartbeat from the vehicle in time."""


class LinkLost(GcsError):  # noqa: N818 (named after what happened)
    """The vehicle stopped talking."""


class UnknownMode(GcsError):  # noqa: N818 (named after what happened)
    """A mode name the vehicle does not have."""


class CommandTimeout(GcsError):  # noqa: N818 (named after what happened)
    """No COMMAND_ACK after every retry."""


class CommandRefused(GcsError):  # noqa: N818 (named after what happened)
    """The vehicle answered a command with something other than ACCEPTED.

    Attributes
    ----------
    what : str
        The command, in words.
    result : int
        MAV_RESULT.
    reason : str
        The vehicle's STATUSTEXT about it ('' when it said nothing).
    """

    def __init__(self, what: str, result: int, reason: str = "") -> None:
        self.what, self.result, self.reason = what, int(result), reason
        text = f"{what} refused by the vehicle ({result_name(result)})"
        super().__init__(f"{text}: {reason}" if reason else text)


class MissionRejected(GcsError):  # noqa: N818 (named after what happened)
    """The vehicle refused a mission transfer.

    Attributes
    ----------
    item : int or None
        seq of the item concerned (as the vehicle numbers them, from 0).
    result : int or None
        MAV_MISSION_RESULT.
    reason : str
        The vehicle's words.
    """

    def __init__(self, what: str, item: int | None, result: int | None, reason: str) -> None:
        self.item, self.result, self.reason = item, result, reason
        failure = mt.Failure("rejected", result, item, reason)
        super().__init__(f"{what} rejected: {failure}")


class MissionTimeout(GcsError):  # noqa: N818 (named after what happened)
    """A mission transfer got no answer after every retry."""


class ParamError(GcsError):
    """A parameter is unknown, or the vehicle refused its new value."""


class TlogError(GcsError):
    """A telemetry log cannot be written or read."""
