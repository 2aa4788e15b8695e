"""The mission executor (DESIGN §4): a table from MAV_CMD to the handler that runs the item.

Each handler takes the autopilot, the item and whether the item just started, and says
whether the item is complete; ``DO_`` items complete at once, so one update may run several.
The executor's state (current item, phase, jump counters) lives in :class:`MissionExecutor`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from amsim.actuators import Environment
from amsim.autopilot.land_detector import lift_shortfall
from amsim.autopilot.types import ItemPhase, MissionEvent, Severity
from amsim.geo import Home
from amsim.mavlink.mission_items import MissionItem
from amsim.mavlink.modes import Mode
from amsim.physics import state as ix

# MAV_CMD numbers of the mission items the vehicle flies (DESIGN §4)
NAV_WAYPOINT, NAV_LOITER_TIME, NAV_RETURN_TO_LAUNCH, NAV_LAND, NAV_TAKEOFF = 16, 19, 20, 21, 22
NAV_DELAY, DO_SET_MODE, DO_JUMP, DO_CHANGE_SPEED = 93, 176, 177, 178
NAV_LOITER_UNLIM, NAV_LOITER_TURNS, DO_SET_HOME, DO_LAND_START = 17, 18, 179, 189
FRAME_GLOBAL, FRAME_MISSION, FRAME_GLOBAL_REL, FRAME_GLOBAL_INT, FRAME_GLOBAL_REL_INT = 0, 2, 3, 5, 6
_GLOBAL_FRAMES = (FRAME_GLOBAL, FRAME_GLOBAL_INT, FRAME_GLOBAL_REL, FRAME_GLOBAL_REL_INT)
#: the items whose completion is announced ("Reached item #n")
NAV_ITEMS = (NAV_WAYPOINT, NAV_TAKEOFF, NAV_LAND, NAV_LOITER_TIME, NAV_DELAY, NAV_RETURN_TO_LAUNCH,
             NAV_LOITER_TURNS)
_LEAD_RAD = math.radians(30.0)  # a circling vehicle aims this far ahead on its circle

# enum members read every control period, looked up once (a member read from its class
# costs ~0.1 us in Python 3.11, a module global ~0.01 us)
_START, _RUNNING, _HOLDING = ItemPhase.START, ItemPhase.RUNNING, ItemPhase.HOLDING
_AIR = Environment.AIR


class MissionExecutor:
    """Where the mission is: its items, the current one and its phase."""

    def __init__(self) -> None:
        self.items: tuple[MissionItem, ...] = ()
        self.seq = 0
        self.done = False
        self.phase = ItemPhase.START
        self.phase_until_s = 0.0
        self.jumps_left: dict[int, int] = {}
        self.paused = False  # DO_PAUSE_CONTINUE 0: hold, the current item waits
        self.circled_rad = 0.0  # NAV_LOITER_TURNS: the angle flown around the centre so far
        self.bearing_rad = 0.0  # ... and the vehicle's last bearing from the centre
        # the last item converted (item_ned asks every update): item, origin, home, (n, e, d)
        self.ned_memo: tuple | None = None

    def land_start_seq(self) -> int | None:
        """The first DO_LAND_START marker's index (None if the mission has none)."""
        return next((i for i, it in enumerate(self.items) if it.command == DO_LAND_START), None)

    def load(self, items: tuple[MissionItem, ...]) -> None:
        """Replace the mission (already validated and complete), from its first item."""
        self.items = tuple(items)
        self.seq = 0
        self.done = False
        self.phase = ItemPhase.START
        self.jumps_left = {}
        self.paused = False

    def step(self, ap) -> None:
        """Run the current item (every autopilot update in AUTO)."""
        if self.paused:
            return
        for _ in range(len(self.items) + 1):  # DO_ items complete at once
            if self.seq >= len(self.items):
                if not self.done:
                    self.done = True
                    ap.say("Mission complete")
                    ap._set_mode(Mode.HOLD)
                    ap._hold_here()
                return
            item = self.items[self.seq]
            start = self.phase is _START
            if start:
                self.phase = _RUNNING
            if not HANDLERS.get(item.command, _unknown)(ap, item, start):
                return
            ap.reached.append(MissionEvent(ap.time_s, item.seq))
            if item.command in NAV_ITEMS:
                ap.say(f"Reached item #{item.seq}")
            self.seq += 1
            self.phase = ItemPhase.START


def item_ned(ap, item: MissionItem) -> tuple[float, float, float | None]:
    """North, east (m) and down (m, or None when the item has no altitude)."""
    memo = ap.executor.ned_memo  # the last item converted, while origin and home stay
    if (memo is not None and memo[0] is item and memo[1] is ap.origin
            and memo[2] is ap.home):
        return memo[3]
    if item.frame in _GLOBAL_FRAMES:
        here = item.x == 0 and item.y == 0
        if here:
            n, e = float(ap.xe[ix.N]), float(ap.xe[ix.E])
        else:
            origin = ap.origin
            n, e, _ = origin.ned_from_lla(item.x / 1e7, item.y / 1e7, origin.alt_m)
        if item.frame in (FRAME_GLOBAL, FRAME_GLOBAL_INT):
            d = ap.origin.alt_m - item.z
        else:
            d = ap.home_ned[2] - item.z
        if not here:  # a position of its own: the same until the item, origin or home change
            ap.executor.ned_memo = (item, ap.origin, ap.home, (n, e, d))
        return n, e, d
    return float(ap.xe[ix.N]), float(ap.xe[ix.E]), None


