"""The planner's legs recorded in the ``.plan`` it writes, so a view can colour them.

A QGC ``.plan`` is a JSON object; QGC and :mod:`amsim.mission_files` read the keys they know
and leave the others alone. The planner adds one, :data:`PLAN_KEY`::

    "amgcsPlanner": {"version": 1, "objective": "energy",
                     "legs": [{"environment": "ground", "points": [[lat, lon, alt_rel_m], ...],
                               "distance_m": 40.2, "time_s": 21.0, "energy_wh": 2.2,
                               "battery_left_pct": 98.1, "speed_m_s": 2.0}, ...]}

``points`` are degrees and metres above home (the cruise altitude in the air, 0 on the
surface). Nothing here imports the planner's models, so the view reads it cheaply.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from amsim.mission_files import MissionPlan, format_plan

CRUISE_ALT_M = 3.0  # air legs fly this high above home (GLOBAL_RELATIVE_ALT) unless asked otherwise

__all__ = ["ENVIRONMENTS", "PLAN_KEY", "PlannedLeg", "format_planned", "leg_table", "read_legs"]

PLAN_KEY = "amgcsPlanner"
VERSION = 1
ENVIRONMENTS = ("air", "ground", "water")


@dataclass(frozen=True)
class PlannedLeg:
    """One leg as the planner predicted it: ``points_lla`` (lat deg, lon deg, m above home)."""

    environment: str
    points_lla: tuple[tuple[float, float, float], ...]
    distance_m: float
    time_s: float
    energy_wh: float
    battery_left_pct: float
    speed_m_s: float

    def to_json(self) -> dict[str, Any]:
        return {"environment": self.environment,
                "points": [[round(a, 7), round(b, 7), round(c, 2)] for a, b, c in self.points_lla],
                "distance_m": round(self.distance_m, 2), "time_s": round(self.time_s, 2),
                "energy_wh": round(self.energy_wh, 3), "battery_left_pct": round(self.battery_left_pct, 2),
                "speed_m_s": self.speed_m_s}

    @classmethod
    def from_json(cls, raw: dict[str, Any]) -> PlannedLeg:
        env = str(raw["environment"])
        if env not in ENVIRONMENTS:
            raise ValueError(f"unknown environment {env!r}")
        pts = tuple((float(p[0]), float(p[1]), float(p[2]) if len(p) > 2 else 0.0) for p in raw["points"])
        values = [float(raw.get(k, math.nan)) for k in ("distance_m", "time_s", "energy_wh",
                                                        "battery_left_pct", "speed_m_s")]
        return cls(env, pts, *values)


def format_planned(plan: MissionPlan, legs: tuple[PlannedLeg, ...], objective: str) -> str:
    """The ``.plan`` text of ``plan`` with the legs under :data:`PLAN_KEY`."""
    root = json.loads(format_plan(plan))
    root[PLAN_KEY] = {"version": VERSION, "objective": objective, "legs": [x.to_json() for x in legs]}
    return json.dumps(root, indent=4, sort_keys=True, allow_nan=False) + "\n"


def read_legs(path: str | Path) -> tuple[PlannedLeg, ...]:
    """The planner's legs in the ``.plan`` at ``path``; none for any other file (another
    planner's, a WPL file, a key this version does not understand)."""
    try:
        root = json.loads(Path(path).read_text(encoding="utf-8"))
        data = root[PLAN_KEY] if isinstance(root, dict) else None
        if not isinstance(data, dict) or data.get("version") != VERSION:
            return ()
        return tuple(PlannedLeg.from_json(x) for x in data["legs"])
    except (OSError, ValueError, KeyError, TypeError, IndexError):
        return ()


def leg_table(legs: tuple[PlannedLeg, ...]) -> str:
    """The legs as a Markdown table (the view's text document)."""
    lines = ["| leg | environment | distance m | speed asked m/s | time s | energy Wh | battery % |",
             "|---|---|---|---|---|---|---|"]
    for k, x in enumerate(legs, 1):
        lines.append(f"| {k} | {x.environment} | {x.distance_m:.1f} | {x.speed_m_s:g} | {x.time_s:.1f} | "
                     f"{x.energy_wh:.2f} | {x.battery_left_pct:.1f} |")
    total = (sum(x.distance_m for x in legs), sum(x.time_s for x in legs), sum(x.energy_wh for x in legs))
    lines.append(f"| total | | {total[0]:.1f} | | {total[1]:.1f} | {total[2]:.2f} | |")
    return "\n".join(lines)
