"""Accuracy beside speed: our flying integrator against a tight adaptive reference.

The SAME closed loop runs twice: the flying controller (:func:`amsim.control.fly.control`)
updates at 400 Hz and its rotor commands are held (zero-order hold) for each 2.5 ms
interval. Between updates the model :func:`amsim.physics.air.derivatives` is integrated

* by ours: one classical RK4 step (:func:`amsim.closed_loop.run_fly`, ``n = 1``, the code
  the vehicle runs), and
* by the reference: :func:`scipy.integrate.solve_ivp` (DOP853, ``rtol = 1e-9``,
  ``atol = 1e-12``) over the same interval from the same kind of state.

Each run sees only its own trajectory (the controller closes the loop on it), so the
difference is the integrator's error grown through the closed loop. Three 10 s manoeuvres
from hover at 2 m: hover (from a disturbed start, 5° roll, -3° pitch, 0.5 rad/s yaw rate:
undisturbed hover is an exact equilibrium of both and would show 0), a 2 m step in north
after 1 s, and a spin (yaw target ramping at 1 rad/s after 1 s, 8.5 rad turned). Figures:
the largest position difference (m) and the largest attitude difference (the angle of
``R_ref^T R``, degrees) over the run. Goals (issue 7): 1 cm, 0.1°.

``python benchmarks/accuracy.py`` (a ``make bench`` row) prints the table;
``tests/test_accuracy.py`` asserts it. Both take the loops from here.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from amsim import closed_loop
from amsim.control import fly as fly_ctl
from amsim.params import Params, kernel
from amsim.physics import air
from amsim.physics.frames import R_BE

RATE_HZ = 400.0
DURATION_S = 10.0
HOVER_ALT_M = 2.0
POS_GOAL_M = 0.01
ATT_GOAL_DEG = 0.1
RTOL, ATOL = 1e-9, 1e-12


def _hover_target(t: float) -> np.ndarray:
    return fly_ctl.make_target(0.0, 0.0, -HOVER_ALT_M)


def _step_target(t: float) -> np.ndarray:
    return fly_ctl.make_target(2.0 if t >= 1.0 else 0.0, 0.0, -HOVER_ALT_M)


def _spin_target(t: float) -> np.ndarray:
    return fly_ctl.make_target(0.0, 0.0, -HOVER_ALT_M, max(0.0, t - 1.0))


# name -> (target as a function of sim time, start disturbed)
MANOEUVRES: dict[str, tuple[Callable[[float], np.ndarray], bool]] = {
    "hover": (_hover_target, True),
    "step 2 m": (_step_target, False),
    "spin 1 rad/s": (_spin_target, False),
}


@dataclass
class Result:
    name: str
    pos_err_m: float
    att_err_deg: float
    ours_s: float  # CPU seconds
    ref_s: float
    ref_nfev: int


def initial_state(ap, disturbed: bool = False) -> np.ndarray:
    """Hover at 2 m; ``disturbed``: with 5 deg roll, -3 deg pitch and 0.5 rad/s yaw rate."""
    x = np.zeros(air.N_STATE)
    x[2] = -HOVER_ALT_M
    x[12:16] = air.hover_rotor_speed(ap)
    if disturbed:
        x[3], x[4], x[11] = math.radians(5.0), math.radians(-3.0), 0.5
    return x


def _attitude_angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    """Angle of the rotation between two attitudes, from ``|Ra - Rb|_F = 2 sqrt(2) sin(angle/2)``
    (exact for small angles, where ``acos`` of the trace would lose them in rounding)."""
    Ra, Rb = R_BE(a[3], a[4], a[5]), R_BE(b[3], b[4], b[5])
    s = np.linalg.norm(Ra - Rb) / (2.0 * math.sqrt(2.0))
    return math.degrees(2.0 * math.asin(min(1.0, s)))


def run_ours(target_at, p: Params, duration_s: float = DURATION_S, disturbed: bool = False) -> np.ndarray:
    """States at each control update (row i at t = i dt), RK4 through ``run_fly``."""
    ap, fk, lk = kernel(p.air), kernel(p.fly), kernel(p.limits)
    dt, n = 1.0 / RATE_HZ, round(duration_s * RATE_HZ)
    x, ctrl, wind = initial_state(ap, disturbed), np.zeros(fly_ctl.N_CTRL), np.zeros(3)
    out = np.empty((n + 1, air.N_STATE))
    out[0] = x
    for i in range(n):
        x, ctrl, _, _ = closed_loop.run_fly(x, target_at(i * dt), ctrl, wind, fk, lk, ap, dt, 1, False)
        out[i + 1] = x
    return out


def run_reference(target_at, p: Params, duration_s: float = DURATION_S, disturbed: bool = False
                  ) -> tuple[np.ndarray, int]:
    """The same closed loop, each 2.5 ms interval integrated by solve_ivp (DOP853)."""
    from scipy.integrate import solve_ivp

    ap, fk, lk = kernel(p.air), kernel(p.fly), kernel(p.limits)
    dt, n = 1.0 / RATE_HZ, round(duration_s * RATE_HZ)
    x, ctrl = initial_state(ap, disturbed), np.zeros(fly_ctl.N_CTRL)
    u = np.zeros(air.N_INPUT)  # no wind
    out = np.empty((n + 1, air.N_STATE))
    out[0] = x
    nfev = 0
    derivatives = air.derivatives

    def f(t, y):
        return derivatives(t, y, u, ap)

    for i in range(n):
        cmd, ctrl, _ = fly_ctl.control(x, target_at(i * dt), ctrl, fk, lk, ap, dt)
        u[0:4] = cmd  # held over the interval (zero-order hold)
        sol = solve_ivp(f, (0.0, dt), x, method="DOP853", rtol=RTOL, atol=ATOL)
        nfev += sol.nfev
        x = sol.y[:, -1].copy()
        out[i + 1] = x
    return out, nfev


def compare(name: str, target_at, p: Params | None = None, duration_s: float = DURATION_S,
            disturbed: bool = False) -> Result:
    p = p or Params()
    t0 = time.process_time()
    ours = run_ours(target_at, p, duration_s, disturbed)
    t1 = time.process_time()
    ref, nfev = run_reference(target_at, p, duration_s, disturbed)
    t2 = time.process_time()
    pos = float(np.max(np.linalg.norm(ours[:, 0:3] - ref[:, 0:3], axis=1)))
    att = max(_attitude_angle_deg(a, b) for a, b in zip(ours, ref, strict=True))
    return Result(name, pos, att, t1 - t0, t2 - t1, nfev)
