"""The onboard logs of one vehicle and the two MAVLink ways to reach them, together.

:class:`LogServices` owns the log folder, the logger (:class:`amsim.onboard_log.OnboardLog`,
called once per control period), the log protocol (:class:`amsim.mavlink.log_protocol.LogServer`)
and MAVLink FTP (:class:`amsim.mavlink.ftp.FtpServer`). The SITL loop calls :meth:`update`;
the vehicle's MAVLink side hands every ``LOG_*`` and ``FILE_TRANSFER_PROTOCOL`` message to
:meth:`handle` and adds :meth:`tick`'s messages to what it sends.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from amsim.mavlink.dialect import MAVLinkMessage
from amsim.mavlink.ftp import FtpServer, param_pack
from amsim.mavlink.log_protocol import LogServer
from amsim.onboard_log import LogFolder, OnboardLog
from amsim.params import INTEGER_PARAMS, Params, flatten

LOGS_FOLDER = "logs"
LOG_SERVICE_MESSAGES = frozenset({"LOG_REQUEST_LIST", "LOG_REQUEST_DATA", "LOG_REQUEST_END",
                                  "LOG_ERASE", "FILE_TRANSFER_PROTOCOL"})
"""What :meth:`LogServices.handle` answers (the MAVLink side routes them here)."""


class LogServices:
    """Logs, log protocol and FTP of ``vehicle``.

    Parameters
    ----------
    vehicle : Vehicle
        Read by the logger, its ``say`` for STATUSTEXTs, its live parameters for
        ``@PARAM/param.pck``.
    folder : LogFolder
        Where the logs are (:meth:`for_state_folder`).
    system_id : int
        The vehicle's MAVLink system id.
    """

    def __init__(self, vehicle: Any, folder: LogFolder, system_id: int = 1) -> None:
        self.vehicle = vehicle
        self.folder = folder
        defaults = Params()
        self.log = OnboardLog(folder, defaults)
        default_values = flatten(defaults)
        self.log_server = LogServer(folder, system_id, active=lambda: self.log.number,
                                    flush=self.log.flush, say=vehicle.say)
        self.ftp = FtpServer(folder, system_id,
                             param_pack=lambda with_defaults: param_pack(
                                 flatten(self.vehicle.params),
                                 default_values if with_defaults else None, INTEGER_PARAMS),
                             before_read=self.log.flush)

    @classmethod
    def for_state_folder(cls, vehicle: Any, state_folder: Path | None,
                         system_id: int = 1) -> LogServices:
        """Logs in ``<state folder>/logs`` (the state store's ``sysid-N``), or, without a
        store (``--state off``), in a temporary folder removed at :meth:`close`."""
        folder = (LogFolder.temporary() if state_folder is None
                  else LogFolder(Path(state_folder) / LOGS_FOLDER))
        return cls(vehicle, folder, system_id)

    def update(self, vehicle: Any | None = None) -> None:
        """One control period of the logger (before the MAVLink side drains the STATUSTEXTs)."""
        self.log.update(self.vehicle if vehicle is None else vehicle)

    def handle(self, msg: MAVLinkMessage, peer: object, now_s: float) -> list[MAVLinkMessage]:
        """Answer a ``LOG_*`` or ``FILE_TRANSFER_PROTOCOL`` message (wall time ``now_s``)."""
        if msg.get_type() == "FILE_TRANSFER_PROTOCOL":
            return self.ftp.handle(msg, peer, now_s)
        return self.log_server.handle(msg, now_s)

    def tick(self, now_s: float) -> list[MAVLinkMessage]:
        """LOG_DATA and FTP burst packets due now (within their budgets)."""
        return self.log_server.tick(now_s) + self.ftp.tick(now_s)

    @property
    def idle(self) -> bool:
        """Whether :meth:`tick` has nothing to do until a message comes."""
        return self.log_server.idle and self.ftp.idle

    def close(self) -> None:
        """Close the log being written; a temporary folder is removed."""
        self.log.close()
        self.folder.close()
