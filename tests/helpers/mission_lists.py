"""Sample mission, fence and rally lists, their comparison field by field, and their
upload/check through a :class:`~tests.helpers.gcs.Gcs` (the state store tests)."""

from __future__ import annotations

import math

import pytest

from amsim.mavlink.mission_items import MissionItem
from tests.helpers.gcs import Gcs, M

MISSION, FENCE, RALLY = M.MAV_MISSION_TYPE_MISSION, M.MAV_MISSION_TYPE_FENCE, M.MAV_MISSION_TYPE_RALLY
LAT0, LON0 = 473977420, 85455940  # the default home, degE7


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