def _takeoff(ap, item: MissionItem, start: bool) -> bool:
    nav = ap.params.nav
    _, _, d = item_ned(ap, item)
    alt = -d if d is not None and -d > 0 else nav.takeoff_alt_m
    if start:
        ap._begin_takeoff(min(alt, ap.params.limits.altitude_max_m))
    return ap.airborne and abs(ap.xe[ix.D] - ap._target[2]) < nav.arrive_alt_m


def _waypoint(ap, item: MissionItem, start: bool) -> bool:
    nav, ex = ap.params.nav, ap.executor
    n, e, d = item_ned(ap, item)
    xe = ap.nav.estimate
    if start:
        if d is not None and not ap.airborne and not _take_off_for(ap, item, d):
            return False
        keep_d = xe[ix.D] if (d is None or not ap.airborne) else d
        ap._target = np.array([n, e, keep_d, xe[ix.YAW]])
    if ex.phase is _HOLDING:
        return ap.time_s >= ex.phase_until_s
    radius = item.param2 if item.param2 > 0 else nav.wp_radius_m
    if not math.hypot(xe[ix.N] - n, xe[ix.E] - e) <= radius:  # on the way (or NaN)
        return False
    if ap.plant.env is not _AIR or abs(xe[ix.D] - ap._target[2]) < nav.arrive_alt_m:
        if item.param1 > 0:
            ex.phase = ItemPhase.HOLDING
            ex.phase_until_s = ap.time_s + item.param1
            return False
        return True
    return False


def _take_off_for(ap, item: MissionItem, d: float) -> bool:
    """A waypoint above the surface while the vehicle is on it: take off to its altitude
    and fly there, as PX4 does (docs/environments.md); without lift, stop in HOLD. False
    when the item cannot go on."""
    above_m = ap._surface_d_est() - d
    if above_m <= ap.params.nav.arrive_alt_m:
        return True  # at the surface: driven or sailed there
    shortfall = lift_shortfall(ap.params)
    if shortfall:
        ap.say(f"Item #{item.seq}: {above_m:.1f} m above the surface, no lift: {shortfall}",
               Severity.WARNING)
        ap._set_mode(Mode.HOLD)
        ap._hold_here()
        return False
    ap.say(f"Item #{item.seq}: waypoint {above_m:.1f} m above the surface: taking off",
           Severity.NOTICE)
    ap._begin_takeoff(min(above_m, ap.params.limits.altitude_max_m))
    return True


def _land(ap, item: MissionItem, start: bool) -> bool:
    if start:
        if not ap.airborne:
            return True
        n, e, _ = item_ned(ap, item)
        ap._begin_land(n, e)
    return not ap.airborne


def _wait(ap, item: MissionItem, start: bool) -> bool:
    """NAV_LOITER_TIME and NAV_DELAY: hold here ``param1`` seconds."""
    ex = ap.executor
    if start:
        ap._hold_here()
        ex.phase_until_s = ap.time_s + max(item.param1, 0.0)
    return ap.time_s >= ex.phase_until_s


def _return(ap, item: MissionItem, start: bool) -> bool:
    if start:
        ap._return_home = True
        ap._rtl_begin()
    return not ap._return_home


def _change_speed(ap, item: MissionItem, start: bool) -> bool:
    outcome = ap.set_speed(item.param2, item.param1)
    if not outcome.ok:
        ap.say(f"DO_CHANGE_SPEED ignored: {outcome.reason}", Severity.WARNING)
    return True


def _jump(ap, item: MissionItem, start: bool) -> bool:
    ex = ap.executor
    target, repeat = int(item.param1), int(item.param2)
    left = ex.jumps_left.setdefault(item.seq, repeat)
    if left != 0:
        if left > 0:
            ex.jumps_left[item.seq] = left - 1
        ex.seq = target - 1  # +1 when this item completes
    return True


def _set_mode(ap, item: MissionItem, start: bool) -> bool:
    """DO_SET_MODE inside AUTO: DRIVE/SAIL/FLY choose locomotion and AUTO goes on;
    any other mode is switched to and leaves AUTO (as ArduPilot does)."""
    try:
        mode = Mode.from_do_set_mode(item.param2, item.param3)
    except ValueError:
        ap.say(f"Item #{item.seq}: unknown mode", Severity.WARNING)
        return True
    if mode in (Mode.DRIVE, Mode.SAIL, Mode.FLY):
        reason = ap._mode_refusal(mode)
        if reason:
            ap.say(f"Item #{item.seq}: {mode.name} refused: {reason}", Severity.WARNING)
            ap._set_mode(Mode.HOLD)
            ap._hold_here()
            return False
        return True
    ap.set_mode(mode)
    return False


