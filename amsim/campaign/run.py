"""One run of a campaign: a headless :class:`~amsim.api.Simulation` of the mission, to its end,
a failure or the sim-time limit, and the one row that says how it went.

Everything a run needs travels in its :class:`RunTask` (the plan and the world as objects, the
parameters by MAVLink name): a worker reads no file, so a Dask worker on another machine only
needs amsim installed. The same task gives the same row anywhere (the API is deterministic,
bit for bit).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

from amsim.api import MissionPlan, MissionResult, Simulation, SimulationError, World
from amsim.campaign.failures import FailureSchedule, FailureSpec
from amsim.campaign.spec import SENSORS_KEY, Run, is_param_key

__all__ = ["ENVIRONMENTS", "OUTCOMES", "SAMPLE_S", "RunTask", "run_one"]

ENVIRONMENTS = ("air", "ground", "water")
#: every outcome a row can have (``failsafe_*`` by the failsafe's kind)
OUTCOMES = ("completed", "failsafe_battery", "failsafe_geofence", "failsafe_other", "timed_out",
            "crashed", "disarmed", "interrupted", "refused")
#: how often (s of sim time) the tracking error is sampled
SAMPLE_S = 0.1
_TOUCHDOWN = re.compile(r"touchdown on (\w+) at ([0-9.]+) m/s", re.IGNORECASE)


@dataclass(frozen=True)
class RunTask:
    """What one worker needs for one run."""

    run: Run
    plan: MissionPlan | None  #: None for a step campaign
    world: World  #: built for the run's world values (the simulation draws it anew for the seed)
    world_name: str
    time_limit_s: float
    failures: tuple[FailureSpec, ...] = ()
    test: str | None = None  #: a step campaign's test (``fly``, ``drive``, ``sail``)

    @property
    def params(self) -> dict[str, float]:
        """The parameter overrides of the run (MAVLink names; world values and sensors left out)."""
        return {k: v for k, v in self.run.values if is_param_key(k)}

    @property
    def perfect_sensors(self) -> bool:
        return bool(self.run.value_map().get(SENSORS_KEY, 0.0))


class _Tracker:
    """The largest horizontal distance of the truth from the mission's path (the line from the
    previous positioned item to the one running), per environment."""

    def __init__(self, sim: Simulation) -> None:
        home = sim.home
        self._points: dict[int, tuple[float, float] | None] = {}
        for item in sim.mission:
            if item.x == 0 and item.y == 0:
                self._points[item.seq] = None
                continue
            n, e, _ = home.ned_from_lla(item.x * 1e-7, item.y * 1e-7, home.alt_m)
            self._points[item.seq] = (n, e)
        self.worst_m = dict.fromkeys(ENVIRONMENTS, 0.0)

    def _previous(self, seq: int) -> tuple[float, float]:
        for s in range(seq - 1, -1, -1):
            p = self._points.get(s)
            if p is not None:
                return p
        return 0.0, 0.0  # home: the origin of the local frame

    def sample(self, sim: Simulation) -> None:
        seq = sim.mission_progress.current
        target = self._points.get(seq)
        if target is None:
            return
        truth = sim.truth
        err = _distance_to_segment((truth.position.north_m, truth.position.east_m),
                                   self._previous(seq), target)
        env = truth.environment.name.lower()
        self.worst_m[env] = max(self.worst_m[env], err)


def _distance_to_segment(p: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
    dn, de = b[0] - a[0], b[1] - a[1]
    length2 = dn * dn + de * de
    t = 0.0 if length2 == 0.0 else min(1.0, max(0.0, ((p[0] - a[0]) * dn + (p[1] - a[1]) * de) / length2))
    return math.hypot(p[0] - a[0] - t * dn, p[1] - a[1] - t * de)


def _outcome(result: MissionResult, reason: str, texts: list[str]) -> str:
    if result is MissionResult.COMPLETE:
        return "completed"
    if any(t.startswith(("Fell:", "Hard touchdown")) for t in texts):
        return "crashed"
    if result is MissionResult.FAILSAFE:
        low = reason.lower()
        return ("failsafe_battery" if "battery" in low else "failsafe_geofence" if "geofence" in low
                else "failsafe_other")
    return {MissionResult.TIMEOUT: "timed_out", MissionResult.DISARMED: "disarmed",
            MissionResult.INTERRUPTED: "interrupted"}[result]


def _fly(sim: Simulation, limit_s: float, failures: FailureSchedule
         ) -> tuple[MissionResult, str, _Tracker]:
    """Run the mission in slices of :data:`SAMPLE_S` (cut at the failures' times), sampling
    the tracking error and injecting the failures due between them."""
    tracker = _Tracker(sim)
    sim.arm()
    sim.start_mission()
    failures.apply(sim)
    while True:
        left = min(limit_s, failures.next_time_s()) - sim.time_s
        outcome = sim.run_mission(timeout_s=min(SAMPLE_S, max(left, 0.0)))
        tracker.sample(sim)
        if outcome.result is not MissionResult.TIMEOUT:
            return outcome.result, outcome.reason, tracker
        if sim.time_s >= limit_s - 1e-9:
            return MissionResult.TIMEOUT, f"not done after {limit_s:g} s", tracker
        failures.apply(sim)


def run_one(task: RunTask) -> dict[str, Any]:
    """Simulate one run; its row (plain values: JSON, CSV and Parquet take it as it is)."""
    if task.test is not None:
        from amsim.campaign.step import run_step

        return run_step(task)
    run = task.run
    row: dict[str, Any] = {"run": run.run, "seed": run.seed, "world": task.world_name}
    row.update({k: v for k, v in run.values})
    failures = FailureSchedule(task.failures, run.value_map())
    try:
        sim = Simulation(task.params, task.world, seed=run.seed, home=task.world.origin,
                         perfect_sensors=task.perfect_sensors, plan=task.plan)
        result, reason, tracker = _fly(sim, task.time_limit_s, failures)
    except SimulationError as exc:  # a pre-arm check, the mission or a failure refused
        row.update(_empty(str(exc)))
        return row
    texts = [e.text for e in sim.events]
    row["outcome"] = _outcome(result, reason, texts)
    row["reason"] = reason + "".join(f"; failure {text}" for text in failures.injected)
    row["sim_time_s"] = sim.time_s
    row.update(_legs(sim))
    row["battery_left_pct"] = sim.battery.remaining_percent
    for env in ENVIRONMENTS:
        row[f"max_track_error_{env}_m"] = tracker.worst_m[env]
    row["max_track_error_m"] = max(tracker.worst_m.values())
    row.update(_touchdowns(texts))
    progress = sim.mission_progress
    row["items_reached"] = len(set(progress.reached))
    row["items_total"] = progress.total
    row["failures_injected"] = len(failures.injected)
    return row


def _legs(sim: Simulation) -> dict[str, Any]:
    """Distance, energy and time per environment and in all, from the API's legs."""
    legs = sim.legs
    row: dict[str, Any] = {}
    for env in ENVIRONMENTS:
        mine = [leg for leg in legs if leg.environment == env]
        row[f"distance_{env}_m"] = sum((leg.distance_m for leg in mine), 0.0)
        row[f"energy_{env}_wh"] = sum((leg.energy_wh for leg in mine), 0.0)
        row[f"time_{env}_s"] = sum((leg.duration_s for leg in mine), 0.0)
    row["energy_wh"] = sum((leg.energy_wh for leg in legs), 0.0)
    row["distance_m"] = sum((leg.distance_m for leg in legs), 0.0)
    row["legs"] = len(legs)
    return row


def _touchdowns(texts: list[str]) -> dict[str, Any]:
    """How many touchdowns and the fastest (overall, on ground, on water), from the vehicle's
    touchdown reports (STATUSTEXT)."""
    found = [(m.group(1), float(m.group(2))) for t in texts if (m := _TOUCHDOWN.search(t))]
    return {"touchdowns": len(found), "touchdown_max_m_s": max((s for _, s in found), default=0.0),
            "touchdown_ground_max_m_s": max((s for w, s in found if w == "ground"), default=0.0),
            "touchdown_water_max_m_s": max((s for w, s in found if w == "water"), default=0.0)}


def _empty(reason: str) -> dict[str, Any]:
    """The measured columns of a run that never started."""
    row: dict[str, Any] = {"outcome": "refused", "reason": reason, "sim_time_s": 0.0}
    for env in ENVIRONMENTS:
        row.update({f"distance_{env}_m": 0.0, f"energy_{env}_wh": 0.0, f"time_{env}_s": 0.0})
    row.update({"energy_wh": 0.0, "distance_m": 0.0, "legs": 0, "battery_left_pct": 100.0})
    row.update({f"max_track_error_{env}_m": 0.0 for env in ENVIRONMENTS})
    row.update({"max_track_error_m": 0.0, "touchdowns": 0, "touchdown_max_m_s": 0.0,
                "touchdown_ground_max_m_s": 0.0, "touchdown_water_max_m_s": 0.0,
                "items_reached": 0, "items_total": 0, "failures_injected": 0})
    return row
