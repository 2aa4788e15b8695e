"""Manual control (DESIGN §8, docs/manual.md): sticks → a setpoint, as PX4's Position mode
and Rover's manual modes feel.

Sticks come from MANUAL_CONTROL or RC_CHANNELS_OVERRIDE (:func:`sticks_from_manual_control`,
:func:`sticks_from_rc`), normalised to −1..1 (throttle too: centre 0). In FLY, DRIVE and
SAIL a deflected stick commands a velocity, a centred one holds where the vehicle was when
it was let go:

- FLY: x forward and y right up to NAV_FLY_SPD, z (throttle) climb up to NAV_CLIMB_SPD, r
  yaw rate up to MAN_YAW_RATE. On a surface (FLY accepted there while input is live),
  throttle above centre takes off.
- DRIVE, SAIL: throttle forward speed up to LIM_DRV_SPD / LIM_SAIL_SPD (centre and below:
  stop), r (or y, whichever is larger) turn rate up to MAN_YAW_RATE.

The velocity is flown as a carrot ahead of the estimate with the speed caps the plant's
controllers already take (:class:`amsim.plant.Setpoint`), the yaw as a heading integrated
at the commanded rate. Input older than MAN_TIMEOUT (sim time) counts as centred and is
announced once; MAN_FS_ACTION says what follows. Everything here sees the estimate only.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from amsim.actuators import Environment
from amsim.autopilot.types import LandedState, Severity
from amsim.mavlink.modes import Mode
from amsim.physics import state as ix
from amsim.physics.frames import R_BE, ssa
from amsim.plant import Setpoint

__all__ = ["MANUAL_MODES", "ManualControl", "Sticks", "sticks_from_manual_control",
           "sticks_from_rc"]

MANUAL_MODES = (Mode.FLY, Mode.DRIVE, Mode.SAIL)
"""The modes that take sticks."""

CARROT_S = 5.0  # the carrot leads the estimate by this many seconds of the commanded speed
CARROT_MIN_M = 3.0  # ... and by at least this far (the controllers' P loops saturate there)
STOPPED_M_S = 0.2  # let go, the hold point is taken once the estimate is this slow
DT_S = 0.02  # the control period the heading is integrated over


class Sticks(NamedTuple):
    """Stick positions, each −1..1 with 0 centred: ``x`` forward (pitch), ``y`` right
    (roll), ``z`` throttle (up), ``r`` yaw right."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    r: float = 0.0

    def clipped(self, deadzone: float) -> Sticks:
        """Each axis clipped to −1..1, inside ``deadzone`` 0 (rescaled so full stays 1)."""
        def axis(v: float) -> float:
            v = min(1.0, max(-1.0, v)) if math.isfinite(v) else 0.0
            if abs(v) <= deadzone:
                return 0.0
            return math.copysign((abs(v) - deadzone) / (1.0 - deadzone), v)
        return Sticks(*(axis(v) for v in self))

    @property
    def centred(self) -> bool:
        return not any(self)


CENTRED = Sticks()
_INT16_MAX = 32767  # MANUAL_CONTROL: "invalid" axis
_RC_IGNORE = (0, 65535)  # RC_CHANNELS_OVERRIDE: 0 release, UINT16_MAX ignore


def sticks_from_manual_control(x: int, y: int, z: int, r: int) -> Sticks:
    """MANUAL_CONTROL's axes (−1000..1000; z 0..1000 with 500 centre; INT16_MAX invalid →
    centred) as :class:`Sticks`."""
    def axis(v: int, centre: float = 0.0, half: float = 1000.0) -> float:
        return 0.0 if int(v) == _INT16_MAX else (float(v) - centre) / half
    return Sticks(axis(x), axis(y), axis(z, 500.0, 500.0), axis(r))


def sticks_from_rc(ch1: int, ch2: int, ch3: int, ch4: int) -> Sticks:
    """RC_CHANNELS_OVERRIDE ch1 roll, ch2 pitch, ch3 throttle, ch4 yaw (1000..2000 µs, 1500
    centre; 0 or 65535 = released → centred) as :class:`Sticks`. Pitch forward is a low
    ch2 (as on a transmitter and in ArduPilot's RC2)."""
    def axis(v: int) -> float:
        return 0.0 if int(v) in _RC_IGNORE else (float(v) - 1500.0) / 500.0
    return Sticks(-axis(ch2), axis(ch1), axis(ch3), axis(ch4))


