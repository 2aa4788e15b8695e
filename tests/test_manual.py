"""Manual control (DESIGN §8, docs/manual.md) in process, on sim time: the sticks move the
robot the commanded way in each environment and it holds when they are centred; stale input
counts as centred with a STATUSTEXT and MAN_FS_ACTION; FLY on a surface takes off on
throttle."""

from __future__ import annotations

import dataclasses
import math

import pytest

from amsim.actuators import Environment
from amsim.autopilot.manual import Sticks, sticks_from_manual_control, sticks_from_rc
from amsim.geo import Home
from amsim.mavlink.modes import Mode
from amsim.params import Params
from amsim.physics import state as ix
from amsim.vehicle import Vehicle
from amsim.world import default_world

HOME = Home()


def _vehicle(params: Params | None = None) -> Vehicle:
    return Vehicle(params or Params(), HOME, default_world(HOME))


def _run(v: Vehicle, seconds: float, sticks: Sticks | None = None, until=lambda v: False,
         rate_hz: float = 25.0) -> bool:
    """Advance ``seconds`` of sim time, sending ``sticks`` at ``rate_hz`` (None: silent)."""
    every = max(1, round(50 / rate_hz))
    for i in range(round(seconds * 50)):
        if sticks is not None and i % every == 0:
            v.manual_input(sticks)
        v.advance()
        if until(v):
            return True
    return False


def _texts(v: Vehicle) -> list[str]:
    return [e.text for e in v.events]


def _flying(v: Vehicle) -> None:
    assert v.arm().ok and v.takeoff(2.5).ok
    assert _run(v, 15, until=lambda v: v.mode is Mode.FLY)
    _run(v, 3)


def test_stick_scaling_of_both_messages():
    assert sticks_from_manual_control(1000, -500, 1000, 0) == Sticks(1.0, -0.5, 1.0, 0.0)
    assert sticks_from_manual_control(0, 0, 500, 32767) == Sticks()  # INT16_MAX: invalid axis
    assert sticks_from_manual_control(0, 0, 0, 0).z == -1.0
    # RC: ch2 low is pitch forward; 0 and 65535 release a channel (centred)
    assert sticks_from_rc(1500, 1000, 1700, 2000) == Sticks(1.0, 0.0, 0.4, 1.0)
    assert sticks_from_rc(0, 65535, 0, 65535) == Sticks()
    assert Sticks(0.03, 1.2, -0.5, 0.0).clipped(0.05) == Sticks(0.0, 1.0, pytest.approx(-0.4737,
                                                                                          abs=1e-3), 0.0)


def test_fly_forward_right_climb_and_yaw_then_hold():
    v = _vehicle()
    _flying(v)
    v.x[ix.YAW] = v.nav.estimate[ix.YAW]  # facing north (yaw 0)
    n0, e0, d0 = v.x[ix.N], v.x[ix.E], v.x[ix.D]
    _run(v, 4, Sticks(x=1.0))  # full forward: north at up to NAV_FLY_SPD
    assert v.x[ix.N] - n0 > 4.0 and abs(v.x[ix.E] - e0) < 0.5
    assert v.velocity_ned_m_s[0] == pytest.approx(2.0, abs=0.3)
    _run(v, 3, Sticks())  # centred: stops and holds near where it was let go
    n1 = v.x[ix.N]
    _run(v, 5, Sticks())
    assert abs(v.x[ix.N] - n1) < 0.3 and math.hypot(*v.velocity_ned_m_s[:2]) < 0.1
    e1 = v.x[ix.E]
    _run(v, 3, Sticks(y=0.5))  # half right: east
    assert v.x[ix.E] - e1 > 1.5
    _run(v, 1.5, Sticks(z=1.0))  # throttle up: climb at NAV_CLIMB_SPD
    assert d0 - v.x[ix.D] > 1.2
    _run(v, 1.0, Sticks(r=0.5))  # yaw right at half MAN_YAW_RATE (1 rad/s): spin up, then
    yaw0 = v.x[ix.YAW]
    _run(v, 1.5, Sticks(r=0.5))
    assert 0.55 < (v.x[ix.YAW] - yaw0) < 0.9  # 0.5 rad/s over 1.5 s
    assert v.mode is Mode.FLY


