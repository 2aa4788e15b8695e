"""Our flying model beside RotorPy (PyPI ``rotorpy``), in the same run (issue 7).

How the comparison is made fair:

* Same physics and control rate: 400 Hz, the controller updates every step and its
  command is held over the step (both simulators work this way: ours in
  :func:`amsim.closed_loop.run_fly`, RotorPy in ``Multirotor.step(state, control, t_step)``,
  which integrates with ``scipy.integrate.solve_ivp``, RotorPy's default RK45).
* Same manoeuvre and duration: hover at 2 m for 1 s, then a 2 m horizontal step, 10 s in
  all; each simulator with its own controller (ours: the paper's nested loops; RotorPy:
  its ``SE3Control``, ``update(t, state, flat_output)`` each step, as RotorPy's own
  ``simulate`` calls it).
* Same vehicle: RotorPy runs OUR airframe mapped to its ``quad_params`` format (mass,
  inertia, rotor positions and spin directions that reproduce our mixer eq. 13, ``k_eta = b``,
  ``k_m = d``, motor lag, rotor speed limits, parasitic drag ``c_D = rho CdA / 2``; RotorPy has
  no rotor gyro term and we have no rotor drag/inflow, so those are off). As a check that
  the figure does not hinge on the mapping, RotorPy also runs its own AscTec Hummingbird
  (``rotorpy.vehicles.hummingbird_params``) unchanged.
* RotorPy's integrator: its default (``solve_ivp`` RK45, rtol 1e-3, about 20 model calls per
  2.5 ms step, as RotorPy ships) is the headline; a third row gives RotorPy at its fastest,
  one RK45 step per interval (``first_step = dt``, tolerances that never reject: 7 model
  calls per step, ours 4), so the ratio is not an artefact of the adaptive stepping.
* CPU time (``time.process_time``), not wall; warm-up excluded (our numba code is loaded
  and compiled by a first short run, RotorPy's imports and first calls likewise); several
  repeats, best and median reported. The headline ratio is our median over RotorPy's
  median (and best over best), both on the same airframe with RotorPy's default integrator.
* Ours is timed as the vehicle runs it: one compiled call per 8 steps (the 50 Hz telemetry
  tick), plus, for reference, one call per step (a Python loop like RotorPy's) and one call
  per target segment. Nothing is recorded by either beyond the state.

Goal: ours / RotorPy >= 50x. ``python benchmarks/rotorpy_compare.py`` prints the table;
``ROTORPY_REPEATS`` (default 3) sets RotorPy's repeats.
"""

from __future__ import annotations

import math
import os
import statistics
import time

import numpy as np

from amsim import closed_loop
from amsim.control import fly as fly_ctl
from amsim.params import Params, kernel
from amsim.physics import air

RATE_HZ = 400.0
DURATION_S = 10.0
STEP_AT_S = 1.0
STEP_M = 2.0
ALT_M = 2.0
GOAL_RATIO = 50.0
OUR_REPEATS = 7


# ---------------------------------------------------------------------------- ours


def run_ours(chunk: int, duration_s: float = DURATION_S) -> tuple[float, np.ndarray]:
    """CPU seconds for the manoeuvre with ``run_fly`` called every ``chunk`` steps
    (``chunk = 0``: one call per target segment); returns ``(cpu_s, final state)``."""
    p = Params()
    ap, fk, lk = kernel(p.air), kernel(p.fly), kernel(p.limits)
    dt = 1.0 / RATE_HZ
    n_total, n_step = round(duration_s * RATE_HZ), round(STEP_AT_S * RATE_HZ)
    x = np.zeros(air.N_STATE)
    x[2] = -ALT_M
    x[12:16] = air.hover_rotor_speed(ap)
    ctrl, wind = np.zeros(fly_ctl.N_CTRL), np.zeros(3)
    hold = fly_ctl.make_target(0.0, 0.0, -ALT_M)
    step = fly_ctl.make_target(STEP_M, 0.0, -ALT_M)
    t0 = time.process_time()
    if chunk == 0:
        x, ctrl, _, _ = closed_loop.run_fly(x, hold, ctrl, wind, fk, lk, ap, dt, n_step, False)
        x, ctrl, _, _ = closed_loop.run_fly(x, step, ctrl, wind, fk, lk, ap, dt, n_total - n_step, False)
    else:
        i = 0
        while i < n_total:
            n = min(chunk, n_total - i)
            target = hold if i < n_step else step
            x, ctrl, _, _ = closed_loop.run_fly(x, target, ctrl, wind, fk, lk, ap, dt, n, False)
            i += n
    return time.process_time() - t0, x


