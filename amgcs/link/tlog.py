"""Telemetry logs: pymavlink's ``.tlog`` format, each frame after an 8-byte big-endian UNIX
time in microseconds whose two low bits are the link number (0 here), as pymavlink's
``mavfile.setup_logfile``, MAVProxy and QGC write them.

Reading is pymavlink's own (``mavutil.mavlogfile``). Writing is :class:`TlogWriter`:
pymavlink's writer (``setup_logfile``) serves TCP and serial links only -- its UDP link
(``mavudp.recv_msg``) never writes to it -- and ``mavlogfile(write=True)`` writes bytes
without timestamps; so the link hands every frame it receives to a :class:`TlogWriter`.
"""

from __future__ import annotations

import os
import struct
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from amgcs.link.errors import TlogError
from amgcs.link.mav import mavutil
from amsim.mavlink.dialect import mavlink

__all__ = ["TlogWriter", "iter_tlog"]

_TIME = struct.Struct(">Q")
_LINK_BITS = 3  # the low bits of a tlog timestamp: the link number (pymavlink's mavlogfile._link)


class TlogWriter:
    """Write received frames as a pymavlink ``.tlog`` (replacing the file).

    Parameters
    ----------
    path : path-like
        The file.
    clock : callable
        UNIX time in seconds (``time.time``).

    Attributes
    ----------
    frames : int
        Frames written.

    Raises
    ------
    TlogError
        If the file cannot be written.
    """

    def __init__(self, path: str | os.PathLike[str], clock: Callable[[], float] = time.time) -> None:
        self.path = Path(path)
        self._clock = clock
        try:
            self._file = open(self.path, "wb")  # noqa: SIM115 (closed by close())
        except OSError as exc:
            raise TlogError(f"{self.path}: cannot write: {exc.strerror or exc}") from None
        self.frames = 0

    def write(self, msg: Any, when_s: float | None = None) -> None:
        """Append one message (its bytes exactly as received) at ``when_s`` (default now)."""
        usec = int((self._clock() if when_s is None else when_s) * 1e6) & ~_LINK_BITS
        self._file.write(_TIME.pack(usec) + bytes(msg.get_msgbuf()))
        self.frames += 1

    def close(self) -> None:
        """Flush and close."""
        if not self._file.closed:
            self._file.close()


def iter_tlog(path: str | os.PathLike[str]) -> Iterator[Any]:
    """Messages of a ``.tlog`` in order; each has ``_timestamp`` (UNIX seconds).

    Raises
    ------
    TlogError
        If the file cannot be read or holds no MAVLink frame.
    """
    name = os.fspath(path)
    if not os.path.isfile(name):
        raise TlogError(f"{name}: no such file")
    try:
        log = mavutil.mavlogfile(name, robust_parsing=True)
    except OSError as exc:
        raise TlogError(f"{name}: cannot read: {exc.strerror or exc}") from None
    count = 0
    try:
        while True:
            try:
                msg = log.recv_msg()
            except (struct.error, ValueError, IndexError, mavlink.MAVError):
                break
            if msg is None:
                break
            if msg.get_type() == "BAD_DATA":
                continue
            count += 1
            yield msg
    finally:
        log.close()
    if count == 0:
        raise TlogError(f"{name}: no MAVLink messages in this file (not a .tlog?)")
