"""A pymavlink connection to the vehicle as a test drives it: ``connect``, ``wait_for``,
``command`` and a mission upload, bounded by :data:`TIMEOUT_S` (a generous bound on
polling, never an assertion on speed)."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable

from pymavlink import mavutil

mavutil.set_dialect("all")
M = mavutil.mavlink
TIMEOUT_S = 60.0


def custom_mode(main: int, sub: int) -> int:
    """HEARTBEAT ``custom_mode`` of a (main, sub) mode (PX4 layout)."""
    return (main << 16) | (sub << 24)


def connect(url: str, key: bytes | None = None, accept_all: bool = False) -> mavutil.mavfile:
    """A pymavlink GCS (250/190) on ``url``, once the vehicle's first heartbeat is in; with
    ``key`` it signs (and drops what is not signed with it, unless ``accept_all``)."""
    conn = mavutil.mavlink_connection(url, source_system=250, source_component=190,
                                      robust_parsing=True)
    if key is not None:
        conn.setup_signing(key, sign_outgoing=True,
                           allow_unsigned_callback=(lambda *_: True) if accept_all else None)
    hb = conn.wait_heartbeat(timeout=TIMEOUT_S)  # on udpin: we then answer to its address
    assert hb is not None, "no heartbeat"
    return conn


def wait_for(conn, kind: str | Iterable[str], pred: Callable = lambda m: True,
             timeout: float = TIMEOUT_S, seen: list | None = None, sysid: int | None = None):
    """The first message of ``kind`` (a type or several) that ``pred`` accepts, from system
    ``sysid`` (None: any). Every message read goes to ``seen`` when given; STATUSTEXT also to
    ``conn.texts``."""
    kinds = {kind} if isinstance(kind, str) else set(kind)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        m = conn.recv_match(blocking=True, timeout=0.5)
        if m is None:
            continue
        if seen is not None:
            seen.append(m)
        if m.get_type() == "STATUSTEXT":
            conn.texts = [*getattr(conn, "texts", []), m]
        if m.get_type() in kinds and (sysid is None or m.get_srcSystem() == sysid) and pred(m):
            return m
    raise AssertionError(f"no {kind} matching in {timeout} s")


def command(conn, cmd: int, *params: float, confirmation: int = 0, sysid: int | None = None) -> int:
    """COMMAND_LONG to 1/1; the result of its COMMAND_ACK."""
    p = list(params) + [0.0] * (7 - len(params))
    conn.mav.command_long_send(1, 1, cmd, confirmation, *p)
    return wait_for(conn, "COMMAND_ACK", lambda m: m.command == cmd, sysid=sysid).result


def upload_mission(conn, items) -> int:
    """Upload pymavlink mission items (lat/lon in degrees, as ``mavwp`` loads them) as
    MISSION_ITEM_INT; the MISSION_ACK type."""
    conn.mav.mission_count_send(1, 1, len(items), M.MAV_MISSION_TYPE_MISSION)
    while True:
        m = wait_for(conn, ["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"])
        if m.get_type() == "MISSION_ACK":
            return m.type
        it = items[m.seq]
        conn.mav.mission_item_int_send(1, 1, m.seq, it.frame, it.command, it.current,
                                       it.autocontinue, it.param1, it.param2, it.param3,
                                       it.param4, int(it.x * 1e7), int(it.y * 1e7), it.z,
                                       M.MAV_MISSION_TYPE_MISSION)