# ---------------------------------------------------------------------------- RotorPy


def our_airframe_as_rotorpy() -> dict:
    """Our AirframeParams in RotorPy's ``quad_params`` format (see the module docstring).

    RotorPy's body frame is FLU; ours FRD. Our mixer (eq. 13) has roll and pitch lever arm
    ``l`` for every rotor, i.e. rotors at ``(+-l, +-l)``; A front-left, B front-right, C
    rear-right, D rear-left. Our yaw row ``-d, +d, -d, +d`` about FRD z is ``+d, -d, +d, -d``
    about FLU z: RotorPy's ``rotor_directions``.
    """
    a = Params().air
    l = a.arm_m
    half_rho = 0.5 * a.rho_air_kg_m3
    return {
        "mass": a.mass_kg, "Ixx": a.Ixx_kg_m2, "Iyy": a.Iyy_kg_m2, "Izz": a.Izz_kg_m2,
        "Ixy": 0.0, "Iyz": 0.0, "Ixz": 0.0,
        "num_rotors": 4, "rotor_radius": 0.127,
        "rotor_pos": {"r1": np.array([l, l, 0.0]), "r2": np.array([l, -l, 0.0]),
                      "r3": np.array([-l, -l, 0.0]), "r4": np.array([-l, l, 0.0])},
        "rotor_directions": np.array([1, -1, 1, -1]),
        "rI": np.zeros(3),
        "c_Dx": half_rho * a.drag_area_x_m2, "c_Dy": half_rho * a.drag_area_y_m2,
        "c_Dz": half_rho * a.drag_area_z_m2,
        "k_eta": a.b_N_s2, "k_m": a.d_N_m_s2, "k_d": 0.0, "k_z": 0.0, "k_h": 0.0, "k_flap": 0.0,
        "tau_m": a.motor_time_constant_s,
        "rotor_speed_min": a.rotor_speed_min_rad_s, "rotor_speed_max": a.rotor_speed_max_rad_s,
        "motor_noise_std": 0.0,
    }


# RotorPy at its fastest: solve_ivp takes a single RK45 step per 2.5 ms interval (7 calls of
# the model instead of its default ~20; ours takes 4 per RK4 step)
ONE_STEP = {"method": "RK45", "first_step": 1.0 / RATE_HZ, "rtol": 1e3, "atol": 1e3}


def run_rotorpy(quad_params: dict, duration_s: float = DURATION_S, integrator_kwargs: dict | None = None
                ) -> tuple[float, np.ndarray]:
    """CPU seconds for the manoeuvre in RotorPy; returns ``(cpu_s, final position)``.
    ``integrator_kwargs`` go to ``Multirotor`` (None: RotorPy's default, RK45 rtol 1e-3)."""
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.vehicles.multirotor import Multirotor

    g = 9.81  # RotorPy's
    hover = math.sqrt(quad_params["mass"] * g / (4.0 * quad_params["k_eta"]))
    state = {"x": np.array([0.0, 0.0, ALT_M]), "v": np.zeros(3), "q": np.array([0.0, 0.0, 0.0, 1.0]),
             "w": np.zeros(3), "wind": np.zeros(3), "rotor_speeds": np.full(4, hover)}
    vehicle = Multirotor(quad_params, initial_state=state, integrator_kwargs=integrator_kwargs)
    controller = SE3Control(quad_params)
    zero = np.zeros(3)

    def flat(x_des: float) -> dict:
        return {"x": np.array([x_des, 0.0, ALT_M]), "x_dot": zero, "x_ddot": zero, "x_dddot": zero,
                "x_ddddot": zero, "yaw": 0.0, "yaw_dot": 0.0}

    hold, step = flat(0.0), flat(STEP_M)
    dt = 1.0 / RATE_HZ
    n_total, n_step = round(duration_s * RATE_HZ), round(STEP_AT_S * RATE_HZ)
    t0 = time.process_time()
    for i in range(n_total):
        t = i * dt
        control = controller.update(t, state, hold if i < n_step else step)
        state = vehicle.step(state, control, dt)
    return time.process_time() - t0, state["x"]