def _loiter_unlim(ap, item: MissionItem, start: bool) -> bool:
    """NAV_LOITER_UNLIM: go to the item's position (here if it has none) and stay there
    until the mission is moved on (MISSION_SET_CURRENT, a mode change)."""
    if start:
        n, e, d = item_ned(ap, item)
        xe = ap.xe
        ap._target = np.array([n, e, xe[ix.D] if d is None or not ap.airborne else d, xe[ix.YAW]])
    return False


def _loiter_turns(ap, item: MissionItem, start: bool) -> bool:
    """NAV_LOITER_TURNS: by air, circle the item's position ``param1`` turns at radius
    ``param3`` m (negative: counter-clockwise, as the MAVLink spec says; 0: NAV_LOIT_R); on
    the surface go there and hold as long as the turns would take at NAV_FLY_SPD."""
    nav, ex, xe = ap.params.nav, ap.executor, ap.xe
    n, e, d = item_ned(ap, item)
    radius = abs(item.param3) or nav.loiter_radius_m
    turns_rad = 2.0 * math.pi * max(item.param1, 0.0)
    if start:
        keep_d = xe[ix.D] if (d is None or not ap.airborne) else d
        ap._target = np.array([n, e, keep_d, xe[ix.YAW]])
        ex.circled_rad = 0.0
        ex.bearing_rad = math.atan2(xe[ix.E] - e, xe[ix.N] - n)
    if not ap.airborne:
        return _surface_hold_turns(ap, n, e, turns_rad * radius / nav.fly_speed_m_s)
    dist = math.hypot(xe[ix.N] - n, xe[ix.E] - e)
    if ex.phase is not ItemPhase.HOLDING:  # on the way to the circle
        if abs(dist - radius) > nav.wp_radius_m and ex.circled_rad == 0.0:
            bearing = math.atan2(xe[ix.E] - e, xe[ix.N] - n)
            ap._target[:2] = n + radius * math.cos(bearing), e + radius * math.sin(bearing)
            return False
        ex.phase = ItemPhase.HOLDING
        ex.bearing_rad = math.atan2(xe[ix.E] - e, xe[ix.N] - n)
    sense = -1.0 if item.param3 < 0 else 1.0  # clockwise seen from above: bearing grows
    bearing = math.atan2(xe[ix.E] - e, xe[ix.N] - n)
    step = (bearing - ex.bearing_rad + math.pi) % (2.0 * math.pi) - math.pi
    ex.circled_rad += max(sense * step, 0.0)
    ex.bearing_rad = bearing
    if ex.circled_rad >= turns_rad:
        return True
    aim = bearing + sense * _LEAD_RAD
    ap._target[:2] = n + radius * math.cos(aim), e + radius * math.sin(aim)
    return False


def _surface_hold_turns(ap, n: float, e: float, hold_s: float) -> bool:
    ex, xe = ap.executor, ap.xe
    if ex.phase is ItemPhase.HOLDING:
        return ap.time_s >= ex.phase_until_s
    if math.hypot(xe[ix.N] - n, xe[ix.E] - e) <= ap.params.nav.wp_radius_m:
        ex.phase = ItemPhase.HOLDING
        ex.phase_until_s = ap.time_s + hold_s
    return False


def _set_home(ap, item: MissionItem, start: bool) -> bool:
    """DO_SET_HOME: ``param1`` 1 here, else the item's latitude, longitude and altitude
    (AMSL, or above the current home in a relative frame)."""
    if item.param1 >= 0.5:
        lat, lon, alt = ap.origin.lla_from_ned(float(ap.xe[ix.N]), float(ap.xe[ix.E]),
                                               float(ap.xe[ix.D]))
    elif item.frame in _GLOBAL_FRAMES and not (item.x == 0 and item.y == 0):
        lat, lon = item.x / 1e7, item.y / 1e7
        alt = item.z if item.frame in (FRAME_GLOBAL, FRAME_GLOBAL_INT) else ap.home.alt_m + item.z
    else:
        ap.say(f"Item #{item.seq}: DO_SET_HOME without a position", Severity.WARNING)
        return True
    ap.set_home(Home(lat, lon, alt, ap.home.heading_deg))
    return True


def _unknown(ap, item: MissionItem, start: bool) -> bool:
    return True  # an item the vehicle does not fly completes at once


HANDLERS: dict[int, Callable[..., bool]] = {
    NAV_TAKEOFF: _takeoff,
    NAV_WAYPOINT: _waypoint,
    NAV_LAND: _land,
    NAV_LOITER_TIME: _wait,
    NAV_DELAY: _wait,
    NAV_RETURN_TO_LAUNCH: _return,
    DO_CHANGE_SPEED: _change_speed,
    DO_JUMP: _jump,
    DO_SET_MODE: _set_mode,
    NAV_LOITER_UNLIM: _loiter_unlim,
    NAV_LOITER_TURNS: _loiter_turns,
    DO_SET_HOME: _set_home,
    DO_LAND_START: _unknown,  # a marker: MAV_CMD_DO_LAND_START jumps here
}
"""MAV_CMD -> handler ``(autopilot, item, start) -> complete``."""
