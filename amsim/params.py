"""Every physical parameter, gain and limit of the robot, in one typed place.

The defaults are the paper's (Tables 2, 3 and 4 of
``shared/reference/paper-multi-environment-robot.md``); values the paper does not give
are chosen from the data sheets of the parts it names (Fig. 3) and say where they come
from. Each field carries its MAVLink parameter name (at most 16 characters), its unit and
a one-line description in its ``metadata``; :func:`flatten` and :func:`with_values` turn a
:class:`Params` into that flat name → value table and back, and :func:`load_toml` reads
overrides from a TOML file.

The TOML file uses the section names of :class:`Params` and the field names of each
section, e.g.::

    [fly]
    K_pz = 3.0

    [air]
    mass_kg = 4.1

A flat ``[params]`` table of MAVLink names (``FLY_KP_Z = 3.0``) is accepted too; it is
what ``MAV_CMD_PREFLIGHT_STORAGE`` writes.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections import namedtuple
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


class ParamsError(ValueError):
    """A parameter file or value a user gave is wrong; the message names the place."""


def _p(default: float, name: str, unit: str, doc: str, lo: float = -math.inf,
       hi: float = math.inf, integer: bool = False) -> Any:
    """A dataclass field with its MAVLink name, unit, description and valid range;
    ``integer``: only whole numbers are valid (a mode, an action, a choice among numbered
    models, a switch); MAVLink serves it as MAV_PARAM_TYPE_INT32, encoded bytewise."""
    assert len(name) <= 16, name
    return field(default=default, metadata={"param": name, "unit": unit, "doc": doc,
                                            "min": lo, "max": hi, "integer": integer})


@dataclass(frozen=True)
class AirframeParams:
    """Rigid body and rotors (Table 2, eq. 3–14)."""

    mass_kg: float = _p(3.9, "AIR_MASS", "kg", "robot mass m (Table 2)", 0.1, 100.0)
    Ixx_kg_m2: float = _p(0.082, "AIR_IXX", "kg m^2", "roll inertia I_xx (Table 2)", 1e-4, 10.0)
    Iyy_kg_m2: float = _p(0.082, "AIR_IYY", "kg m^2", "pitch inertia I_yy (Table 2)", 1e-4, 10.0)
    Izz_kg_m2: float = _p(0.140, "AIR_IZZ", "kg m^2", "yaw inertia I_zz (Table 2)", 1e-4, 10.0)
    arm_m: float = _p(0.2, "AIR_ARM", "m", "rotor to COG distance l (Table 2)", 0.01, 5.0)
    g_m_s2: float = _p(9.8, "AIR_G", "m/s^2", "gravity g (Table 2)", 0.0, 30.0)
    b_N_s2: float = _p(8.4e-4, "AIR_B", "N s^2", "rotor lift constant b (Table 2)", 1e-8, 1.0)
    d_N_m_s2: float = _p(4.4e-5, "AIR_D", "N m s^2", "rotor drag constant d (Table 2)", 1e-9, 1.0)
    # Not in Table 2. An APC 10x4.7 SF propeller weighs about 20 g over 0.254 m; as a thin
    # rod J = m L^2 / 12 = 1.1e-4 kg m^2; the EMAX BL2220 bell adds ~1e-5 kg m^2.
    rotor_inertia_kg_m2: float = _p(1.2e-4, "AIR_ROTOR_J", "kg m^2",
                                    "rotor + propeller inertia J_r (APC 10x4.7, BL2220)",
                                    0.0, 1.0)
    # Not in Table 2. The EMAX BL2220 data sheet gives 1400 g of static thrust with the
    # APC 10x4.7 at 11.1 V; with the paper's b that thrust is reached at
    # Omega = sqrt(1.4 * 9.8 / 8.4e-4) = 127.8 rad/s. The paper's b describes the rotor in
    # its own (scaled) rotor-speed unit, so the limit is taken from thrust, not from KV.
    rotor_speed_max_rad_s: float = _p(127.8, "AIR_OMEGA_MAX", "rad/s",
                                      "max rotor speed (BL2220 1400 g thrust through b)",
                                      1.0, 1e5)
    rotor_speed_min_rad_s: float = _p(0.0, "AIR_OMEGA_MIN", "rad/s", "min rotor speed when armed",
                                      0.0, 1e5)
    # Not in the paper: an ESC + 10-inch propeller settles in a few tens of ms.
    motor_time_constant_s: float = _p(0.02, "AIR_MOTOR_TAU", "s",
                                      "first-order rotor speed lag (ESC + BL2220)", 1e-4, 1.0)
    # Air drag f_air of eq. 11, quadratic: f = -1/2 rho Cd A |v| v per body axis. The frame
    # (Fig. 1) is about 0.45 m x 0.45 m x 0.15 m: side area 0.07 m^2, top area 0.2 m^2.
    rho_air_kg_m3: float = _p(1.225, "AIR_RHO", "kg/m^3", "air density (ISA sea level)", 0.0, 10.0)
    drag_area_x_m2: float = _p(0.07, "AIR_CDA_X", "m^2", "Cd*A along body x", 0.0, 10.0)
    drag_area_y_m2: float = _p(0.07, "AIR_CDA_Y", "m^2", "Cd*A along body y", 0.0, 10.0)
    drag_area_z_m2: float = _p(0.20, "AIR_CDA_Z", "m^2", "Cd*A along body z", 0.0, 10.0)


@dataclass(frozen=True)
class GroundParams:
    """Differential drive (Table 2, eq. 15–18)."""

    wheel_radius_m: float = _p(0.12, "GND_WHEEL_R", "m", "wheel radius R (Table 2)", 0.005, 2.0)
    track_m: float = _p(0.24, "GND_TRACK", "m", "distance between rear wheels L (Table 2)",
                        0.01, 5.0)
    # Table 4 gives 0 to 26 r/s twice (both rows read omega_r); Table 1 drives backwards
    # (E, F at -1), so the limit is read as |omega| <= 26 rad/s. The DAGU motor of Fig. 3 is
    # rated 250 rpm = 26.2 rad/s, which is where the figure comes from.
    wheel_speed_max_rad_s: float = _p(26.0, "GND_WHEEL_MAX", "rad/s",
                                      "wheel speed limit |omega_l|, |omega_r| (Table 4)",
                                      0.1, 1000.0)


@dataclass(frozen=True)
class WaterParams:
    """Surface vessel, 3-DOF Fossen model (Table 2, eq. 19–36).

    Table 2's hydrodynamic column is garbled: it lists ``Y_v`` twice and an ``N_f``. The
    reading chosen (see ``docs/paper-notes.md``): the first ``Y_v = -6.06`` sits between
    ``X_u̇ = -2.45`` and ``N_f = -0.12`` in the added-mass block, so it is ``Y_v̇`` and
    ``N_f`` is ``N_ṙ``; the second group ``X_u, Y_v, N_r`` are the linear damping terms.
    Cross terms (``Y_ṙ, N_v̇, Y_r, N_v``) and ``x_g`` are zero: the paper assumes the robot
    symmetric about x and y with COG above COB. Table 2 gives no quadratic damping; the
    defaults are zero so the paper's model is reproduced, and they are parameters.
    """

    X_udot_kg: float = _p(-2.45, "WTR_X_UDOT", "kg", "added mass X_u̇ (Table 2)", -100.0, 0.0)
    Y_vdot_kg: float = _p(-6.06, "WTR_Y_VDOT", "kg", "added mass Y_v̇ (Table 2, 1st Y_v)",
                          -100.0, 0.0)
    Y_rdot_kg_m: float = _p(0.0, "WTR_Y_RDOT", "kg m", "added mass Y_ṙ (symmetry: 0)", -100.0, 100.0)
    N_vdot_kg_m: float = _p(0.0, "WTR_N_VDOT", "kg m", "added mass N_v̇ (symmetry: 0)", -100.0, 100.0)
    N_rdot_kg_m2: float = _p(-0.12, "WTR_N_RDOT", "kg m^2", "added inertia N_ṙ (Table 2 N_f)",
                             -100.0, 0.0)
    X_u_kg_s: float = _p(-5.7, "WTR_X_U", "kg/s", "linear surge damping X_u (Table 2)", -1000.0, 0.0)
    Y_v_kg_s: float = _p(-4.3, "WTR_Y_V", "kg/s", "linear sway damping Y_v (Table 2)", -1000.0, 0.0)
    Y_r_kg_m_s: float = _p(0.0, "WTR_Y_R", "kg m/s", "sway-yaw damping Y_r (symmetry: 0)",
                           -1000.0, 1000.0)
    N_v_kg_m_s: float = _p(0.0, "WTR_N_V", "kg m/s", "yaw-sway damping N_v (symmetry: 0)",
                           -1000.0, 1000.0)
    N_r_kg_m2_s: float = _p(-0.32, "WTR_N_R", "kg m^2/s", "linear yaw damping N_r (Table 2)",
                            -1000.0, 0.0)
    X_uu_kg_m: float = _p(0.0, "WTR_X_UU", "kg/m", "quadratic surge damping X_u|u|", -1000.0, 0.0)
    Y_vv_kg_m: float = _p(0.0, "WTR_Y_VV", "kg/m", "quadratic sway damping Y_v|v|", -1000.0, 0.0)
    N_rr_kg_m2: float = _p(0.0, "WTR_N_RR", "kg m^2", "quadratic yaw damping N_r|r|", -1000.0, 0.0)
    x_g_m: float = _p(0.0, "WTR_X_G", "m", "COG ahead of the body origin x_g (eq. 22)", -1.0, 1.0)
    pump_offset_m: float = _p(0.12, "WTR_PUMP_BY", "m", "pump to COG distance B_y (Table 2)",
                              0.01, 5.0)
    # Not in the paper. Table 4 lets the controller ask 2 N of surge force; pumps cannot
    # push backwards (Table 1: G, H never -1), so each pump is sized to deliver that 2 N on
    # its own (a 12 V jet bilge pump gives 2–4 N of reaction thrust).
    pump_thrust_max_N: float = _p(2.0, "WTR_PUMP_FMAX", "N", "max thrust of one pump (eq. 27)",
                                  0.01, 1000.0)
    rho_water_kg_m3: float = _p(1000.0, "WTR_RHO", "kg/m^3", "water density rho_w (Table 2)",
                                1.0, 2000.0)
    # Not in the paper: the vertical (heave) motion when the robot alights on water. The hull
    # floats on its two pump pontoons; 0.06 m^2 of waterplane puts the 3.9 kg robot 6.5 cm
    # deep (m / (rho A)) and gives a heave period of 2 pi sqrt(m / (rho g A)) = 0.51 s.
    waterplane_area_m2: float = _p(0.06, "WTR_AWP", "m^2", "waterplane area A_wp (heave stiffness)",
                                   0.001, 10.0)
    heave_damping_ratio: float = _p(0.6, "WTR_HEAVE_Z", "-", "heave damping ratio (splash-down)",
                                    0.05, 5.0)
    # The hydrodynamic Coriolis matrix C_A of eq. 36 (docs/paper-notes.md, "eq. 31").
    # 0: Fossen's (Handbook eq. 6.43), whose C_A(0,2) = Y_v̇ v + Y_ṙ r gives the hull the
    # Munk yaw moment (Y_v̇ - X_u̇) u v: the physically right model, the default. 1: eq. 31
    # as the paper prints it, C_A(0,2) = Y_v|v| + Y_r|r| (no Y_r|r| here: 0), which with
    # Table 2 (no quadratic terms) is 0 and leaves the yaw moment -X_u̇ u v. 2: no C_A at
    # all (the added mass stays in M_A), the model that gives Table 5's sail rows.
    ca_model: float = _p(0.0, "WTR_CA_MODEL", "-", "hydrodynamic Coriolis C_A: 0 Fossen "
                         "(Munk moment), 1 eq. 31 as printed, 2 none", 0.0, 2.0, integer=True)
    # Not in the paper: the wind's drag on the part above the waterline (tau_wind of eq. 33,
    # docs/world.md), a bluff body (C_D = 1.0) of about 0.5 m x 0.2 m facing the wind.
    wind_drag_area_m2: float = _p(0.1, "WTR_WIND_CDA", "m^2", "Cd*A of the hull above the "
                                  "waterline (wind force)", 0.0, 10.0)


@dataclass(frozen=True)
class FlyGains:
    """Flying controllers (Table 3, eq. 39–44): outer P on position/angle, inner on rate."""

    K_pz: float = _p(2.5, "FLY_KP_Z", "1/s", "altitude -> climb rate (eq. 39)", 0.0, 1e3)
    K_pzdot: float = _p(300.0, "FLY_KP_ZD", "N s/m", "climb rate -> thrust (eq. 39)", 0.0, 1e5)
    K_iz_dot: float = _p(0.0, "FLY_KI_ZD", "N/m", "climb rate integral (not in paper)", 0.0, 1e5)
    K_pX: float = _p(0.5, "FLY_KP_X", "1/s", "x -> x velocity (eq. 43)", 0.0, 1e3)
    K_pXdot: float = _p(0.102, "FLY_KP_XD", "rad s/m", "x velocity -> pitch (eq. 43)", 0.0, 10.0)
    K_pY: float = _p(0.5, "FLY_KP_Y", "1/s", "y -> y velocity (eq. 44)", 0.0, 1e3)
    K_pYdot: float = _p(0.102, "FLY_KP_YD", "rad s/m", "y velocity -> roll (eq. 44)", 0.0, 10.0)
    K_iXYdot: float = _p(0.0, "FLY_KI_XYD", "rad/m", "x/y velocity integral (not in paper)",
                         0.0, 10.0)
    K_pphi: float = _p(5.15, "FLY_KP_PHI", "1/s", "roll -> roll rate (eq. 40)", 0.0, 1e3)
    K_pphidot: float = _p(1.6, "FLY_KP_PHID", "N m s", "roll rate -> roll moment (eq. 40)",
                          0.0, 1e3)
    K_ptheta: float = _p(5.15, "FLY_KP_THE", "1/s", "pitch -> pitch rate (eq. 41)", 0.0, 1e3)
    K_pthetadot: float = _p(1.6, "FLY_KP_THED", "N m s", "pitch rate -> pitch moment (eq. 41)",
                            0.0, 1e3)
    K_ppsi: float = _p(2.0, "FLY_KP_PSI", "1/s", "yaw -> yaw rate (eq. 42)", 0.0, 1e3)
    K_ppsidot: float = _p(1.0, "FLY_KP_PSID", "N m s", "yaw rate -> yaw moment (eq. 42)", 0.0, 1e3)
    K_drate: float = _p(0.0, "FLY_KD_RATE", "N m s^2", "D on the attitude rates (not in paper)",
                        0.0, 1e3)


@dataclass(frozen=True)
class DriveGains:
    """Mobile controllers (Table 3, eq. 45–46)."""

    K_ptXY: float = _p(2.0, "DRV_KP_T", "1/s", "distance -> forward speed (eq. 45)", 0.0, 1e3)
    K_phXY: float = _p(1.0, "DRV_KP_H", "-", "bearing -> desired heading (eq. 46)", 0.0, 10.0)
    # Not in Table 3: eq. 46 yields a heading; Fig. 14 turns its error into a yaw rate.
    # Unit gain (1/s) is the paper's implicit choice: the yaw-rate command is the heading
    # error itself.
    K_pr: float = _p(2.0, "DRV_KP_R", "1/s", "heading error -> yaw rate (Fig. 14)", 0.0, 1e3)
    K_ir: float = _p(0.0, "DRV_KI_R", "1/s^2", "heading error integral (not in paper)", 0.0, 1e3)
    # Not in the paper: at the goal eq. 46's arctan of a vanishing vector is noise; inside
    # this radius the heading is held and only the throttle loop acts.
    hold_radius_m: float = _p(0.05, "DRV_HOLD_R", "m", "heading held inside this radius",
                              0.0, 100.0)


@dataclass(frozen=True)
class SailGains:
    """Sailing controllers (Table 3, eq. 47–48)."""

    K_ptXY: float = _p(2.0, "SAIL_KP_T", "1/s", "distance -> surge speed (eq. 47)", 0.0, 1e3)
    K_pa: float = _p(1.0, "SAIL_KP_A", "N s/m", "surge speed -> surge force (eq. 47)", 0.0, 1e3)
    K_phXY: float = _p(1.0, "SAIL_KP_H", "-", "bearing -> desired heading (eq. 48)", 0.0, 10.0)
    K_ppsi: float = _p(1.0, "SAIL_KP_PSI", "1/s", "heading -> yaw rate (eq. 48)", 0.0, 1e3)
    K_ppsidot: float = _p(0.2, "SAIL_KP_PSID", "N m s", "yaw rate -> yaw moment (eq. 48)",
                          0.0, 1e3)
    K_ipsidot: float = _p(0.0, "SAIL_KI_PSID", "N m", "yaw rate integral (not in paper)", 0.0, 1e3)
    hold_radius_m: float = _p(0.05, "SAIL_HOLD_R", "m", "heading held inside this radius",
                              0.0, 100.0)


@dataclass(frozen=True)
class Limits:
    """Saturations (Table 4). Position limits are relative to home, NED."""

    thrust_max_N: float = _p(47.04, "LIM_THR_MAX", "N", "F_Tdes upper bound |0..-47.04| N", 0.0, 1e4)
    moment_xy_max_N_m: float = _p(3.0, "LIM_MXY_MAX", "N m", "|M_actx|, |M_acty| des", 0.0, 1e3)
    moment_z_max_N_m: float = _p(3.0, "LIM_MZ_MAX", "N m", "|M_actz des| flying", 0.0, 1e3)
    xy_max_m: float = _p(10.0, "LIM_XY_MAX", "m", "|X_des|, |Y_des| (Table 4)", 0.0, 1e7)
    altitude_max_m: float = _p(5.0, "LIM_ALT_MAX", "m", "Z_des from 0 to -5 m (Table 4)", 0.0, 1e5)
    drive_speed_max_m_s: float = _p(2.0, "LIM_DRV_SPD", "m/s", "|u_des| driving (Table 4)", 0.0, 100.0)
    sail_force_max_N: float = _p(2.0, "LIM_SAIL_F", "N", "F_act des from 0 to 2 N (Table 4)", 0.0, 1e3)
    sail_moment_max_N_m: float = _p(0.9, "LIM_SAIL_M", "N m", "|M_actz des| sailing (Table 4)",
                                    0.0, 1e3)
    sail_speed_max_m_s: float = _p(2.0, "LIM_SAIL_SPD", "m/s", "u_des from 0 to 2 m/s (Table 4)",
                                   0.0, 100.0)
    # Not in Table 4: the paper's P-only loops need no tilt limit for its 2 m steps, but a
    # 10 m step would ask for 29 degrees; 35 degrees keeps eq. 37–38's small-angle
    # assumption roughly true. A PX4 multicopter defaults to 35 as well (MPC_TILTMAX_AIR).
    tilt_max_rad: float = _p(math.radians(35.0), "LIM_TILT_MAX", "rad",
                             "max commanded roll/pitch (not in paper)", 0.0, 1.5)


@dataclass(frozen=True)
class NavParams:
    """Navigation defaults of the vehicle (not in the paper; ArduPilot/PX4-like)."""

    takeoff_alt_m: float = _p(2.5, "NAV_TKO_ALT", "m", "takeoff altitude above the surface", 0.2, 100.0)
    land_speed_m_s: float = _p(0.5, "NAV_LAND_SPD", "m/s", "final descent speed", 0.05, 5.0)
    climb_speed_m_s: float = _p(1.5, "NAV_CLIMB_SPD", "m/s", "max climb/descent speed", 0.1, 10.0)
    rtl_alt_m: float = _p(3.0, "NAV_RTL_ALT", "m", "altitude of a return by air", 0.5, 100.0)
    wp_radius_m: float = _p(0.5, "NAV_WP_RADIUS", "m", "default waypoint acceptance radius",
                            0.05, 100.0)
    fly_speed_m_s: float = _p(2.0, "NAV_FLY_SPD", "m/s", "default horizontal flying speed", 0.1, 20.0)
    # The fastest a DO_CHANGE_SPEED may set (ArduPilot Copter lets WPNAV_SPEED go to 20 m/s):
    # 5 m/s because the position loop's LIM_XY_MAX 10 m target distance reaches about 4.9 m/s
    # (docs/planner.md: the energy-optimal flying speed); NAV_FLY_SPD is allowed in any case.
    fly_speed_max_m_s: float = _p(5.0, "NAV_FLY_SPD_MAX", "m/s", "fastest horizontal flying speed "
                                  "a DO_CHANGE_SPEED may set (at least NAV_FLY_SPD)", 0.1, 20.0)
    arrive_alt_m: float = _p(0.3, "NAV_ALT_ACC", "m", "altitude acceptance of takeoff/waypoints",
                             0.05, 10.0)
    loiter_radius_m: float = _p(2.0, "NAV_LOIT_R", "m", "a parked rover or boat moves again when "
                                "its estimate is this far from its goal", 0.1, 100.0)
    shore_action: float = _p(1.0, "NAV_SHORE", "-",
                             "at a shoreline on the surface: 0 stop (HOLD), 1 cross and switch "
                             "DRIVE/SAIL", 0.0, 1.0, integer=True)
    hard_landing_m_s: float = _p(1.5, "NAV_LAND_HARD", "m/s", "touchdown faster than this is "
                                 "reported as a hard landing", 0.1, 20.0)
    # The land detector (docs/environments.md): ArduPilot Copter's LAND_DETECTOR_TRIGGER_SEC
    # and PX4's LNDMC_TRIG_TIME are both 1 s.
    land_detect_s: float = _p(1.0, "NAV_LAND_DET", "s", "resting on the surface, not climbing, "
                              "this long is a touchdown (a fall, no lift)", 0.1, 30.0)
    # ArduPilot's DISARM_DELAY, PX4's COM_DISARM_LAND; off by default here, because a landed
    # amphibian usually drives or sails on (docs/environments.md)
    disarm_delay_s: float = _p(0.0, "NAV_DISARM_DLY", "s", "after a landing (LAND, RTL, a "
                               "mission's NAV_LAND) standing still this long disarms (0 = off)",
                               0.0, 600.0)

    @property
    def fly_speed_limit_m_s(self) -> float:
        """The fastest a DO_CHANGE_SPEED may make the robot fly: NAV_FLY_SPD_MAX, at least
        NAV_FLY_SPD (m/s)."""
        return max(self.fly_speed_max_m_s, self.fly_speed_m_s)


@dataclass(frozen=True)
class FailsafeParams:
    """Failsafe settings, on sim time. Actions: 0 none, 1 HOLD, 2 RTL, 3 LAND."""

    gcs_timeout_s: float = _p(0.0, "FS_GCS_TIMEOUT", "s", "GCS heartbeat loss after (0 = off)",
                              0.0, 3600.0)
    gcs_action: float = _p(2.0, "FS_GCS_ACTION", "-", "on GCS loss: 1 HOLD, 2 RTL, 3 LAND", 0.0, 3.0,
                              integer=True)
    batt_low_pct: float = _p(25.0, "FS_BATT_LOW", "%", "battery low level", 0.0, 100.0)
    batt_low_action: float = _p(2.0, "FS_BATT_LOW_ACT", "-", "on battery low: 2 RTL", 0.0, 3.0, integer=True)
    batt_crit_pct: float = _p(10.0, "FS_BATT_CRIT", "%", "battery critical level", 0.0, 100.0)
    batt_crit_action: float = _p(3.0, "FS_BATT_CRT_ACT", "-", "on battery critical: 3 LAND",
                                 0.0, 3.0, integer=True)
    fence_enable: float = _p(1.0, "FENCE_ENABLE", "-", "enforce the uploaded FENCE mission and the "
                             "altitude ceiling (0 = off)", 0.0, 1.0, integer=True)
    fence_action: float = _p(2.0, "FENCE_ACTION", "-", "on a fence breach: 0 report, 1 HOLD, 2 RTL, "
                             "3 LAND", 0.0, 3.0, integer=True)
    fence_alt_margin_m: float = _p(1.0, "FENCE_ALT_MARGIN", "m", "ceiling = LIM_ALT_MAX + this",
                                   0.0, 1000.0)


@dataclass(frozen=True)
class ManualParams:
    """Manual control (DESIGN §8, docs/manual.md): MANUAL_CONTROL and RC_CHANNELS_OVERRIDE
    in FLY, DRIVE and SAIL; the speeds are the modes' own (NAV_FLY_SPD, NAV_CLIMB_SPD,
    LIM_DRV_SPD, LIM_SAIL_SPD)."""

    timeout_s: float = _p(2.0, "MAN_TIMEOUT", "s", "manual input older than this (sim time, "
                          "stretched by the speed-up) counts as centred", 0.05, 60.0)
    loss_action: float = _p(0.0, "MAN_FS_ACTION", "-", "on manual input loss: 0 none (hold in "
                            "the mode), 1 HOLD, 2 RTL, 3 LAND", 0.0, 3.0, integer=True)
    deadzone: float = _p(0.05, "MAN_DEADZONE", "-", "stick deflection (fraction of full) read "
                         "as centred", 0.0, 0.5)
    yaw_rate_rad_s: float = _p(1.0, "MAN_YAW_RATE", "rad/s", "yaw (turn) rate at full stick",
                               0.05, 6.0)


@dataclass(frozen=True)
class StreamParams:
    """Default telemetry rates (Hz) per group; SET_MESSAGE_INTERVAL overrides per message."""

    position_hz: float = _p(25.0, "SR_POSITION", "Hz", "GLOBAL_POSITION_INT, LOCAL_POSITION_NED",
                            0.0, 400.0)
    attitude_hz: float = _p(25.0, "SR_ATTITUDE", "Hz", "ATTITUDE, ATTITUDE_QUATERNION", 0.0, 400.0)
    status_hz: float = _p(1.0, "SR_STATUS", "Hz", "SYS_STATUS, BATTERY_STATUS, EXT_SYS_STATE ...",
                          0.0, 50.0)
    sensors_hz: float = _p(10.0, "SR_SENSORS", "Hz", "SCALED_IMU, SCALED_PRESSURE, VFR_HUD, SERVO",
                           0.0, 400.0)
    gps_hz: float = _p(5.0, "SR_GPS", "Hz", "GPS_RAW_INT (NEO-6M: 5 Hz)", 0.0, 50.0)


@dataclass(frozen=True)
class SimParams:
    """Failure injection (docs/failures.md): whether MAV_CMD_INJECT_FAILURE is allowed, one
    fault scheduled at a sim time or a mission item (MAVLink's FAILURE_UNIT/FAILURE_TYPE numbers) and how big
    the faults are."""

    fail_enable: float = _p(1.0, "SIM_FAIL_EN", "-", "allow MAV_CMD_INJECT_FAILURE (0: DENIED)",
                            0.0, 1.0, integer=True)
    fail_unit: float = _p(-1.0, "SIM_FAIL_UNIT", "-", "scheduled fault: FAILURE_UNIT (-1 none)",
                          -1.0, 255.0, integer=True)
    fail_type: float = _p(1.0, "SIM_FAIL_TYPE", "-", "scheduled fault: FAILURE_TYPE (1 off, 2 stuck, "
                          "3 garbage, 4 wrong, 5 slow)", 0.0, 7.0, integer=True)
    fail_instance: float = _p(0.0, "SIM_FAIL_INST", "-", "scheduled fault: instance (motors 1-8 = "
                              "actuators A-H, 0 all)", 0.0, 8.0, integer=True)
    fail_time_s: float = _p(-1.0, "SIM_FAIL_T_S", "s", "scheduled fault: sim time it starts "
                            "(< 0 never)", -1.0, 1e7)
    fail_item: float = _p(-1.0, "SIM_FAIL_ITEM", "-", "scheduled fault: or when the mission runs "
                          "item (seq) this or later in AUTO (< 0 never)", -1.0, 65535.0, integer=True)
    link_off_s: float = _p(10.0, "SIM_FAIL_LINK_S", "s", "a MAVLink signal failure lasts this long",
                           0.0, 3600.0)
    battery_drop_pct: float = _p(50.0, "SIM_BATT_DROP", "%", "a battery failure takes this much "
                                 "charge at once", 0.0, 100.0)
    motor_slow: float = _p(0.9, "SIM_MOT_SLOW", "-", "a slow motor turns at this fraction of its "
                           "command", 0.0, 1.0)
    water_fail: float = _p(0.0, "SIM_WTR_FAIL", "-", "water sensor: 0 ok, 1 off, 2 stuck, "
                           "4 wrong (inverted)", 0.0, 4.0, integer=True)


SECTIONS: tuple[str, ...] = ("air", "ground", "water", "fly", "drive", "sail", "limits", "nav",
                             "failsafe", "manual", "streams", "sim")


@dataclass(frozen=True)
class Params:
    """Everything tunable, grouped as the paper groups it."""

    air: AirframeParams = field(default_factory=AirframeParams)
    ground: GroundParams = field(default_factory=GroundParams)
    water: WaterParams = field(default_factory=WaterParams)
    fly: FlyGains = field(default_factory=FlyGains)
    drive: DriveGains = field(default_factory=DriveGains)
    sail: SailGains = field(default_factory=SailGains)
    limits: Limits = field(default_factory=Limits)
    nav: NavParams = field(default_factory=NavParams)
    failsafe: FailsafeParams = field(default_factory=FailsafeParams)
    manual: ManualParams = field(default_factory=ManualParams)
    streams: StreamParams = field(default_factory=StreamParams)
    sim: SimParams = field(default_factory=SimParams)


@dataclass(frozen=True)
class ParamInfo:
    """What a flat parameter is: its MAVLink name, where it lives, unit, range, doc."""

    name: str
    section: str
    attr: str
    unit: str
    doc: str
    default: float
    min: float
    max: float
    integer: bool = False  #: only whole numbers are valid


def param_table(params: Params | None = None) -> list[ParamInfo]:
    """Every parameter of ``params`` (default: the paper's), in a stable order."""
    params = params or Params()
    rows: list[ParamInfo] = []
    for section in SECTIONS:
        group = getattr(params, section)
        for f in dataclasses.fields(group):
            md = f.metadata
            rows.append(ParamInfo(md["param"], section, f.name, md["unit"], md["doc"],
                                  float(f.default), md["min"], md["max"], md["integer"]))
    return rows


def parameters_markdown() -> str:
    """``docs/parameters.md``: every parameter as a Markdown table (a test keeps the file
    equal to this; regenerate with ``python -c "import amsim.params as p;
    print(p.parameters_markdown(), end='')" > docs/parameters.md``)."""
    lines = ["# Parameters", "",
             "Every parameter is a MAVLink REAL32 parameter, those of whole numbers INT32 "
             "(encoded bytewise, MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE); PARAM_SET "
             "takes effect at once. Each is also a "
             "key of the `--params` TOML file (`[params] NAME = value`, or `[section] field = "
             "value`).", "",
             "Order at start, as ArduPilot SITL's `--defaults` file and `eeprom.bin`: the defaults "
             "below, then the `--params` file, then the state store. A PARAM_SET that leaves a value "
             "different from the defaults and `--params` is written to the state store before it "
             "is answered, and that value wins at the next start; `amsim run --wipe` clears the "
             "store, `--state off` keeps nothing (docs/storage.md).", "",
             "| name | section.field | default | unit | range | meaning |",
             "|---|---|---|---|---|---|"]
    for i in param_table():
        whole = ", whole numbers" if i.integer else ""
        lines.append(f"| `{i.name}` | {i.section}.{i.attr} | {i.default:g} | {i.unit} | "
                     f"{i.min:g} .. {i.max:g}{whole} | {i.doc} |")
    return "\n".join(lines) + "\n"


_INFO_BY_NAME: dict[str, ParamInfo] = {i.name: i for i in param_table()}
_INFO_BY_ATTR: dict[tuple[str, str], ParamInfo] = {(i.section, i.attr): i for i in param_table()}


INTEGER_PARAMS: frozenset[str] = frozenset(i.name for i in param_table() if i.integer)
"""The parameters of whole numbers (MAVLink serves them as INT32)."""


def info(name: str) -> ParamInfo:
    """The :class:`ParamInfo` of a MAVLink parameter name; KeyError if unknown."""
    return _INFO_BY_NAME[name]


def flatten(params: Params) -> dict[str, float]:
    """``{MAVLINK_NAME: value}`` in the order of :func:`param_table`."""
    return {i.name: float(getattr(getattr(params, i.section), i.attr)) for i in param_table()}


def check_value(name: str, value: float) -> float:
    """``value`` as a float if it is finite and in range for ``name``; else ParamsError."""
    try:
        meta = _INFO_BY_NAME[name]
    except KeyError:
        raise ParamsError(f"unknown parameter {name!r}") from None
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParamsError(f"{name}: {value!r} is not a number") from None
    if not math.isfinite(v):
        raise ParamsError(f"{name}: {v} is not finite")
    if not meta.min <= v <= meta.max:
        raise ParamsError(f"{name}: {v:g} is outside {meta.min:g} .. {meta.max:g} {meta.unit}")
    if meta.integer and v != round(v):
        raise ParamsError(f"{name}: {v:g} is not a whole number")
    return v


def with_values(params: Params, values: dict[str, float]) -> Params:
    """A copy of ``params`` with MAVLink-named ``values`` replaced (all checked first)."""
    checked = {name: check_value(name, v) for name, v in values.items()}
    changes: dict[str, dict[str, float]] = {}
    for name, v in checked.items():
        meta = _INFO_BY_NAME[name]
        changes.setdefault(meta.section, {})[meta.attr] = v
    groups = {s: dataclasses.replace(getattr(params, s), **c) for s, c in changes.items()}
    return dataclasses.replace(params, **groups)


def load_toml(path: str | Path, base: Params | None = None) -> Params:
    """``base`` (default: the paper's) with the overrides of a TOML file.

    Raises :class:`ParamsError` naming the file and the key for anything wrong; nothing
    is applied unless everything is valid.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ParamsError(f"{path}: cannot read: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParamsError(f"{path}: not valid TOML: {exc}") from None
    return from_mapping(data, base, source=str(path))


def _require_number(value: Any, where: str) -> None:
    """A file's value must be a TOML integer or float: ``float()`` alone would take
    ``true`` as 1.0 and the string ``"3"`` as 3.0."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParamsError(f"{where}: {value!r} is not a number")


def from_mapping(data: dict[str, Any], base: Params | None = None, source: str = "params"
                 ) -> Params:
    """Like :func:`load_toml` for an already parsed mapping."""
    base = base or Params()
    values: dict[str, float] = {}
    for key, table in data.items():
        if not isinstance(table, dict):
            raise ParamsError(f"{source}: [{key}] must be a table, got {table!r}")
        if key == "params":
            for name, v in table.items():
                if name not in _INFO_BY_NAME:
                    raise ParamsError(f"{source}: [params] {name}: unknown parameter")
                _require_number(v, f"{source}: [params] {name}")
                values[name] = v
            continue
        if key not in SECTIONS:
            raise ParamsError(f"{source}: [{key}]: unknown section (one of {', '.join(SECTIONS)})")
        for attr, v in table.items():
            meta = _INFO_BY_ATTR.get((key, attr))
            if meta is None:
                raise ParamsError(f"{source}: [{key}] {attr}: unknown parameter")
            _require_number(v, f"{source}: [{key}] {attr}")
            values[meta.name] = v
    try:
        return with_values(base, values)
    except ParamsError as exc:
        raise ParamsError(f"{source}: {exc}") from None


def dump_toml(params: Params) -> str:
    """The flat ``[params]`` TOML text that :func:`load_toml` reads back exactly."""
    lines = ["# amsim parameters (MAVLink names); load with --params FILE", "[params]"]
    for name, v in flatten(params).items():
        lines.append(f"{name} = {v!r}")
    return "\n".join(lines) + "\n"


# numba compiles against plain named tuples of floats, not dataclasses; each section has
# one, with the same field names, built here once (module level, so numba can cache).
AirK = namedtuple("AirK", [f.name for f in dataclasses.fields(AirframeParams)])
GroundK = namedtuple("GroundK", [f.name for f in dataclasses.fields(GroundParams)])
WaterK = namedtuple("WaterK", [f.name for f in dataclasses.fields(WaterParams)])
FlyK = namedtuple("FlyK", [f.name for f in dataclasses.fields(FlyGains)])
DriveK = namedtuple("DriveK", [f.name for f in dataclasses.fields(DriveGains)])
SailK = namedtuple("SailK", [f.name for f in dataclasses.fields(SailGains)])
LimitsK = namedtuple("LimitsK", [f.name for f in dataclasses.fields(Limits)])

_KERNEL_TYPES = {AirframeParams: AirK, GroundParams: GroundK, WaterParams: WaterK,
                 FlyGains: FlyK, DriveGains: DriveK, SailGains: SailK, Limits: LimitsK}


def kernel(group: Any) -> tuple:
    """The numba-ready named tuple of one parameter section (floats, same field names)."""
    cls = _KERNEL_TYPES[type(group)]
    return cls(*(float(getattr(group, f)) for f in cls._fields))
