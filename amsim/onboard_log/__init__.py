"""The vehicle's onboard log (DESIGN §10, docs/logs.md): DataFlash ``.bin`` files, one per
armed period, in the vehicle's log folder; served by :mod:`amsim.mavlink.log_protocol` and
:mod:`amsim.mavlink.ftp`."""

from amsim.onboard_log.folder import LogFile, LogFolder
from amsim.onboard_log.logger import RECORD_TYPES, OnboardLog

__all__ = ["RECORD_TYPES", "LogFile", "LogFolder", "OnboardLog"]