class ManualControl:
    """The sticks of one vehicle and what they make of its setpoint.

    Attributes
    ----------
    sticks : Sticks
        The last input, after the dead zone.
    heard_s : float or None
        Sim time of the last input (None: none yet).
    stale : bool
        The input is older than MAN_TIMEOUT (announced once per loss).
    time_scale : float
        Sim seconds per wall second (the SITL sets it): a ground station sends on its own
        clock, so MAN_TIMEOUT stretches by it, as FS_GCS_TIMEOUT does.
    """

    def __init__(self) -> None:
        self.sticks = CENTRED
        self.heard_s: float | None = None
        self.stale = False
        self._announced = False  # "sticks in control" said
        self.time_scale = 1.0
        self._held = {"h": True, "v": True}  # axis groups holding a captured target
        self._psi_rad: float | None = None  # the heading the yaw stick steers

    def put(self, sticks: Sticks, now_s: float, deadzone: float) -> None:
        """A new input at sim time ``now_s``."""
        self.sticks = sticks.clipped(deadzone)
        self.heard_s = now_s

    def live(self, now_s: float, timeout_s: float) -> bool:
        """Input heard within the timeout (stretched by :attr:`time_scale`)."""
        return (self.heard_s is not None
                and now_s - self.heard_s <= timeout_s * max(1.0, self.time_scale))

    def check(self, ap) -> None:
        """The input-loss watch (each control period): stale input counts as centred, said
        once; MAN_FS_ACTION follows when armed in a manual mode."""
        mp = ap.params.manual
        if self.heard_s is None:
            return
        if self.live(ap.time_s, mp.timeout_s):
            if not self._announced:  # "Manual:": the prefix the Rerun view marks
                self._announced = True
                ap.say("Manual: sticks in control", Severity.INFO)
            if self.stale:
                self.stale = False
                ap.say("Manual: input regained", Severity.NOTICE)
            return
        if not self.stale:
            self.stale = True
            self.sticks = CENTRED
            ap.say(f"Manual: input lost: no input for {mp.timeout_s:g} s, sticks centred",
                   Severity.WARNING)
            if ap.armed and ap.mode in MANUAL_MODES:
                ap.failsafe_action(int(mp.loss_action))

    def setpoint(self, ap) -> Setpoint | None:
        """The setpoint the sticks ask for in a manual mode; None to let guidance decide
        (not a manual mode, disarmed, or nothing deflected since the last hold)."""
        if ap.mode not in MANUAL_MODES or not ap.armed or self.heard_s is None:
            self._psi_rad = None
            return None
        s = self.sticks
        if ap.airborne:
            return self._fly(ap, s)
        if ap.mode is Mode.FLY:
            return self._on_surface_in_fly(ap, s)
        return self._surface(ap, s)

    # ------------------------------------------------------------- per environment
    def _heading(self, ap, rate: float) -> float:
        """The heading the yaw stick steers: held, or turning at ``rate`` (rad/s), never
        more than 90 degrees ahead of the estimate."""
        psi = float(ap.xe[ix.YAW])
        if self._psi_rad is None:
            self._psi_rad = float(ap._target[3]) if ap.airborne else psi
        if rate != 0.0:
            lead = ssa(self._psi_rad + rate * DT_S - psi)
            self._psi_rad = psi + min(math.pi / 2, max(-math.pi / 2, lead))
        return float(ssa(self._psi_rad))

    def _fly(self, ap, s: Sticks) -> Setpoint | None:
        nav, mp, xe, t = ap.params.nav, ap.params.manual, ap.xe, ap._target
        if ap.landed_state is LandedState.LANDING:
            return None
        if s.centred and self._held["h"] and self._held["v"]:
            self._psi_rad = None  # nothing deflected: guidance holds (or flies a go-to)
            return None
        psi = self._heading(ap, s.r * mp.yaw_rate_rad_s)
        t[3] = psi
        v_ned = R_BE(xe[ix.ROLL], xe[ix.PITCH], xe[ix.YAW]) @ xe[ix.VEL_B]  # eq. 3
        vmax = ap.speeds.fly_m_s(ap.params)
        speed, climb = vmax, nav.climb_speed_m_s
        if s.x or s.y:  # eq. 3's yaw rotation, body x forward / y right -> north / east
            c, sn = math.cos(xe[ix.YAW]), math.sin(xe[ix.YAW])
            vn, ve = s.x * c - s.y * sn, s.x * sn + s.y * c
            mag = math.hypot(vn, ve)
            speed = vmax * min(1.0, mag)
            lead = max(CARROT_MIN_M, speed * CARROT_S) / mag
            t[0], t[1] = xe[ix.N] + vn * lead, xe[ix.E] + ve * lead
            self._held["h"] = False
        elif not self._held["h"]:  # let go: brake (aim where it is), then hold where it stopped
            t[0], t[1] = xe[ix.N], xe[ix.E]
            self._held["h"] = math.hypot(v_ned[0], v_ned[1]) < STOPPED_M_S
        if s.z:
            climb = nav.climb_speed_m_s * abs(s.z)
            t[2] = xe[ix.D] - math.copysign(max(CARROT_MIN_M, climb * CARROT_S), s.z)
            self._held["v"] = False
        elif not self._held["v"]:
            t[2] = xe[ix.D]
            self._held["v"] = abs(v_ned[2]) < STOPPED_M_S
        return Setpoint(t[0], t[1], t[2], t[3], speed, climb)

    def _on_surface_in_fly(self, ap, s: Sticks) -> Setpoint | None:
        """FLY on a surface: standing still until the throttle rises above centre, then
        take off and fly the sticks."""
        if s.z > 0.0:
            ap.manual_takeoff()
            self._held = {"h": True, "v": False}
            return self._fly(ap, s)
        xe = ap.xe
        return Setpoint(float(xe[ix.N]), float(xe[ix.E]), speed_m_s=0.0)

    def _surface(self, ap, s: Sticks) -> Setpoint | None:
        mp, xe = ap.params.manual, ap.xe
        lim = ap.params.limits
        vmax = (lim.sail_speed_max_m_s if ap.env is Environment.WATER
                else lim.drive_speed_max_m_s)
        turn = s.r if abs(s.r) >= abs(s.y) else s.y
        if not (s.z > 0.0 or turn):
            self._psi_rad = None
            if not self._held["h"]:
                self._held["h"] = True
                ap._hold_here()
            return None
        self._held["h"] = False
        psi = self._heading(ap, turn * mp.yaw_rate_rad_s)
        speed = min(vmax, ap.speeds.surface_m_s()) * max(0.0, s.z)
        lead = max(CARROT_MIN_M, speed * CARROT_S)
        n, e = xe[ix.N] + lead * math.cos(psi), xe[ix.E] + lead * math.sin(psi)
        ap._target = np.array([n, e, xe[ix.D], psi])
        return Setpoint(n, e, speed_m_s=speed, cross_shore=ap.params.nav.shore_action >= 0.5)
