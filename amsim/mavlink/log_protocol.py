"""The MAVLink log protocol (LOG_REQUEST_LIST / _DATA / _ERASE / _END), without I/O.

:class:`LogServer` answers what a ground station asks about the onboard logs
(:class:`amsim.onboard_log.LogFolder`) and streams LOG_DATA from :meth:`LogServer.tick`
within a budget (messages per wall second, a cap per call), so a download never crowds
out telemetry.

- Log ids are positions in the list, oldest first, from 0 (PX4's numbering, which
  MAVSDK's ``log_files`` assumes); ``last_log_num`` is the highest id. The file names keep
  ArduPilot's log numbers (``00000001.BIN``, …).
- No logs: one LOG_ENTRY with ``id = num_logs = 0`` (what MAVSDK and MAVProxy read as
  "no logs").
- LOG_REQUEST_DATA streams ``count`` bytes from ``ofs`` in 90-byte LOG_DATA; a request
  that reaches past the end of the log ends with a LOG_DATA of ``count = 0`` at the end
  (MAVProxy asks for 0xFFFFFFFF bytes and stops there); an unknown id or an offset at or
  past the end is answered with that empty LOG_DATA at once, never with silence.
- A new LOG_REQUEST_DATA replaces the transfer in progress; LOG_REQUEST_END stops it.
- LOG_ERASE removes every log but the one being written.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from amsim.mavlink.dialect import MAVLinkMessage, mavlink
from amsim.onboard_log.folder import LogFile, LogFolder

M = mavlink
CHUNK = 90  # LOG_DATA.data
RATE_MSGS_S = 2000.0  # LOG_DATA per wall second (180 kB/s)
MAX_PER_TICK = 64  # LOG_DATA per call of tick


@dataclass
class _Transfer:
    log_id: int
    log: LogFile
    ofs: int  # next byte to send
    end: int  # one past the last byte to send
    eof_marker: bool  # send count = 0 at the end (the request reached past the end)


class LogServer:
    """Serves one vehicle's log folder.

    Parameters
    ----------
    folder : LogFolder
        The logs.
    system_id : int
        This vehicle (requests for another are ignored).
    active : callable
        The number of the log being written (None when disarmed): not erased, and flushed
        (``flush``) before it is read.
    flush : callable
        Make the log being written readable from its file.
    say : callable
        A STATUSTEXT for the pilot (what an erase did).
    rate_msgs_s, max_per_tick
        The LOG_DATA budget.
    """

    def __init__(self, folder: LogFolder, system_id: int = 1,
                 active: Callable[[], int | None] = lambda: None,
                 flush: Callable[[], None] = lambda: None,
                 say: Callable[[str], None] = lambda _text: None,
                 rate_msgs_s: float = RATE_MSGS_S, max_per_tick: int = MAX_PER_TICK) -> None:
        self.folder = folder
        self.system_id = system_id
        self._active = active
        self._flush = flush
        self._say = say
        self.rate_msgs_s = rate_msgs_s
        self.max_per_tick = max_per_tick
        self._transfer: _Transfer | None = None
        self._tokens = float(max_per_tick)
        self._last_tick_s: float | None = None
        self.data_sent = 0

    @property
    def busy(self) -> bool:
        """A download is in progress."""
        return self._transfer is not None

    def _for_me(self, msg: MAVLinkMessage) -> bool:
        """A request to this vehicle (LOG_ENTRY / LOG_DATA, which vehicles send, have no
        target: never ours)."""
        return getattr(msg, "target_system", None) in (0, self.system_id) \
            and getattr(msg, "target_component", None) in (0, 1)

    def _logs(self) -> list[LogFile]:
        if self._active() is not None:
            self._flush()
        return self.folder.logs()

    # ------------------------------------------------------------------ inbound
    def handle(self, msg: MAVLinkMessage, now_s: float) -> list[MAVLinkMessage]:
        """Answer one LOG_* message (wall time ``now_s``)."""
        if not self._for_me(msg):
            return []
        kind = msg.get_type()
        if kind == "LOG_REQUEST_LIST":
            return self._entries(int(msg.start), int(msg.end))
        if kind == "LOG_REQUEST_DATA":
            return self._request_data(int(msg.id), int(msg.ofs), int(msg.count))
        if kind == "LOG_REQUEST_END":
            self._transfer = None
            return []
        if kind == "LOG_ERASE":
            self._transfer = None
            removed = self.folder.erase(keep=self._active())
            self._say(f"Logs erased: {removed}")
            return []
        return []

    def _entries(self, start: int, end: int) -> list[MAVLinkMessage]:
        logs = self._logs()
        if not logs:
            return [M.MAVLink_log_entry_message(0, 0, 0, 0, 0)]
        n = len(logs)
        last = min(end, n - 1)
        return [M.MAVLink_log_entry_message(i, n, n - 1, logs[i].time_utc_s & 0xFFFFFFFF,
                                            logs[i].size & 0xFFFFFFFF)
                for i in range(max(start, 0), last + 1)]

    def _request_data(self, log_id: int, ofs: int, count: int) -> list[MAVLinkMessage]:
        logs = self._logs()
        if not 0 <= log_id < len(logs):
            self._transfer = None
            return [_data(log_id, ofs, b"")]
        log = logs[log_id]
        end = min(log.size, ofs + count)
        if ofs >= end:
            self._transfer = None
            return [_data(log_id, min(ofs, log.size), b"")]
        self._transfer = _Transfer(log_id, log, ofs, end, ofs + count > log.size)
        return []

    # ----------------------------------------------------------------- outbound
    @property
    def idle(self) -> bool:
        """Whether :meth:`tick` has nothing to do until a message comes (no transfer, a full
        budget: ticks skipped meanwhile change nothing)."""
        return self._transfer is None and self._tokens == self.max_per_tick

    def tick(self, now_s: float) -> list[MAVLinkMessage]:
        """The LOG_DATA the budget allows now."""
        if self._transfer is None and self._tokens == self.max_per_tick:
            self._last_tick_s = now_s  # (a full budget stays full: what the update gives)
            return []
        if self._last_tick_s is not None:
            self._tokens = min(float(self.max_per_tick),
                               self._tokens + max(0.0, now_s - self._last_tick_s) * self.rate_msgs_s)
        self._last_tick_s = now_s
        t = self._transfer
        if t is None:
            return []
        n = min(int(self._tokens), -(-(t.end - t.ofs) // CHUNK))
        if n <= 0:
            return []
        if t.log.number == self._active():
            self._flush()
        out = []
        log_id = t.log_id
        try:
            with open(t.log.path, "rb") as f:
                f.seek(t.ofs)
                data = f.read(min(n * CHUNK, t.end - t.ofs))
        except OSError:
            data = b""
        for i in range(0, len(data), CHUNK):
            out.append(_data(log_id, t.ofs + i, data[i:i + CHUNK]))
        t.ofs += len(data)
        self._tokens -= len(out)
        self.data_sent += len(out)
        if not data or t.ofs >= t.end:
            if t.eof_marker or not data:
                out.append(_data(log_id, t.ofs, b""))
            self._transfer = None
        return out


def _data(log_id: int, ofs: int, chunk: bytes) -> MAVLinkMessage:
    return M.MAVLink_log_data_message(log_id & 0xFFFF, ofs & 0xFFFFFFFF, len(chunk),
                                      chunk.ljust(CHUNK, b"\0"))
