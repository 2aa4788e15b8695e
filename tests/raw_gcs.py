"""A ground station on one raw TCP connection, for tests that kill the vehicle under it.

pymavlink encodes and parses; there are no reconnects and no retries, so when the vehicle
dies the socket ends (:class:`VehicleGoneError`) and the test knows exactly which answers
it had received before. Also sample mission, fence and rally lists and their comparison.
"""

from __future__ import annotations

import math
import socket
import time
from collections import deque

import pytest
from pymavlink import mavutil

from amsim.mavlink.mission_items import MissionItem

mavutil.set_dialect("all")
M = mavutil.mavlink
MISSION, FENCE, RALLY = M.MAV_MISSION_TYPE_MISSION, M.MAV_MISSION_TYPE_FENCE, M.MAV_MISSION_TYPE_RALLY
LAT0, LON0 = 473977420, 85455940  # the default home, degE7


class VehicleGoneError(Exception):
    """The vehicle's TCP connection ended (it was killed or stopped)."""


class Gcs:
    """A ground station on one TCP connection: send a message, wait for an answer."""

    KEEP = frozenset({"PARAM_VALUE", "MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK",
                      "MISSION_COUNT", "MISSION_ITEM_INT", "STATUSTEXT", "COMMAND_ACK"})

    def __init__(self, port: int, timeout_s: float = 30.0) -> None:
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=timeout_s)
        self.mav = M.MAVLink(None, srcSystem=250, srcComponent=190)
        self.mav.robust_parsing = True
        self.inbox: deque = deque(maxlen=2000)
        self.texts: list[str] = []
        self.timeout_s = timeout_s

    def close(self) -> None:
        self.sock.close()

    def send(self, msg) -> None:
        try:
            self.sock.sendall(msg.pack(self.mav))
        except OSError as exc:
            raise VehicleGoneError(str(exc)) from None

    def recv(self, kind: str | tuple[str, ...], pred=lambda m: True):
        """The first message of ``kind`` (or one of several kinds) that ``pred`` accepts."""
        kinds = (kind,) if isinstance(kind, str) else kind
        deadline = time.monotonic() + self.timeout_s
        while time.monotonic() < deadline:
            for m in list(self.inbox):
                if m.get_type() in kinds and pred(m):
                    self.inbox.remove(m)
                    return m
            self.pump()
        raise AssertionError(f"no {kind} in {self.timeout_s} s")

    def pump(self) -> None:
        """Read what has arrived (STATUSTEXT kept in ``texts``)."""
        try:
            data = self.sock.recv(65536)
        except (ConnectionResetError, BrokenPipeError) as exc:
            raise VehicleGoneError(str(exc)) from None
        except TimeoutError:
            return
        if not data:
            raise VehicleGoneError("EOF")
        for m in self.mav.parse_buffer(data) or []:
            if m.get_type() == "STATUSTEXT":
                self.texts.append(m.text)
            if m.get_type() in self.KEEP:
                self.inbox.append(m)

    # ------------------------------------------------------------------ protocols
    def param_set(self, name: str, value: float) -> float:
        self.send(M.MAVLink_param_set_message(1, 1, name.encode(), value, M.MAV_PARAM_TYPE_REAL32))
        return self.recv("PARAM_VALUE", lambda m: m.param_id == name).param_value

    def param_get(self, name: str) -> float:
        self.send(M.MAVLink_param_request_read_message(1, 1, name.encode(), -1))
        return self.recv("PARAM_VALUE", lambda m: m.param_id == name).param_value

    def upload(self, items: list[MissionItem], mission_type: int) -> int:
        """The MISSION_ACK type of an upload of ``items``."""
        self.send(M.MAVLink_mission_count_message(1, 1, len(items), mission_type))
        while True:
            m = self.recv(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"),
                          lambda m: m.mission_type == mission_type)
            if m.get_type() == "MISSION_ACK":
                return m.type
            self.send(items[m.seq].to_mission_item_int(1, 1))

    def clear(self, mission_type: int) -> int:
        self.send(M.MAVLink_mission_clear_all_message(1, 1, mission_type))
        return self.recv("MISSION_ACK", lambda m: m.mission_type == mission_type).type

    def download(self, mission_type: int) -> list[MissionItem]:
        self.send(M.MAVLink_mission_request_list_message(1, 1, mission_type))
        count = self.recv("MISSION_COUNT", lambda m: m.mission_type == mission_type).count
        items = []
        for seq in range(count):
            self.send(M.MAVLink_mission_request_int_message(1, 1, seq, mission_type))
            m = self.recv("MISSION_ITEM_INT", lambda m, s=seq: m.seq == s and m.mission_type == mission_type)
            items.append(MissionItem.from_mission_item_int(m))
        if count:
            self.send(M.MAVLink_mission_ack_message(1, 1, M.MAV_MISSION_ACCEPTED, mission_type))
        return items


def wp(seq: int, north_e7: int, east_e7: int = 0, alt_m: float = 3.0) -> MissionItem:
    return MissionItem(seq, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_CMD_NAV_WAYPOINT, 0, 1, 0.0, 0.5,
                       0.0, math.nan, LAT0 + north_e7, LON0 + east_e7, alt_m, MISSION)


def sample_lists() -> dict[int, list[MissionItem]]:
    mission = [MissionItem(0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_CMD_NAV_TAKEOFF, 0, 1, 0, 0, 0,
                           math.nan, LAT0, LON0, 2.5, MISSION),
               wp(1, 300), wp(2, 300, 400),
               MissionItem(3, M.MAV_FRAME_MISSION, M.MAV_CMD_DO_CHANGE_SPEED, 0, 1, 1.0, 1.5, -1.0,
                           math.nan, 0, 0, 0.0, MISSION),
               MissionItem(4, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_CMD_NAV_LAND, 0, 1, 0, 0, 0,
                           math.nan, LAT0, LON0, 0.0, MISSION)]
    corners = [(-2000, -2000), (-2000, 2000), (2000, 2000), (2000, -2000)]
    fence = [MissionItem(i, M.MAV_FRAME_GLOBAL, M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, 0, 1,
                         4.0, 0, 0, 0, LAT0 + n, LON0 + e, 0.0, FENCE) for i, (n, e) in enumerate(corners)]
    rally = [MissionItem(i, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_CMD_NAV_RALLY_POINT, 0, 1, 0, 0, 0,
                         0, LAT0 + 500 * (i + 1), LON0 - 300, 5.0, RALLY) for i in range(2)]
    return {MISSION: mission, FENCE: fence, RALLY: rally}


def same(a: list[MissionItem], b: list[MissionItem]) -> bool:
    """Equal field by field, NaN equal to NaN."""
    def key(it: MissionItem):
        return tuple("nan" if isinstance(v, float) and math.isnan(v) else v
                     for v in (it.seq, it.frame, it.command, it.autocontinue, it.param1, it.param2,
                               it.param3, it.param4, it.x, it.y, it.z, it.mission_type))
    return [key(i) for i in a] == [key(i) for i in b]


def upload_all(gcs: Gcs, lists) -> None:
    for t, items in lists.items():
        assert gcs.upload(items, t) == M.MAV_MISSION_ACCEPTED


def check_all(gcs: Gcs, lists, params: dict[str, float]) -> None:
    for t, items in lists.items():
        assert same(gcs.download(t), items), t
    for name, value in params.items():
        assert gcs.param_get(name) == pytest.approx(value), name