def test_drive_throttle_is_forward_speed_and_yaw_turns():
    v = _vehicle()
    assert v.arm().ok and v.mode is Mode.DRIVE
    n0 = v.x[ix.N]
    _run(v, 4, Sticks(z=0.5))  # half throttle: 1 m/s of LIM_DRV_SPD 2 m/s, north
    assert v.x[ix.N] - n0 > 2.5
    assert v.velocity_ned_m_s[0] == pytest.approx(1.0, abs=0.2)
    _run(v, 2, Sticks())  # centre: stop
    n1 = v.x[ix.N]
    _run(v, 3, Sticks())
    assert abs(v.x[ix.N] - n1) < 0.2
    yaw0 = v.x[ix.YAW]
    _run(v, 1.0, Sticks(r=-0.5))  # yaw left, standing: turn in place
    assert -0.8 < (v.x[ix.YAW] - yaw0) < -0.2
    assert v.env is Environment.GROUND and v.mode is Mode.DRIVE


def test_sail_throttle_is_surge_and_yaw_turns():
    v = _vehicle()
    assert v.arm().ok and v.goto(0.0, 40.0).ok
    assert _run(v, 60, until=lambda v: v.env is Environment.WATER and v.x[ix.E] > 30.0)
    v.set_mode(Mode.SAIL)
    _run(v, 5)
    p0 = v.x[ix.N], v.x[ix.E]
    yaw0 = v.x[ix.YAW]
    _run(v, 6, Sticks(z=1.0))
    moved = (v.x[ix.N] - p0[0], v.x[ix.E] - p0[1])
    # the paper's P-only surge loop (eq. 47, SAIL_KP_A) balances its drag at 0.35 m/s
    assert math.hypot(*moved) > 1.5 and v.x[ix.U] > 0.3  # along its heading
    assert abs(math.atan2(moved[1], moved[0]) - yaw0) < 0.3
    _run(v, 3, Sticks(z=0.6, r=1.0))
    assert v.x[ix.YAW] - yaw0 > 0.5
    _run(v, 3, Sticks())  # centred: the pumps stop
    assert v.x[ix.U] < 0.15
    assert v.mode is Mode.SAIL


def test_fly_on_the_ground_takes_off_on_throttle():
    v = _vehicle()
    assert v.arm().ok
    assert not v.set_mode(Mode.FLY).ok  # no live input: TAKEOFF is the way up
    _run(v, 0.2, Sticks())
    assert v.set_mode(Mode.FLY).ok and v.mode is Mode.FLY and not v.airborne
    _run(v, 2, Sticks())  # centred: stays on the ground
    assert not v.airborne
    _run(v, 3, Sticks(z=0.8))
    assert v.airborne and v.height_above_surface_m > 1.5
    assert "Takeoff (manual)" in _texts(v)
    h = v.height_above_surface_m
    _run(v, 4, Sticks())
    assert abs(v.height_above_surface_m - h) < 0.5 and v.airborne


@pytest.mark.parametrize(("action", "mode"), [(0, Mode.FLY), (1, Mode.HOLD), (2, Mode.RTL), (3, Mode.LAND)])
def test_stale_input_counts_as_centred_and_the_loss_action_follows(action, mode):
    params = Params()
    params = dataclasses.replace(params, manual=dataclasses.replace(
        params.manual, timeout_s=0.5, loss_action=float(action)))
    v = _vehicle(params)
    _flying(v)
    _run(v, 1.0, Sticks(x=1.0))
    _run(v, 0.4)  # silent but not yet stale: still flying forward
    assert v.velocity_ned_m_s[0] > 1.0
    assert not any(t.startswith("Manual control lost") for t in _texts(v))
    _run(v, 0.3)
    assert "Manual control lost: no input for 0.5 s, sticks centred" in _texts(v)
    assert v.mode is mode
    if mode is Mode.FLY:
        _run(v, 5)
        assert math.hypot(*v.velocity_ned_m_s[:2]) < 0.2  # centred: it holds
    _run(v, 0.2, Sticks())
    assert "Manual control regained" in _texts(v)


def test_sticks_are_ignored_outside_fly_drive_and_sail():
    v = _vehicle()
    _flying(v)
    assert v.set_mode(Mode.HOLD).ok
    n0 = v.x[ix.N]
    _run(v, 3, Sticks(x=1.0, z=1.0))
    assert abs(v.x[ix.N] - n0) < 0.3 and v.mode is Mode.HOLD
    assert v.set_mode(Mode.FLY).ok  # the same input, now read
    _run(v, 3, Sticks(x=1.0))
    assert v.x[ix.N] - n0 > 2.0
