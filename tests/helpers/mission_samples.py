"""Mission-file samples the mission-file tests share: the shipped missions, a plan using
every kind of item, fence and rally (:func:`rich_plan`), items as files hold them."""

from __future__ import annotations

import math
import struct
from pathlib import Path

from amsim import mission_files as mf
from amsim.geo import Home
from amsim.mission_files import DEFAULT_HOME, FenceCircle, FencePolygon, MissionItem, MissionPlan

MISSIONS_DIR = Path(__file__).resolve().parent.parent.parent / "missions"
SHIPPED = ("paper_fly", "paper_drive", "paper_sail", "ground_hop")
NAN = math.nan


def same_float(a: float, b: float) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))


def f32(value: float) -> float:
    """The value as a MAVLink float field (float32) holds it."""
    if math.isnan(value):
        return NAN
    return struct.unpack("<f", struct.pack("<f", value))[0]


def item_of(command: int, frame: int, params, autocontinue: bool = True,
            current: bool = False) -> MissionItem:
    """An item as files hold it (the seven parameters, latitude/longitude in degrees)."""
    return MissionItem.from_params(command, frame, params, autocontinue=autocontinue, current=current)


def rich_plan() -> MissionPlan:
    lat0, lon0, _ = DEFAULT_HOME
    wp_lat, wp_lon, _ = Home().lla_from_ned(2.0, 2.0, 0.0)
    items = (
        item_of(22, 3, (0, 0, 0, NAN, lat0, lon0, 5.0), True, True),
        item_of(16, 3, (0, 0.5, 0, NAN, wp_lat, wp_lon, 5.0)),
        item_of(19, 3, (10, 0, 0, NAN, wp_lat, wp_lon, 5.0)),
        item_of(178, 2, (1, 1.0, -1, 0, 0, 0, 0)),
        item_of(177, 2, (1, 3, 0, 0, 0, 0, 0)),
        item_of(93, 2, (5, -1, -1, -1, 0, 0, 0)),
        item_of(21, 3, (0, 0, 0, NAN, wp_lat, wp_lon, 0.0)),
        mf.set_mode_item("DRIVE"),
        item_of(16, 0, (0, 0.5, 0, NAN, lat0, lon0, 488.0), False),
        item_of(20, 2, (0, 0, 0, 0, 0, 0, 0)),
    )
    fence = (
        FencePolygon(True, ((47.3970, 8.5450), (47.3985, 8.5450), (47.3985, 8.5465))),
        FencePolygon(False, ((47.3977, 8.5455), (47.3978, 8.5455), (47.3978, 8.5456), (47.3977, 8.5456))),
        FenceCircle(True, (lat0, lon0), 150.0),
        FenceCircle(False, (47.3980, 8.5460), 5.5),
    )
    rally = (
        item_of(5100, 3, (0, 0, 0, 0, 47.3979, 8.5457, 10.0), True, True),
        item_of(5100, 3, (0, 0, 0, 0, 47.3975, 8.5452, 12.5), True, False),
    )
    return MissionPlan(items, fence, rally, DEFAULT_HOME, 1.5, 2.5)
