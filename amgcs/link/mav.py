"""The one place amgcs imports pymavlink: ``mavutil`` for links by URL and ``.tlog`` files,
set to MAVLink 2 and the ``all`` dialect -- the dialect module :mod:`amsim.mavlink.dialect`
gives every other module its numbers, names and message classes (the same module object)."""

from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil

mavutil.set_dialect("all")

__all__ = ["mavutil"]
