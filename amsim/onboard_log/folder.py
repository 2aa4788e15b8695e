"""The vehicle's log folder, as ArduPilot keeps it: ``00000001.BIN``, ``00000002.BIN``, …
and ``LASTLOG.TXT`` holding the number of the newest log.

With a state store the folder is ``<state>/sysid-N/logs/``; with ``--state off`` a temporary
folder, made with the first log and removed when the vehicle stops (:meth:`LogFolder.temporary`:
a vehicle never armed, or killed before it armed, leaves nothing in the temporary directory).
No MAVLink here: the log protocol and MAVLink FTP read through :class:`LogFolder`.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

LASTLOG = "LASTLOG.TXT"
_NAME = re.compile(r"^(\d{8})\.BIN$")
MAX_LOG_NUMBER = 65535  # LOG_ENTRY.last_log_num is a uint16


@dataclass(frozen=True)
class LogFile:
    """One log on disk: its number, path, size (bytes) and UTC time of its last change (s)."""

    number: int
    path: Path
    size: int
    time_utc_s: int


def log_name(number: int) -> str:
    return f"{number:08d}.BIN"


class LogFolder:
    """The numbered logs of one vehicle.

    Parameters
    ----------
    path : Path or None
        The folder; created with the first log (a vehicle never armed leaves none). ``None``:
        a fresh temporary folder, made when :attr:`path` is first needed.
    remove_at_close : bool
        Remove the folder and its logs at :meth:`close` (``--state off``).
    """

    def __init__(self, path: Path | None, remove_at_close: bool = False) -> None:
        self._path = None if path is None else Path(path)
        self.remove_at_close = remove_at_close

    @classmethod
    def temporary(cls) -> LogFolder:
        """A temporary folder, made with the first log, removed at :meth:`close`."""
        return cls(None, remove_at_close=True)

    @property
    def path(self) -> Path:
        """The folder (a temporary one is made here, the first time it is needed)."""
        if self._path is None:
            self._path = Path(tempfile.mkdtemp(prefix="amsim-logs-"))
        return self._path

    def logs(self) -> list[LogFile]:
        """The logs, oldest (lowest number) first."""
        if self._path is None:
            return []
        out = []
        try:
            entries = list(os.scandir(self.path))
        except OSError:
            return []
        for entry in entries:
            m = _NAME.match(entry.name)
            if m is None or not entry.is_file():
                continue
            try:
                st = entry.stat()
            except OSError:
                continue
            out.append(LogFile(int(m.group(1)), Path(entry.path), st.st_size, int(st.st_mtime)))
        return sorted(out, key=lambda f: f.number)

    def last_number(self) -> int:
        """The newest log's number: LASTLOG.TXT, or the highest on disk (0: none yet)."""
        if self._path is None:
            return 0
        on_disk = max((f.number for f in self.logs()), default=0)
        try:
            text = (self.path / LASTLOG).read_text(encoding="ascii").strip()
            stored = int(text) if text.isdigit() else 0
        except (OSError, UnicodeDecodeError):
            stored = 0
        return max(on_disk, stored)

    def new_log_path(self) -> tuple[int, Path]:
        """The number and path of the next log; LASTLOG.TXT says it (written first, as
        ArduPilot does). After 65535 the numbering starts again at 1."""
        number = self.last_number() % MAX_LOG_NUMBER + 1
        with contextlib.suppress(OSError):
            self.path.mkdir(parents=True, exist_ok=True)
        with contextlib.suppress(OSError):
            (self.path / LASTLOG).write_text(f"{number}\r\n", encoding="ascii")
        return number, self.path / log_name(number)

    def erase(self, keep: int | None = None) -> int:
        """Remove every log except number ``keep`` (the one being written); returns how many.
        LASTLOG.TXT goes too when nothing is kept, so numbering restarts at 1."""
        removed = 0
        for f in self.logs():
            if f.number == keep:
                continue
            with contextlib.suppress(OSError):
                f.path.unlink()
                removed += 1
        if keep is None:
            with contextlib.suppress(OSError):
                (self.path / LASTLOG).unlink()
        return removed

    def close(self) -> None:
        if self.remove_at_close and self._path is not None:
            shutil.rmtree(self._path, ignore_errors=True)
