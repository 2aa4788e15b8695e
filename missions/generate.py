"""Write the cross-environment missions of this folder from their item lists.

Run ``python missions/generate.py`` after changing a list below; ``tests/test_missions.py``
checks the committed files are what this script writes. Positions are local north/east
metres from the default home (see README.md) and are written as latitude/longitude with
the vehicle's own geodesy (:meth:`amsim.geo.Home.lla_from_ned`: WGS-84 radii at home), so a
waypoint "35 m east" is 35 m east in the vehicle's frame; the lake they use is the default world's
(``amsim/data/default_world.toml``: an ellipse centred 60 m east of home, east 20..100 m,
north -30..30 m).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from amsim.geo import Home
from amsim.mavlink.dialect import mavlink
from amsim.mission_files import DEFAULT_HOME, MissionItem, MissionPlan, save

HERE = Path(__file__).resolve().parent
NAV_WAYPOINT, NAV_LAND, NAV_TAKEOFF = (mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_CMD_NAV_LAND,
                                       mavlink.MAV_CMD_NAV_TAKEOFF)
REL = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
HOME = Home(*DEFAULT_HOME)


def _at(command: int, north_m: float, east_m: float, alt_m: float, p1: float = 0.0,
        p2: float = 0.0) -> MissionItem:
    lat, lon, _ = HOME.lla_from_ned(north_m, east_m, 0.0)
    return MissionItem.from_params(command, REL, (p1, p2, 0.0, math.nan, round(lat, 7), round(lon, 7), alt_m))


def takeoff(north_m: float, east_m: float, alt_m: float) -> MissionItem:
    return _at(NAV_TAKEOFF, north_m, east_m, alt_m)


def waypoint(north_m: float, east_m: float, alt_m: float = 0.0, radius_m: float = 0.5) -> MissionItem:
    return _at(NAV_WAYPOINT, north_m, east_m, alt_m, p2=radius_m)


def land(north_m: float, east_m: float) -> MissionItem:
    return _at(NAV_LAND, north_m, east_m, 0.0)


#: name -> (items, what it shows)
MISSIONS: dict[str, tuple[tuple[MissionItem, ...], str]] = {
    "fly_sail_drive": ((
        takeoff(0, 0, 2.5),            # 0 ground -> air
        waypoint(0, 35, 3.0),          # 1 fly over the lake
        land(0, 35),                   # 2 air -> water: splash-down, SAIL
        waypoint(0, 85, radius_m=1.0),  # 3 sail across
        waypoint(0, 108),              # 4 water -> ground: beach at the east shore, DRIVE on
        takeoff(0, 108, 3.0),          # 5 ground -> air
        waypoint(-10, 10, 3.0),        # 6 fly back over the lake to the west shore
        land(-10, 10),                 # 7 air -> ground: touchdown, DRIVE
        waypoint(0, 0),                # 8 drive home
    ), "the headline mission: take off, fly to the lake, land on the water, sail across, "
       "beach and drive, take off, fly back, land on the ground, drive home"),
    "amphibious_loop": ((
        waypoint(0, 12),               # 0 drive to the west shore
        waypoint(0, 50, radius_m=1.0),  # 1 drive into the water (DRIVE -> SAIL) and sail on
        waypoint(-20, 105),            # 2 beach at the south-east shore (SAIL -> DRIVE)
        waypoint(-35, 60),             # 3 drive round the south of the lake
        waypoint(-30, 10),             # 4 past its south-west end
        waypoint(0, 0),                # 5 drive home
    ), "surface only: drive into the lake, sail, beach, drive home (NAV_SHORE = 1)"),
}


def plan_of(items: tuple[MissionItem, ...]) -> MissionPlan:
    first = dataclasses.replace(items[0], current=1)
    return MissionPlan(items=(first, *items[1:]), planned_home=DEFAULT_HOME)


def main() -> None:
    for name, (items, _) in MISSIONS.items():
        for ext in (".plan", ".waypoints"):
            save(plan_of(items), HERE / f"{name}{ext}")
            print(f"wrote missions/{name}{ext}")


if __name__ == "__main__":
    main()
