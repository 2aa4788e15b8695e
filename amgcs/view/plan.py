"""A planned route in the Rerun view: its legs coloured by environment, and the leg table.

The legs come from the ``.plan`` the planner wrote (:mod:`amgcs.planner.plan_file`), so
``amgcs plan --save``, ``amgcs fly`` and ``amgcs watch --plan`` draw the same thing::

    world/plan/legs/<k>      LineStrips3D, static: leg k (1, 2, ...) in NED from the view's origin,
                             at its height above home (up is -D), coloured by environment
    map/plan/legs/<k>        GeoLineStrings, static: the same in lat/lon
    plan/legs                TextDocument (Markdown), static: the leg table

Colours are the trail's (:data:`amsim.viz_blueprint.ENVIRONMENT_COLORS`): air violet, ground
brown, water blue. :func:`plan_blueprint` is the layout of a recording of a plan alone
(no vehicle): the 3D world, the map and the table.
"""

from __future__ import annotations

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from amgcs.planner.plan_file import PlannedLeg, leg_table
from amsim import viz_blueprint as vb
from amsim.geo import Home

__all__ = ["LEGS_MAP", "LEGS_TABLE", "LEGS_WORLD", "leg_color", "log_plan_legs", "plan_blueprint"]

LEGS_WORLD = f"{vb.WORLD}/plan/legs"
LEGS_MAP = "map/plan/legs"
LEGS_TABLE = "plan/legs"
_LEG_R = -3.0  # UI points: wider than the mission path drawn under it


def leg_color(environment: str) -> tuple[int, int, int]:
    return vb.ENVIRONMENT_COLORS.get(environment, vb.ENVIRONMENT_COLORS["unknown"])


def log_plan_legs(rec: rr.RecordingStream, legs: tuple[PlannedLeg, ...], origin: Home) -> None:
    """Log ``legs`` (static) in the frame of ``origin``: one 3D strip and one map strip per
    leg, and the table."""
    for k, leg in enumerate(legs, 1):
        lla = np.asarray(leg.points_lla, dtype=float).reshape(-1, 3)
        ne = origin.ne_from_lat_lon(lla[:, :2])
        up = lla[:, 2] + 0.0
        ned = np.column_stack([ne, -up])
        color = leg_color(leg.environment)
        label = f"{k} {leg.environment}"
        rec.log(f"{LEGS_WORLD}/{k}", rr.LineStrips3D([ned], colors=[color], radii=_LEG_R, labels=[label],
                                                     show_labels=True), static=True)
        rec.log(f"{LEGS_MAP}/{k}", rr.GeoLineStrings(lat_lon=[lla[:, :2]], colors=[color], radii=_LEG_R),
                static=True)
    rec.log(LEGS_TABLE, rr.TextDocument(leg_table(legs), media_type=rr.MediaType.MARKDOWN), static=True)


def plan_blueprint() -> rrb.Blueprint:
    """The layout of a plan's recording: 3D world and map as tabs, the leg table beside them."""
    return rrb.Blueprint(rrb.Horizontal(
        rrb.Tabs(rrb.Spatial3DView(origin=vb.WORLD, name="World (NED)"),
                 rrb.MapView(origin="map", name="Map")),
        rrb.TextDocumentView(origin=LEGS_TABLE, name="Plan"),
        column_shares=[3, 1]))
