"""A step campaign's run: one of Table 5's point-to-point tests (``amsim.paper``: fly to
(2, 2, -2) m from a hover, drive to (8, 8) m from heading 180°, sail to (5, 5) m) commanded to
the whole vehicle on the Python API — the seed's sensors and estimator, the world's wind,
gusts and waves, the run's parameters — and Table 5's metrics (``amsim.metrics``) of the
truth's response, one row per run.

The command is a go-to of the step from where the vehicle believes it is (its estimate),
recorded on the truth every control period for ``time_limit_s`` of sim time after the
command (Table 5's runs: 12 s, 12 s and 40 s). With ``perfect_sensors`` in a calm world and
the paper's gains, the rows are the paper's runs of ``amsim paper`` to within a control
period (the metrics sampled at 50 Hz instead of 400 Hz).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from amsim.api import CONTROL_PERIOD_S, Environment, Simulation, SimulationError
from amsim.campaign.failures import FailureSchedule
from amsim.metrics import step_metrics
from amsim.paper import PAPER_TABLE5

__all__ = ["AXES", "METRICS", "PAPER_METRICS", "STEP_OFFSETS_M", "measured_columns", "run_step"]

#: the step of each test (north, east, down in m), as Table 5
STEP_OFFSETS_M = {"fly": (2.0, 2.0, -2.0), "drive": (8.0, 8.0, 0.0), "sail": (5.0, 5.0, 0.0)}
#: the axes Table 5 lists per test (X north, Y east, Z down)
AXES = {"fly": ("x", "y", "z"), "drive": ("x", "y"), "sail": ("x", "y")}
_START_ENV = {"fly": Environment.AIR, "drive": Environment.GROUND, "sail": Environment.WATER}
#: a flying step starts from a hover this long after the takeoff (s of sim time)
HOVER_S = 10.0
#: a row's metrics per axis (Table 5's columns; the error = |final - step|)
METRICS = ("final_m", "error_m", "rise_time_s", "delay_time_s", "steady_state_time_s",
           "settling_time_s", "overshoot_pct")
#: Table 5's figure of each metric (its tuple's index)
PAPER_METRICS = {"final_m": 2, "rise_time_s": 3, "delay_time_s": 4, "steady_state_time_s": 5,
                 "overshoot_pct": 6}


def measured_columns(test: str) -> tuple[str, ...]:
    """The measured columns of a step row (after run, seed, world and the values set)."""
    return ("outcome", "reason", "sim_time_s",
            *(f"{axis}_{m}" for axis in AXES[test] for m in METRICS),
            "max_track_error_m", "energy_wh", "failures_injected")


def paper_value(test: str, axis: str, metric: str) -> float:
    """Table 5's figure for ``metric`` of ``axis`` (nan where it has none)."""
    row = PAPER_TABLE5[(test, axis.upper())]
    if metric == "error_m":
        return abs(row[2] - row[1])
    index = PAPER_METRICS.get(metric)
    return math.nan if index is None else row[index]


def _start(sim: Simulation, test: str) -> None:
    """Arm (and for the flying step take off and hover); SimulationError if the start is wrong."""
    if test == "fly":
        sim.arm()
        sim.takeoff()
        sim.run_for(HOVER_S)
    want = _START_ENV[test]
    if sim.environment is not want:
        raise SimulationError(f"the {test} step starts in {want.name.lower()}, the vehicle is in "
                              f"{sim.environment.name.lower()} (campaign.home)")
    if test != "fly":
        sim.arm()


def _record(sim: Simulation, test: str, seconds: float, failures: FailureSchedule
            ) -> tuple[np.ndarray, np.ndarray, str]:
    """Command the step, then the truth's (n, e, d) every control period; the outcome."""
    est, tru = sim.estimate.position, sim.truth.position
    dn, de, dd = STEP_OFFSETS_M[test]
    sim.goto(est.north_m + dn, est.east_m + de, est.down_m + dd if test == "fly" else None)
    mode, start = sim.mode, sim.time_s
    failures.origin_s = start
    t, ned = [], []
    origin = np.array([tru.north_m, tru.east_m, tru.down_m])
    periods = max(1, round(seconds / CONTROL_PERIOD_S))
    for k in range(periods + 1):
        p = sim.truth.position
        t.append(sim.time_s - start)
        ned.append((p.north_m, p.east_m, p.down_m))
        if k < periods:
            failures.apply(sim)
            sim.step()
    texts = [e.text for e in sim.events]
    if any(x.startswith(("Fell:", "Hard touchdown")) for x in texts):
        outcome = "crashed"
    elif sim.mode is not mode or not sim.armed:
        outcome = "interrupted"
    else:
        outcome = "completed"
    return np.array(t), np.array(ned) - origin, outcome


def _track_error(ned: np.ndarray, step: tuple[float, float, float]) -> float:
    """The largest horizontal distance of the truth from the line start → goal."""
    b = np.array(step[:2])
    p = ned[:, :2]
    s = np.clip(p @ b / float(b @ b), 0.0, 1.0)
    return float(np.max(np.hypot(*(p - s[:, None] * b).T)))


def run_step(task: Any) -> dict[str, Any]:
    """One step run (a :class:`amsim.campaign.run.RunTask` with ``test``) → its row."""
    run, test = task.run, task.test
    row: dict[str, Any] = {"run": run.run, "seed": run.seed, "world": task.world_name}
    row.update({k: v for k, v in run.values})
    failures = FailureSchedule(task.failures, run.value_map())
    row.update(dict.fromkeys(measured_columns(test)[3:], math.nan))
    try:
        sim = Simulation(task.params, task.world, seed=run.seed, home=task.world.origin,
                         perfect_sensors=task.perfect_sensors)
        _start(sim, test)
        t, ned, outcome = _record(sim, test, task.time_limit_s, failures)
    except SimulationError as exc:
        row.update({"outcome": "refused", "reason": str(exc), "sim_time_s": 0.0, "failures_injected": 0})
        return row
    step = STEP_OFFSETS_M[test]
    row.update({"outcome": outcome, "reason": "; ".join(failures.injected) or "step recorded",
                "sim_time_s": sim.time_s})
    for i, axis in enumerate(AXES[test]):
        m = step_metrics(t, ned[:, i], step[i])
        row.update({f"{axis}_final_m": m.final, f"{axis}_error_m": abs(m.final - step[i]),
                    f"{axis}_rise_time_s": m.rise_time_s, f"{axis}_delay_time_s": m.delay_time_s,
                    f"{axis}_steady_state_time_s": m.steady_state_time_s,
                    f"{axis}_settling_time_s": m.settling_time_s, f"{axis}_overshoot_pct": m.overshoot_pct})
    row["max_track_error_m"] = _track_error(ned, step)
    row["energy_wh"] = sum((leg.energy_wh for leg in sim.legs), 0.0)
    row["failures_injected"] = len(failures.injected)
    return row