# ---------------------------------------------------------------------------- report


def _rate(cpu_s: list[float], duration_s: float) -> tuple[float, float]:
    """(best, median) simulated seconds per CPU second."""
    return duration_s / min(cpu_s), duration_s / statistics.median(cpu_s)


def main() -> dict:
    try:
        from rotorpy.vehicles.hummingbird_params import quad_params as hummingbird
    except ImportError:
        print("rotorpy   not installed: pip install -e '.[bench]' (make bench does)")
        return {}
    repeats = int(os.environ.get("ROTORPY_REPEATS", "3"))
    print(f"rotorpy comparison: {RATE_HZ:.0f} Hz, {DURATION_S:.0f} s (hover {STEP_AT_S:.0f} s at "
          f"{ALT_M:.0f} m, then a {STEP_M:.0f} m step), CPU time, warm-up excluded; best / median of "
          f"{OUR_REPEATS} (ours) and {repeats} (RotorPy) repeats")
    run_ours(8, 0.1)  # numba load / compile
    ours = {}
    for chunk, label in ((8, "8-step chunks (vehicle loop)"), (1, "1 call per step"),
                         (0, "1 call per target segment")):
        cpu = [run_ours(chunk)[0] for _ in range(OUR_REPEATS)]
        ours[chunk] = _rate(cpu, DURATION_S)
        x = run_ours(chunk)[1]
        print(f"  amsim    {label:40} best {ours[chunk][0]:8.0f}x  median {ours[chunk][1]:8.0f}x   "
              f"(final north {x[0]:.3f} m, down {x[2]:.3f} m)")
    rp = {}
    ours_frame = our_airframe_as_rotorpy()
    for name, qp, kw in (("our airframe", ours_frame, None), ("hummingbird", hummingbird, None),
                         ("our airframe, 1 RK45 step", ours_frame, ONE_STEP)):
        run_rotorpy(qp, 0.05, kw)  # warm-up
        results = [run_rotorpy(qp, DURATION_S, kw) for _ in range(repeats)]
        rp[name] = _rate([c for c, _ in results], DURATION_S)
        pos = results[-1][1]
        label = name + (" (SE3Control)" if kw else " (SE3Control, RK45)")
        print(f"  RotorPy  {label:40} best {rp[name][0]:8.2f}x  median "
              f"{rp[name][1]:8.2f}x   (final x {pos[0]:.3f} m, z {pos[2]:.3f} m)")
    ratio_best = ours[8][0] / rp["our airframe"][0]
    ratio_med = ours[8][1] / rp["our airframe"][1]
    ok = "ok" if ratio_med >= GOAL_RATIO else "BELOW GOAL"
    vs_hb = ours[8][1] / rp["hummingbird"][1]
    vs_fast = ours[8][1] / rp["our airframe, 1 RK45 step"][1]
    print(f"  ours / RotorPy (same airframe, 8-step chunks): median {ratio_med:.0f}x, "
          f"best {ratio_best:.0f}x; vs its hummingbird: median {vs_hb:.0f}x; vs 1 RK45 step per "
          f"interval: median {vs_fast:.0f}x   goal {GOAL_RATIO:.0f}x: {ok}")
    return {"ours": ours, "rotorpy": rp, "ratio_median": ratio_med, "ratio_best": ratio_best}


if __name__ == "__main__":
    main()
