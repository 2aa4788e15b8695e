"""The ground station's MAVLink side: the link and the protocols over it.

- :mod:`~amgcs.link.connection`: :class:`Link`, a connection by URL, the GCS heartbeat, the
  vehicle's heartbeat wait, every message folded into :class:`~amgcs.telemetry.Fleet`;
- :mod:`~amgcs.link.commands`, :mod:`~amgcs.link.missions`, :mod:`~amgcs.link.params`: the
  protocols (re-sends, the vehicle's reasons), together in :class:`Client`;
- :mod:`~amgcs.link.mission_transfer`: the mission protocol as state machines without I/O;
- :mod:`~amgcs.link.tlog`: ``.tlog`` files with pymavlink's own logfile support;
- :mod:`~amgcs.link.shared_port`: two ground stations on one UDP port;
- :mod:`~amgcs.link.errors`: what a user can cause, one line each.

pymavlink is imported in :mod:`~amgcs.link.mav` only (``mavutil``); numbers, names and message
classes come from :mod:`amsim.mavlink.dialect`.
"""

from __future__ import annotations

from amgcs.link.client import Client
from amgcs.link.commands import COMMAND_RETRIES, COMMAND_RETRY_S, mode_by_name
from amgcs.link.connection import DEFAULT_URL, Link
from amgcs.link.errors import (
    CommandRefused,
    CommandTimeout,
    ConnectionFailed,
    GcsError,
    LinkLost,
    MissionRejected,
    MissionTimeout,
    NoHeartbeat,
    ParamError,
    TlogError,
    UnknownMode,
    result_name,
)
from amgcs.link.params import PARAM_RETRIES, PARAM_RETRY_S
from amgcs.link.tlog import iter_tlog

__all__ = [
    "COMMAND_RETRIES",
    "COMMAND_RETRY_S",
    "DEFAULT_URL",
    "PARAM_RETRIES",
    "PARAM_RETRY_S",
    "Client",
    "CommandRefused",
    "CommandTimeout",
    "ConnectionFailed",
    "GcsError",
    "Link",
    "LinkLost",
    "MissionRejected",
    "MissionTimeout",
    "NoHeartbeat",
    "ParamError",
    "TlogError",
    "UnknownMode",
    "iter_tlog",
    "mode_by_name",
    "result_name",
]
